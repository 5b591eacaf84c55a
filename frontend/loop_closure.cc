#include "frontend/loop_closure.h"

#include <chrono>
#include <cmath>

#include "datasets/se3.h"
#include "filters/kalman.h"
#include "frontend/pose_filter.h"

namespace auvslam {
namespace {

struct ScanAt {
  Time t;
  Eigen::Vector4d dr;        // x, y, z, yaw
  Eigen::Matrix4d dr_cov;
  std::vector<Eigen::Vector2d> points;  // body frame
};

struct Submap {
  Time t_anchor;
  SE2 anchor;                // DR pose of the first scan
  Eigen::Matrix4d anchor_cov;
  std::vector<Eigen::Vector2d> points;   // all scan points in the anchor frame
  std::vector<std::pair<SE2, std::vector<Eigen::Vector2d>>> scans;  // pose in anchor frame, points
};

SE2 Planar(const Eigen::Vector4d& p) { return SE2(p(0), p(1), p(3)); }

// The scan's points: FLS first returns, or 2D range returns, in the body frame.
void ExtractPoints(const FrontendEvent& e, std::vector<Eigen::Vector2d>* pts, bool* is_scan) {
  *is_scan = false;
  if (auto* f = std::get_if<FlsScan>(&e)) {
    *is_scan = true;
    for (size_t i = 0; i < f->bearing_rad.size(); ++i) {
      const double r = f->first_return_m[i];
      if (r > 0) pts->emplace_back(r * std::cos(f->bearing_rad[i]), r * std::sin(f->bearing_rad[i]));
    }
  } else if (auto* s = std::get_if<RangeScan2d>(&e)) {
    *is_scan = true;
    for (size_t i = 0; i < s->ranges_m.size(); ++i) {
      const double r = s->ranges_m[i];
      if (r > 0 && r < s->range_max_m) {
        const double b = s->angle_min_rad + i * s->angle_increment_rad;
        pts->emplace_back(r * std::cos(b), r * std::sin(b));
      }
    }
  }
}

}  // namespace

Status GenerateLoopClosures(const std::string& dir, const FrontendOptions& fo, const LoopClosureOptions& o,
                            std::vector<LoopConstraint>* out, LoopClosureSummary* sum) {
  std::string err;
  if (!o.matcher.IsValid(&err)) return Status::InvalidInput(err);
  if (o.scans_per_submap < 2 || o.min_submap_gap < 1 || o.grid.resolution_m <= 0)
    return Status::InvalidInput("loop closures: scans_per_submap >= 2, min_submap_gap >= 1, resolution_m > 0");
  StartPose start;
  Status s = FindStartPose(dir, &start);
  if (!s.ok()) return s;
  // 1. Dead reckoning at every scan (chained increments) and the scans.
  PlanarPoseEkf dr;
  dr.Initialize(start.t, Eigen::Vector4d(start.position_m.x(), start.position_m.y(), start.position_m.z(), start.rpy_rad(2)),
                Eigen::Matrix4d::Zero());
  std::vector<ScanAt> scans;
  Frontend frontend(fo, start, {});
  FrontendSummary fsum;
  s = frontend.Run(dir, [&](const FrontendEvent& e) {
    if (auto* inc = std::get_if<OdometryIncrement>(&e)) {
      dr.Predict(inc->increment);
      return;
    }
    std::vector<Eigen::Vector2d> pts;
    bool is_scan = false;
    ExtractPoints(e, &pts, &is_scan);
    if (is_scan) scans.push_back({FrontendEventTime(e), dr.pose(), dr.covariance(), std::move(pts)});
  }, &fsum);
  if (!s.ok()) return s;
  // 2. Submaps of consecutive scans, in the frame of their first scan.
  std::vector<Submap> submaps;
  for (size_t k = 0; k < scans.size(); k += o.scans_per_submap) {
    Submap m;
    m.t_anchor = scans[k].t;
    m.anchor = Planar(scans[k].dr);
    m.anchor_cov = scans[k].dr_cov;
    for (size_t q = k; q < std::min(scans.size(), k + o.scans_per_submap); ++q) {
      const SE2 rel = Between(m.anchor, Planar(scans[q].dr));
      for (const auto& p : scans[q].points) m.points.push_back(rel * p);
      m.scans.emplace_back(rel, scans[q].points);
    }
    submaps.push_back(std::move(m));
  }
  sum->submaps = static_cast<int>(submaps.size());
  // Ground truth, if any, for precision and recall.
  std::vector<std::pair<Time, SE2>> gt;
  {
    Manifest man;
    if (ReadManifest(dir, &man).ok() && man.Has(StreamKind::kGroundTruth)) {
      auto r = DatasetReader::Open(dir, &s, {StreamKind::kGroundTruth});
      Event e;
      while (r && r->Next(&e)) {
        const auto& g = std::get<GroundTruthPose>(e.record);
        gt.emplace_back(g.t, SE2(g.position_m.x(), g.position_m.y(), RollPitchYawFromQuaternion(g.orientation)(2)));
      }
      sum->has_truth = !gt.empty();
    }
  }
  auto truth_at = [&](Time t, SE2* p) {
    auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const auto& a, Time v) { return a.first < v; });
    if (it == gt.end()) return false;
    if (it != gt.begin() && (t - (it - 1)->first).seconds() < (it->first - t).seconds()) --it;
    if (std::abs((it->first - t).seconds()) > 0.2) return false;
    *p = it->second;
    return true;
  };

  auto matcher = ScanMatcher::Create(o.matcher);
  const double gate = ChiSquareQuantile(3, o.mahalanobis_prob);
  const auto t_match0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < submaps.size(); ++i) {
    const Submap& cur = submaps[i];
    if (cur.points.size() < o.min_points) continue;
    for (size_t j = 0; j + o.min_submap_gap <= i; ++j) {
      const Submap& old = submaps[j];
      if (old.points.size() < o.min_points) continue;
      // Relative DR uncertainty between the anchors: the growth of the
      // chained covariance (a conservative bound).
      const Eigen::Matrix4d dC = cur.anchor_cov - old.anchor_cov;
      const double sigma = std::sqrt(std::max(0.0, dC(0, 0) + dC(1, 1)));
      const double dist = (cur.anchor.translation() - old.anchor.translation()).norm();
      SE2 ta, tb;
      const bool truth_pair = sum->has_truth && truth_at(old.t_anchor, &ta) && truth_at(cur.t_anchor, &tb) &&
                              (ta.translation() - tb.translation()).norm() < o.candidate_distance_m;
      if (truth_pair) ++sum->true_pairs;
      if (dist > o.candidate_distance_m + 3 * sigma) continue;
      ++sum->candidates;
      // Map of the old submap, in its anchor frame.
      double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
      for (const auto& p : old.points) {
        lo_x = std::min(lo_x, p.x());
        lo_y = std::min(lo_y, p.y());
        hi_x = std::max(hi_x, p.x());
        hi_y = std::max(hi_y, p.y());
      }
      const double res = o.grid.resolution_m, pad = 2.0;
      OccupancyGrid grid(o.grid, lo_x - pad, lo_y - pad, static_cast<int>((hi_x - lo_x + 2 * pad) / res) + 1,
                         static_cast<int>((hi_y - lo_y + 2 * pad) / res) + 1);
      for (const auto& [pose, pts] : old.scans) grid.InsertScan(pose, pts);
      const BinaryGrid map = grid.Binarize(o.map_threshold);
      // Prior: relative DR pose; window from its uncertainty.
      const SE2 prior = Between(old.anchor, cur.anchor);
      const double wxy = std::clamp(3 * sigma, o.window_floor_m, o.window_max_m);
      ScanMatchRequest req;
      req.points_body = &cur.points;
      req.prior = prior;
      req.window = Eigen::Vector3d(wxy, wxy, o.window_yaw_rad);
      req.seed = o.seed * 1000003ull + i * 1009ull + j;
      const ScanMatchResult m = matcher->Match(map, req);
      if (!m.success || m.score < o.min_score) continue;
      ++sum->matched;
      // Mahalanobis gate against the DR prior.
      Eigen::Vector3d d(m.pose.x() - prior.x(), m.pose.y() - prior.y(), WrapAngle(m.pose.yaw() - prior.yaw()));
      Eigen::Matrix3d S = m.covariance;
      S(0, 0) += sigma * sigma / 2 + 1e-6;
      S(1, 1) += sigma * sigma / 2 + 1e-6;
      S(2, 2) += std::max(0.0, dC(3, 3)) + 1e-8;
      if (d.dot(S.ldlt().solve(d)) > gate) continue;
      LoopConstraint c;
      c.t_from = old.t_anchor;
      c.t_to = cur.t_anchor;
      c.relative << m.pose.x(), m.pose.y(), 0, 0, 0, m.pose.yaw();
      c.covariance.setZero();
      const int idx[3] = {0, 1, 5};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) c.covariance(idx[a], idx[b]) = m.covariance(a, b);
      c.score = m.score;
      out->push_back(c);
      ++sum->emitted;
      if (sum->has_truth && truth_at(old.t_anchor, &ta) && truth_at(cur.t_anchor, &tb)) {
        const SE2 tr = Between(ta, tb);
        if ((tr.translation() - m.pose.translation()).norm() < 0.5 && std::abs(WrapAngle(tr.yaw() - m.pose.yaw())) < 2 * M_PI / 180)
          ++sum->correct;
      }
    }
  }
  sum->match_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_match0).count();
  return Status::Ok();
}

}  // namespace auvslam
