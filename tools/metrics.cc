#include "tools/metrics.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "datasets/dataset.h"
#include "datasets/number_format.h"

namespace auvslam {

bool ParseAlignment(const std::string& s, Alignment* a) {
  if (s == "none")
    *a = Alignment::kNone;
  else if (s == "se2")
    *a = Alignment::kSE2;
  else if (s == "se3")
    *a = Alignment::kSE3;
  else
    return false;
  return true;
}

namespace {

const SE3& PoseOf(const StampedPose& p) { return p.pose; }
SE3 PoseOf(const GroundTruthPose& p) { return ToStampedPose(p).pose; }

template <class Ref>
SE3 Interpolate(const Ref& a, const Ref& b, Time t) {
  const double u = (t - a.t).seconds() / (b.t - a.t).seconds();
  const SE3 pa = PoseOf(a), pb = PoseOf(b);
  const Eigen::Vector3d p = (1 - u) * pa.translation() + u * pb.translation();
  return SE3(pa.quaternion().slerp(u, pb.quaternion()), p);
}

// Associate's pairing as the matched estimates' indices and the reference
// poses at their times (no copies of the estimates and their covariances).
template <class Ref>
void AssociateIndices(const std::vector<StampedPose>& est,
                      const std::vector<Ref>& ref, double max_dt,
                      std::vector<size_t>* ei, std::vector<SE3>* rp) {
  ei->clear();
  rp->clear();
  if (ref.empty()) return;
  size_t j = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    const StampedPose& e = est[i];
    while (j + 1 < ref.size() && ref[j + 1].t <= e.t) ++j;
    // ref[j].t <= e.t < ref[j+1].t (when inside the span).
    const double d0 = std::abs((e.t - ref[j].t).seconds());
    const double d1 =
        j + 1 < ref.size() ? std::abs((ref[j + 1].t - e.t).seconds()) : 1e300;
    if (std::min(d0, d1) <= max_dt) {
      rp->push_back(d0 <= d1 ? PoseOf(ref[j]) : PoseOf(ref[j + 1]));
    } else if (j + 1 < ref.size() && ref[j].t <= e.t) {
      rp->push_back(Interpolate(ref[j], ref[j + 1], e.t));
    } else {
      continue;  // outside the reference's time span
    }
    ei->push_back(i);
  }
}

}  // namespace

void Associate(const std::vector<StampedPose>& est,
               const std::vector<StampedPose>& ref, double max_dt,
               std::vector<StampedPose>* em, std::vector<StampedPose>* rm) {
  std::vector<size_t> ei;
  std::vector<SE3> rp;
  AssociateIndices(est, ref, max_dt, &ei, &rp);
  em->clear();
  rm->clear();
  for (size_t k = 0; k < ei.size(); ++k) {
    em->push_back(est[ei[k]]);
    rm->push_back({est[ei[k]].t, rp[k], std::nullopt});
  }
}

SE3 AlignTrajectories(const std::vector<Eigen::Vector3d>& est,
                      const std::vector<Eigen::Vector3d>& ref,
                      Alignment alignment) {
  if (alignment == Alignment::kNone || est.size() < 2) return SE3();
  const int n = static_cast<int>(est.size());
  Eigen::Vector3d me = Eigen::Vector3d::Zero(), mr = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    me += est[i];
    mr += ref[i];
  }
  me /= n;
  mr /= n;
  const int d = alignment == Alignment::kSE2 ? 2 : 3;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(d, d);
  for (int i = 0; i < n; ++i)
    S += (ref[i] - mr).head(d) * (est[i] - me).head(d).transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(
      S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::MatrixXd D = Eigen::MatrixXd::Identity(d, d);
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0)
    D(d - 1, d - 1) = -1;
  const Eigen::MatrixXd Rd = svd.matrixU() * D * svd.matrixV().transpose();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R.topLeftCorner(d, d) = Rd;
  const Eigen::Vector3d t = mr - R * me;
  return SE3(Eigen::Quaterniond(R), t);
}

