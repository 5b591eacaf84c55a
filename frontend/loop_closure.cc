#include "frontend/loop_closure.h"

#include <array>
#include <chrono>
#include <cmath>
#include <memory>

#include "datasets/planar_pose.h"
#include "datasets/pose_layout.h"
#include "datasets/se3.h"
#include "filters/kalman.h"
#include "frontend/icp.h"
#include "frontend/pose_filter.h"
#include "frontend/swath_raytrace.h"

namespace auvslam {
namespace {

// ---------------------------------------------------------------------------
// The sonar data placed on dead reckoning.

struct ScanAt {
  Time t;
  PlanarPose dr;
  Eigen::Matrix4d dr_cov;               // over [x, y, z, yaw]
  std::vector<Eigen::Vector2d> points;  // body frame
  double range_resolution_m;            // FLS range bin (0 for laser)
  size_t increments = 0;  // DR increments applied before this scan
};

struct Cloud {
  Time t_anchor;
  PlanarPose anchor;
  Eigen::Matrix4d anchor_cov;  // over [x, y, z, yaw]
  std::vector<Eigen::Vector3d>
      points;  // in the anchor frame (rotated by -yaw, shifted)
};

struct DeadReckonedSonar {
  // The DR increments, kept with a chained heading (relative covariances).
  std::vector<PlanarIncrement> increments;
  std::vector<ScanAt> scans;  // FLS or 2-D range scans
  std::vector<Cloud> clouds;  // multibeam sounding submaps
};

// The scan's points: FLS first returns, or 2D range returns, in the body
// frame, and their range resolution (the FLS range bin; 0 for laser).
void ExtractPoints(const FrontendEvent& e, std::vector<Eigen::Vector2d>* pts,
                   bool* is_scan, double* range_resolution_m) {
  *is_scan = false;
  *range_resolution_m = 0;
  if (auto* f = std::get_if<FlsScan>(&e)) {
    *is_scan = true;
    *range_resolution_m = f->range_resolution_m();
    for (size_t i = 0; i < f->bearing_rad.size(); ++i) {
      const double r = f->first_return_m[i];
      if (r > 0)
        pts->emplace_back(r * std::cos(f->bearing_rad[i]),
                          r * std::sin(f->bearing_rad[i]));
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

// Adds a ping's soundings, georeferenced on the DR pose x (attitude roll and
// pitch rp, multibeam mount R_mount), to the cloud in the cloud's anchor
// frame.
void AddSoundings(const MultibeamPing& ping, const PlanarPose& x,
                  const Eigen::Vector2d& rp, const Eigen::Matrix3d& R_mount,
                  int beam_stride, Cloud* cl) {
  const Eigen::Matrix3d R =
      QuaternionFromRollPitchYaw(rp(0), rp(1), x.yaw_rad).toRotationMatrix() *
      R_mount;
  const PlanarPose& a = cl->anchor;
  const double ca = std::cos(a.yaw_rad), sa = std::sin(a.yaw_rad);
  for (size_t b = 0; b < ping.beams.size(); b += std::max(1, beam_stride)) {
    const MultibeamBeam& beam = ping.beams[b];
    if (beam.quality <= 0 || beam.range_m <= 0) continue;
    const Eigen::Vector3d d = R * BeamDirection(beam);
    const Eigen::Vector3d w =
        x.xyz_m() + beam.range_m * d;  // sounding, world frame
    const double dx = w.x() - a.x_m, dy = w.y() - a.y_m;
    cl->points.emplace_back(ca * dx + sa * dy, -sa * dx + ca * dy,
                            w.z() - a.z_m);
  }
}

// Runs the frontend and places every scan and ping on the dead reckoning
// that `o.heading` selects: the frontend's increments chained (as the dr
// backend does), with the attitude sensor's heading (absolute) or the
// chained one and an optional gyro bias (increments).
Status DeadReckonSonar(const Dataset& dataset, const FrontendOptions& fo,
                       const LoopClosureOptions& o, const StartPose& start,
                       DeadReckonedSonar* out) {
  const bool chained = o.heading == "increments";
  const Manifest& manifest = dataset.manifest();
  Eigen::Matrix3d R_mount = Eigen::Matrix3d::Identity();
  if (const StreamInfo* mb = manifest.Find(StreamKind::kMultibeam))
    R_mount =
        QuaternionFromRollPitchYaw(mb->mount.rpy_rad(0), mb->mount.rpy_rad(1),
                                   mb->mount.rpy_rad(2))
            .toRotationMatrix();
  PlanarPoseEkf dr;
  dr.Initialize(start.t, start.Planar(), Eigen::Matrix4d::Zero());
  if (chained)
    dr.AddYawRateBias(o.gyro_bias_std_degph * M_PI / 180 / 3600,
                      o.gyro_bias_tau_s);
  Eigen::Vector2d rp = start.rpy_rad.head<2>();
  int pings_in_cloud = 0;
  Frontend frontend(fo, start, {});
  FrontendSummary fsum;
  return frontend.Run(
      dataset,
      [&](const FrontendEvent& e) {
        if (auto* inc = std::get_if<OdometryIncrement>(&e)) {
          dr.Predict(inc->increment);
          ApplyObservedStates(*inc, !chained, &dr);  // as the dr backend
          if (chained) out->increments.push_back(inc->increment);
          rp = inc->rpy_rad.head<2>();
          return;
        }
        if (auto* ping = std::get_if<MultibeamPing>(&e)) {
          if (out->clouds.empty() || pings_in_cloud >= o.pings_per_submap) {
            out->clouds.push_back({ping->t, dr.pose(), dr.covariance(), {}});
            pings_in_cloud = 0;
          }
          ++pings_in_cloud;
          AddSoundings(*ping, dr.pose(), rp, R_mount, o.beam_stride,
                       &out->clouds.back());
          return;
        }
        std::vector<Eigen::Vector2d> pts;
        bool is_scan = false;
        double range_res = 0;
        ExtractPoints(e, &pts, &is_scan, &range_res);
        if (is_scan)
          out->scans.push_back({FrontendEventTime(e), dr.pose(),
                                dr.covariance(), std::move(pts), range_res,
                                out->increments.size()});
      },
      &fsum);
}

// ---------------------------------------------------------------------------
// Submaps and the two matchers behind one interface.

// A submap's anchor: the DR pose of its first measurement.
struct SubmapAnchor {
  Time t;
  PlanarPose pose;
  Eigen::Matrix4d cov;    // over [x, y, z, yaw]
  size_t increments = 0;  // DR increments applied before the anchor
  size_t points = 0;      // points in the submap
};

// The dead-reckoning relation of a candidate pair: the covariance of the
// current anchor relative to the older one, over [x, y, z, yaw], and its
// horizontal std sqrt(C_xx + C_yy).
struct PairPrior {
  Eigen::Matrix4d cov;
  double sigma_m = 0;
};

// A match of the current submap against an older one: the pose of the
// current anchor in the older anchor's frame and its DR prior, the match's
// covariance over [x, y, z, yaw] (zero where it does not constrain), and
// its score.
struct SubmapMatch {
  PlanarPose relative, prior;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  double score = 0;
};

class SubmapMatcher {
 public:
  virtual ~SubmapMatcher() = default;
  const std::vector<SubmapAnchor>& anchors() const { return anchors_; }
  // Anchors closer than this (+ 3 sigma of DR) are candidates.
  virtual double candidate_distance_m() const = 0;
  // The dimensions of [x, y, z, yaw] a match constrains: 4 (x, y, z, yaw)
  // or 3 (x, y, yaw).
  virtual int dof() const = 0;
  // Added to the variances of an emitted constraint.
  virtual double constraint_jitter() const = 0;
  // Aligns submap i to the older submap j from their DR relation; false
  // when the alignment fails the matcher's own test.
  virtual bool Match(size_t i, size_t j, const PairPrior& prior,
                     SubmapMatch* match) const = 0;

 protected:
  std::vector<SubmapAnchor> anchors_;
};

// Multibeam sounding submaps aligned by 4-DOF point-to-plane ICP.
class CloudMatcher : public SubmapMatcher {
 public:
  CloudMatcher(std::vector<Cloud> clouds, const LoopClosureOptions& o)
      : clouds_(std::move(clouds)), o_(o) {
    for (const Cloud& c : clouds_)
      anchors_.push_back(
          {c.t_anchor, c.anchor, c.anchor_cov, 0, c.points.size()});
  }
  double candidate_distance_m() const override {
    return o_.multibeam_candidate_distance_m;
  }
  int dof() const override { return 4; }
  double constraint_jitter() const override { return 1e-6; }
  bool Match(size_t i, size_t j, const PairPrior&,
             SubmapMatch* m) const override {
    const Cloud &cur = clouds_[i], &old = clouds_[j];
    const PlanarPose prior = RelativeXyzYaw(old.anchor, cur.anchor);
    const IcpResult r =
        PointToPlaneIcp(cur.points, old.points, prior, IcpOptions());
    if (!r.converged || r.rmse_m > o_.icp_max_rmse_m) return false;
    m->relative = r.delta;
    m->prior = prior;
    // ICP's covariance, with floors (see the options).
    m->covariance = r.covariance;
    const double floor[4] = {o_.icp_min_std_m, o_.icp_min_std_m,
                             o_.icp_min_std_m,
                             o_.icp_min_yaw_std_deg * M_PI / 180};
    for (int a = 0; a < 4; ++a)
      m->covariance(a, a) = std::max(m->covariance(a, a), floor[a] * floor[a]);
    m->score = r.overlap;
    return true;
  }

 private:
  static PlanarPose RelativeXyzYaw(const PlanarPose& a, const PlanarPose& b) {
    const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad),
                 dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
    return {c * dx + s * dy, -s * dx + c * dy, b.z_m - a.z_m,
            WrapAngle(b.yaw_rad - a.yaw_rad)};
  }

  std::vector<Cloud> clouds_;
  const LoopClosureOptions& o_;
};

// Submaps of consecutive FLS or 2-D range scans in the frame of their first
// scan; the current submap's points are matched against the older submap's
// binarised occupancy grid (Mu et al. 2022 §3.2-3.3).
class ScanSubmapMatcher : public SubmapMatcher {
 public:
  ScanSubmapMatcher(const std::vector<ScanAt>& scans,
                    const LoopClosureOptions& o)
      : o_(o),
        chained_(o.heading == "increments"),
        matcher_(ScanMatcher::Create(o.matcher)) {
    for (size_t k = 0; k < scans.size(); k += o.scans_per_submap)
      AddSubmap(scans, k);
  }
  double candidate_distance_m() const override {
    return o_.candidate_distance_m;
  }
  int dof() const override { return 3; }
  double constraint_jitter() const override { return 0; }
  bool Match(size_t i, size_t j, const PairPrior& p,
             SubmapMatch* out) const override {
    const Submap &cur = submaps_[i], &old = submaps_[j];
    const BinaryGrid map = OccupancyMap(old);
    // Prior: relative DR pose; window from its uncertainty.
    const SE2 prior = Between(old.anchor, cur.anchor);
    const double wxy =
        std::clamp(3 * p.sigma_m, o_.window_floor_m, o_.window_max_m);
    ScanMatchRequest req;
    req.points_body = &cur.points;
    req.prior = prior;
    const double wyaw =
        chained_ ? std::clamp(3 * std::sqrt(std::max(0.0, p.cov(3, 3))),
                              o_.window_yaw_rad, o_.window_yaw_max_rad)
                 : o_.window_yaw_rad;
    req.window = Eigen::Vector3d(wxy, wxy, wyaw);
    req.seed = PairSeed(i, j);
    const ScanMatchResult m = matcher_->Match(map, req);
    if (!m.success || m.score < o_.min_score) return false;
    out->relative = {m.pose.x(), m.pose.y(), 0, m.pose.yaw()};
    out->prior = {prior.x(), prior.y(), 0, prior.yaw()};
    const auto& idx = kPlanarXyYaw;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        out->covariance(idx[a], idx[b]) = m.covariance(a, b);
    out->score = m.score;
    return true;
  }

 private:
  struct Submap {
    SE2 anchor;                           // DR pose of the first scan
    std::vector<Eigen::Vector2d> points;  // all scan points, anchor frame
    struct Scan {
      SE2 pose;  // in the anchor frame
      std::vector<Eigen::Vector2d> points;
      double range_resolution_m;
    };
    std::vector<Scan> scans;
  };

  // The submap of scans k .. k + scans_per_submap - 1.
  void AddSubmap(const std::vector<ScanAt>& scans, size_t k) {
    Submap m;
    m.anchor = scans[k].dr.ToSe2();
    for (size_t q = k; q < std::min(scans.size(), k + o_.scans_per_submap);
         ++q) {
      const SE2 rel = Between(m.anchor, scans[q].dr.ToSe2());
      for (const auto& p : scans[q].points) m.points.push_back(rel * p);
      m.scans.push_back({rel, scans[q].points, scans[q].range_resolution_m});
    }
    anchors_.push_back({scans[k].t, scans[k].dr, scans[k].dr_cov,
                        scans[k].increments, m.points.size()});
    submaps_.push_back(std::move(m));
  }

  // The older submap's scans inserted into an occupancy grid over their
  // extent (+ 2 m) in its anchor frame, binarised at map_threshold.
  BinaryGrid OccupancyMap(const Submap& old) const {
    double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
    for (const auto& p : old.points) {
      lo_x = std::min(lo_x, p.x());
      lo_y = std::min(lo_y, p.y());
      hi_x = std::max(hi_x, p.x());
      hi_y = std::max(hi_y, p.y());
    }
    const double res = o_.grid.resolution_m, pad = 2.0;
    OccupancyGrid grid(o_.grid, lo_x - pad, lo_y - pad,
                       static_cast<int>((hi_x - lo_x + 2 * pad) / res) + 1,
                       static_cast<int>((hi_y - lo_y + 2 * pad) / res) + 1);
    for (const Submap::Scan& sc : old.scans)
      grid.InsertScan(sc.pose, sc.points, {}, sc.range_resolution_m);
    return grid.Binarize(o_.map_threshold);
  }

  // The randomised matchers' seed: fixed per pair, so the constraints do
  // not depend on the run's seed (one set serves every backend and seed).
  static uint64_t PairSeed(size_t i, size_t j) {
    return 1000003ull + i * 1009ull + j;
  }

  const LoopClosureOptions& o_;
  bool chained_;
  std::unique_ptr<ScanMatcher> matcher_;
  std::vector<Submap> submaps_;
};

// ---------------------------------------------------------------------------
// Relative dead reckoning between anchors, and the gate.

// With a chained heading: one DR integrator per earlier anchor j, started
// there with zero pose covariance (the gyro bias keeps its prior, as
// nothing in DR observes it) and advanced with the current anchor i, so
// that its covariance is that of anchor i relative to anchor j. Memory
// O(submaps); time O(submaps x increments).
class RelativeDeadReckoning {
 public:
  RelativeDeadReckoning(const std::vector<PlanarIncrement>& increments,
                        const LoopClosureOptions& o)
      : increments_(increments),
        gyro_std_radps_(o.gyro_bias_std_degph * M_PI / 180 / 3600),
        gyro_tau_s_(o.gyro_bias_tau_s) {}
  // Starts an integrator at anchor i - 1 and advances all to anchor i.
  void Advance(const std::vector<SubmapAnchor>& anchors, size_t i) {
    if (i > 0) {
      rel_.emplace_back();
      rel_.back().filter.Initialize(anchors[i - 1].t, PlanarPose(),
                                    Eigen::Matrix4d::Zero());
      rel_.back().filter.AddYawRateBias(gyro_std_radps_, gyro_tau_s_);
      rel_.back().next = anchors[i - 1].increments;
    }
    for (Integrator& r : rel_)
      for (; r.next < anchors[i].increments; ++r.next)
        r.filter.Predict(increments_[r.next]);
  }
  // The covariance of the current anchor relative to anchor j.
  Eigen::Matrix4d Covariance(size_t j) const {
    return rel_[j].filter.covariance();
  }

 private:
  struct Integrator {
    PlanarPoseEkf filter;
    size_t next = 0;  // the next increment to apply
  };
  const std::vector<PlanarIncrement>& increments_;
  double gyro_std_radps_, gyro_tau_s_;
  std::vector<Integrator> rel_;
};

// The Mahalanobis gate of a match against the DR prior over the dimensions
// `dims` of [x, y, z, yaw] (chi-square quantile `gate`). The innovation's
// covariance is the match's plus the relative DR covariance: integrated
// over the increments between the anchors, or bounded by the growth of the
// anchors' covariances (half the horizontal variance growth on each axis;
// depth and heading may be observed absolutely at both anchors, so their
// variances add, which covers both cases).
template <int N>
bool PassesGate(const SubmapMatch& m, const std::array<int, N>& dims,
                const PairPrior& p, const SubmapAnchor& cur,
                const SubmapAnchor& old, bool integrated, double gate) {
  const Eigen::Vector4d relative = m.relative.ToVector(),
                        prior = m.prior.ToVector();
  Eigen::Matrix<double, N, 1> d;
  Eigen::Matrix<double, N, N> S;
  for (int a = 0; a < N; ++a) {
    d(a) = relative(dims[a]) - prior(dims[a]);
    if (dims[a] == PlanarState::kYaw) d(a) = WrapAngle(d(a));
    for (int b = 0; b < N; ++b) S(a, b) = m.covariance(dims[a], dims[b]);
  }
  for (int a = 0; a < N; ++a) {
    if (integrated) {
      for (int b = 0; b < N; ++b)
        S(a, b) += p.cov(dims[a], dims[b]) + (a == b ? 1e-8 : 0);
    } else if (dims[a] < 2) {
      S(a, a) += p.sigma_m * p.sigma_m / 2 + 1e-6;
    } else {
      const int k = dims[a];
      S(a, a) +=
          cur.cov(k, k) + old.cov(k, k) + (k == PlanarState::kZ ? 1e-6 : 1e-8);
    }
  }
  return !(d.dot(S.ldlt().solve(d)) > gate);
}

bool PassesGate(const SubmapMatch& m, int dof, const PairPrior& p,
                const SubmapAnchor& cur, const SubmapAnchor& old,
                bool integrated, double gate) {
  if (dof == 4)
    return PassesGate<4>(m, kPlanarXyzYaw, p, cur, old, integrated, gate);
  return PassesGate<3>(m, kPlanarXyYaw, p, cur, old, integrated, gate);
}

// The constraint of a match that passed the gate (CONTRACTS.md layout:
// [dx, dy, dz, droll, dpitch, dyaw]).
LoopConstraint ToConstraint(const SubmapMatch& m, const SubmapAnchor& old,
                            const SubmapAnchor& cur, int dof, double jitter) {
  LoopConstraint c;
  c.t_from = old.t;
  c.t_to = cur.t;
  c.relative << m.relative.x_m, m.relative.y_m, m.relative.z_m, 0, 0,
      m.relative.yaw_rad;
  c.covariance.setZero();
  // The matched components of the planar state, and their slots in 6-DoF.
  const std::array<int, 4> dims =
      dof == 4 ? kPlanarXyzYaw
               : std::array<int, 4>{kPlanarXyYaw[0], kPlanarXyYaw[1],
                                    kPlanarXyYaw[2]};
  const std::array<int, 4> slots =
      dof == 4
          ? kPose6XyzYaw
          : std::array<int, 4>{kPose6XyYaw[0], kPose6XyYaw[1], kPose6XyYaw[2]};
  for (int a = 0; a < dof; ++a)
    for (int b = 0; b < dof; ++b)
      c.covariance(slots[a], slots[b]) =
          m.covariance(dims[a], dims[b]) + (a == b ? jitter : 0);
  c.score = m.score;
  return c;
}

// Every pair (i, j >= min_submap_gap apart, both with min_points): a
// candidate when the anchors are within candidate_distance_m + 3 sigma of
// DR; matched; gated against the DR prior; emitted.
void MatchSubmapPairs(const SubmapMatcher& matcher, const LoopClosureOptions& o,
                      RelativeDeadReckoning* integrated,
                      std::vector<LoopConstraint>* out,
                      LoopClosureSummary* sum) {
  const std::vector<SubmapAnchor>& anchors = matcher.anchors();
  sum->submaps = static_cast<int>(anchors.size());
  sum->pair_distance_m = matcher.candidate_distance_m();
  const double gate = ChiSquareQuantile(matcher.dof(), o.mahalanobis_prob);
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < anchors.size(); ++i) {
    const SubmapAnchor& cur = anchors[i];
    if (integrated) integrated->Advance(anchors, i);
    if (cur.points < o.min_points) continue;
    for (size_t j = 0; j + o.min_submap_gap <= i; ++j) {
      const SubmapAnchor& old = anchors[j];
      if (old.points < o.min_points) continue;
      sum->pairs.push_back({old.t, cur.t});
      PairPrior p;
      p.cov = integrated ? integrated->Covariance(j)
                         : Eigen::Matrix4d(cur.cov - old.cov);
      p.sigma_m = std::sqrt(std::max(0.0, p.cov(0, 0) + p.cov(1, 1)));
      const double dist = (cur.pose.xy_m() - old.pose.xy_m()).norm();
      if (dist > matcher.candidate_distance_m() + 3 * p.sigma_m) continue;
      ++sum->candidates;
      SubmapMatch m;
      if (!matcher.Match(i, j, p, &m)) continue;
      ++sum->matched;
      if (!PassesGate(m, matcher.dof(), p, cur, old, integrated != nullptr,
                      gate))
        continue;
      out->push_back(ToConstraint(m, old, cur, matcher.dof(),
                                  matcher.constraint_jitter()));
      ++sum->emitted;
    }
  }
  sum->match_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
}

}  // namespace

Status GenerateLoopClosures(const Dataset& dataset, const FrontendOptions& fo,
                            const LoopClosureOptions& o,
                            std::vector<LoopConstraint>* out,
                            LoopClosureSummary* sum) {
  const bool chained = o.heading == "increments";
  StartPose start;
  if (Status s = FindStartPose(dataset, &start); !s.ok()) return s;
  DeadReckonedSonar sonar;
  if (Status s = DeadReckonSonar(dataset, fo, o, start, &sonar); !s.ok())
    return s;
  if (!sonar.clouds.empty()) {
    // ICP submaps: the anchors' bound on the relative DR covariance.
    MatchSubmapPairs(CloudMatcher(std::move(sonar.clouds), o), o, nullptr, out,
                     sum);
    return Status::Ok();
  }
  const ScanSubmapMatcher matcher(sonar.scans, o);
  RelativeDeadReckoning relative(sonar.increments, o);
  MatchSubmapPairs(matcher, o, chained ? &relative : nullptr, out, sum);
  return Status::Ok();
}

}  // namespace auvslam