namespace {

constexpr double kMatchMaxDtS = 0.010;  // ComputeMetrics' max_dt_s

// ComputeMetrics on the pairing: the matched estimates' indices `ei` and
// the reference at their times `rm`.
Status MetricsOnMatched(const std::vector<StampedPose>& estimate,
                        const std::vector<size_t>& ei,
                        const std::vector<SE3>& rm, Alignment alignment,
                        TrajectoryMetrics* m,
                        const std::vector<double>& segment_lengths_m) {
  // The matched estimates, in place.
  struct Matched {
    const std::vector<StampedPose>& est;
    const std::vector<size_t>& index;
    const StampedPose& operator[](size_t k) const { return est[index[k]]; }
    size_t size() const { return index.size(); }
    bool empty() const { return index.empty(); }
  } em{estimate, ei};
  *m = TrajectoryMetrics();
  m->matched = static_cast<long>(em.size());
  if (em.empty())
    return Status::RunFailed(
        "no estimate pose falls inside the reference's time span");
  std::vector<Eigen::Vector3d> pe, pr;
  for (size_t i = 0; i < em.size(); ++i) {
    pe.push_back(em[i].pose.translation());
    pr.push_back(rm[i].translation());
  }
  const SE3 T = AlignTrajectories(pe, pr, alignment);
  double ss = 0, sum = 0;
  for (size_t i = 0; i < em.size(); ++i) {
    const double e = (T * pe[i] - pr[i]).norm();
    ss += e * e;
    sum += e;
    m->ate_max_m = std::max(m->ate_max_m, e);
    m->times_s.push_back(em[i].t.seconds());
    m->errors_m.push_back(e);
  }
  m->ate_rmse_m = std::sqrt(ss / em.size());
  m->ate_mean_m = sum / em.size();
  m->final_drift_m = (pe.back() - pr.back()).norm();
  for (size_t i = 1; i < pr.size(); ++i)
    m->distance_m += (pr[i] - pr[i - 1]).norm();
  // RPE, delta = 1 matched pose (evo's default): E = (Q_i^-1 Q_j)^-1 (P_i^-1
  // P_j).
  double st = 0, sr = 0;
  long k = 0;
  for (size_t i = 0; i + 1 < em.size(); ++i) {
    const SE3 dq = Between(rm[i], rm[i + 1]),
              dp = Between(em[i].pose, em[i + 1].pose);
    const SE3 E = dq.inverse() * dp;
    st += E.translation().squaredNorm();
    const double ang = LogSO3(E.rotation()).norm() * 180.0 / M_PI;
    sr += ang * ang;
    ++k;
  }
  if (k > 0) {
    m->rpe_trans_rmse_m = std::sqrt(st / k);
    m->rpe_rot_rmse_deg = std::sqrt(sr / k);
  }
  // RPE over distance segments (KITTI): path length along the reference.
  {
    std::vector<double> dist(em.size(), 0.0);
    for (size_t i = 1; i < em.size(); ++i)
      dist[i] = dist[i - 1] + (pr[i] - pr[i - 1]).norm();
    std::vector<double> lengths = segment_lengths_m;
    if (lengths.empty()) lengths = {10, 25, 50, 100, 200, 400, 800};
    double tp = 0, rp = 0;
    int used = 0;
    for (double d : lengths) {
      if (!(d > 0) || d > dist.back()) continue;
      TrajectoryMetrics::Segment seg;
      seg.length_m = d;
      size_t j = 0;
      for (size_t i = 0; i < em.size(); ++i) {
        j = std::max(j, i + 1);
        while (j < em.size() && dist[j] - dist[i] < d) ++j;
        if (j >= em.size()) break;
        const SE3 E = Between(rm[i], rm[j]).inverse() *
                      Between(em[i].pose, em[j].pose);
        seg.trans_pct += E.translation().norm() / d * 100;
        seg.rot_deg_per_100m +=
            LogSO3(E.rotation()).norm() * 180.0 / M_PI / d * 100;
        ++seg.pairs;
      }
      if (seg.pairs == 0) continue;
      seg.trans_pct /= seg.pairs;
      seg.rot_deg_per_100m /= seg.pairs;
      tp += seg.trans_pct, rp += seg.rot_deg_per_100m, ++used;
      m->segments.push_back(seg);
    }
    if (used > 0)
      m->rpe_dist_trans_pct = tp / used,
      m->rpe_dist_rot_deg_per_100m = rp / used;
  }
  // NEES of the horizontal position, when covariances exist (unaligned).
  if (alignment == Alignment::kNone) {
    double nees = 0;
    long n = 0;
    m->nees.assign(em.size(), std::numeric_limits<double>::quiet_NaN());
    for (size_t i = 0; i < em.size(); ++i) {
      if (!em[i].covariance) continue;
      const Eigen::Matrix2d P = em[i].covariance->template topLeftCorner<2, 2>();
      if (P.determinant() <= 1e-18) continue;
      const Eigen::Vector2d e = (pe[i] - pr[i]).head<2>();
      m->nees[i] = e.dot(P.ldlt().solve(e));
      nees += m->nees[i];
      ++n;
    }
    if (n == 0) m->nees.clear();
    if (n > 0) m->nees_mean = nees / n;
  }
  return Status::Ok();
}

template <class Ref>
Status ComputeMetricsOn(const std::vector<StampedPose>& estimate,
                        const std::vector<Ref>& reference, Alignment alignment,
                        TrajectoryMetrics* m,
                        const std::vector<double>& segment_lengths_m) {
  std::vector<size_t> ei;
  std::vector<SE3> rm;  // the reference at the matched estimates' times
  AssociateIndices(estimate, reference, kMatchMaxDtS, &ei, &rm);
  return MetricsOnMatched(estimate, ei, rm, alignment, m, segment_lengths_m);
}

}  // namespace

// AssociateIndices with the reference arriving one record at a time: the
// estimates before a record's time are paired with it and the record
// before it (the window AssociateIndices has for them), the rest with the
// last record when the stream ends.
StreamedReference::StreamedReference(const std::vector<StampedPose>* estimate)
    : estimate_(estimate) {}

void StreamedReference::Add(const GroundTruthPose& record) {
  if (records_ > 0) Decide(&record);
  prev_ = record;
  ++records_;
}

void StreamedReference::Finish() {
  if (records_ > 0) Decide(nullptr);
}

void StreamedReference::Decide(const GroundTruthPose* next) {
  const std::vector<StampedPose>& est = *estimate_;
  for (; next_estimate_ < est.size(); ++next_estimate_) {
    const StampedPose& e = est[next_estimate_];
    if (next && !(e.t < next->t)) break;
    const double d0 = std::abs((e.t - prev_.t).seconds());
    const double d1 = next ? std::abs((next->t - e.t).seconds()) : 1e300;
    if (std::min(d0, d1) <= kMatchMaxDtS) {
      at_matched_.push_back(d0 <= d1 ? PoseOf(prev_) : PoseOf(*next));
    } else if (next && prev_.t <= e.t) {
      at_matched_.push_back(Interpolate(prev_, *next, e.t));
    } else {
      continue;  // outside the reference's time span
    }
    matched_.push_back(next_estimate_);
  }
}

Status ComputeMetrics(const StreamedReference& reference, Alignment alignment,
                      TrajectoryMetrics* m,
                      const std::vector<double>& segment_lengths_m) {
  return MetricsOnMatched(*reference.estimate_, reference.matched_,
                          reference.at_matched_, alignment, m,
                          segment_lengths_m);
}

Status ComputeMetrics(const std::vector<StampedPose>& estimate,
                      const std::vector<StampedPose>& reference,
                      Alignment alignment, TrajectoryMetrics* m,
                      const std::vector<double>& segment_lengths_m) {
  return ComputeMetricsOn(estimate, reference, alignment, m, segment_lengths_m);
}

Status ComputeMetrics(const std::vector<StampedPose>& estimate,
                      const std::vector<GroundTruthPose>& reference,
                      Alignment alignment, TrajectoryMetrics* m,
                      const std::vector<double>& segment_lengths_m) {
  return ComputeMetricsOn(estimate, reference, alignment, m, segment_lengths_m);
}

Status ComputeRelationError(const std::vector<StampedPose>& estimate,
                            const std::string& path, RelationMetrics* m) {
  *m = RelationMetrics();
  std::ifstream in(path);
  if (!in)
    return Status::InvalidInput(path + ": cannot open the relations file");
  std::string line;
  int lineno = 0;
  double st = 0, st2 = 0, sr = 0, sr2 = 0;
  auto pose_at = [&](double t, SE3* out) {
    auto it = std::lower_bound(
        estimate.begin(), estimate.end(), t,
        [](const StampedPose& p, double x) { return p.t.seconds() < x; });
    if (it == estimate.end()) return false;
    if (std::fabs(it->t.seconds() - t) < 1e-9 || it == estimate.begin()) {
      if (std::fabs(it->t.seconds() - t) > 0.010) return false;
      *out = it->pose;
      return true;
    }
    const StampedPose& a = *(it - 1);
    const StampedPose& b = *it;
    const double s = (t - a.t.seconds()) / (b.t.seconds() - a.t.seconds());
    *out = SE3(a.pose.quaternion().slerp(s, b.pose.quaternion()),
               (1 - s) * a.pose.translation() + s * b.pose.translation());
    return true;
  };
  static const char* kFields[] = {"t_i", "t_j",  "x",     "y",
                                  "z",   "roll", "pitch", "yaw"};
  while (std::getline(in, line)) {
    ++lineno;
    const size_t c = line.find_first_not_of(" \t\r");
    if (c == std::string::npos || line[c] == '#') continue;
    std::istringstream ss(line);
    double v[8];
    for (int k = 0; k < 8; ++k) {
      std::string tok;
      if (!(ss >> tok))
        return Status::InvalidInput(path + ":" + std::to_string(lineno) +
                                    ": field '" + kFields[k] +
                                    "': missing (8 values per line)");
      char* end = nullptr;
      v[k] = std::strtod(tok.c_str(), &end);
      if (!end || *end || !std::isfinite(v[k]))
        return Status::InvalidInput(path + ":" + std::to_string(lineno) +
                                    ": field '" + kFields[k] +
                                    "': not a finite number: " + tok);
    }
    std::string extra;
    if (ss >> extra)
      return Status::InvalidInput(path + ":" + std::to_string(lineno) +
                                  ": more than 8 values");
    SE3 pi, pj;
    if (!pose_at(v[0], &pi) || !pose_at(v[1], &pj)) continue;
    const SE3 truth = SE3::FromRollPitchYaw(Eigen::Vector3d(v[2], v[3], v[4]),
                                            v[5], v[6], v[7]);
    const SE3 E = truth.inverse() * Between(pi, pj);
    const double et = E.translation().norm(),
                 er = LogSO3(E.rotation()).norm() * 180.0 / M_PI;
    st += et, st2 += et * et, sr += er, sr2 += er * er;
    ++m->relations;
  }
  if (m->relations == 0)
    return Status::InvalidInput(
        path + ": no relation falls inside the estimate's time span");
  m->trans_mean_m = st / m->relations;
  m->trans_rmse_m = std::sqrt(st2 / m->relations);
  m->rot_mean_deg = sr / m->relations;
  m->rot_rmse_deg = std::sqrt(sr2 / m->relations);
  return Status::Ok();
}

Status TrajectoryRegistrationError(const Dataset& dataset,
                                   const std::vector<StampedPose>& trajectory,
                                   const RegistrationErrorOptions& options,
                                   RegistrationErrorResult* result,
                                   const RegistrationErrorLayout& layout) {
  std::vector<std::pair<Time, SE3>> traj;
  traj.reserve(trajectory.size());
  for (const StampedPose& p : trajectory) traj.emplace_back(p.t, p.pose);
  return ComputeRegistrationError(
      DatasetPingSource(dataset, InterpolatingPoseAt(&traj)), options, result,
      layout);
}

}  // namespace auvslam
