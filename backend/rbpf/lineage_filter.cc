#include "backend/rbpf/lineage_filter.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "datasets/pose_layout.h"
#include "frontend/backend_common.h"

namespace auvslam {

void LineageParticleFilter::StartLineages(const BackendContext& c,
                                          const LineageFilterOptions& options,
                                          uint64_t rng_stream,
                                          std::unique_ptr<LineageMap> map,
                                          bool headings) {
  o_ = options;
  ParseResamplingScheme(o_.resampling, &scheme_);
  headings_ = headings;
  threads_ = std::max(1, c.threads);
  rng_ = Rng::Substream(c.seed, rng_stream);
  map_ = std::move(map);
  tree_.Reset(o_.particles);
  logw_.assign(o_.particles, 0.0);
  nav_.rpy_rad = c.start.rpy_rad;
  nav_.depth_m = c.start.position_m.z();
}

void LineageParticleFilter::FollowNavigation(const OdometryIncrement& inc) {
  nav_.rpy_rad = inc.rpy_rad;
  nav_.depth_m = inc.depth_m;
  nav_.depth_std_m = inc.depth_std_m;
  nav_.yaw_std_rad = inc.yaw_std_rad;
}

void LineageParticleFilter::RecordStep(Time t,
                                       const std::vector<Eigen::Vector2d>& xy,
                                       const std::vector<double>& yaw) {
  const int n = static_cast<int>(xy.size());
  // The cloud's mean position; headings relative to the first particle's.
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const Eigen::Vector2d& x : xy) m += Eigen::Vector3d(x.x(), x.y(), 0);
  m /= n;
  m(2) = headings_ ? yaw[0] : 0;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d d(xy[k].x() - m(0), xy[k].y() - m(1),
                            headings_ ? WrapAngle(yaw[k] - m(2)) : 0);
    C += d * d.transpose();
  }
  C /= std::max(1, n - 1);
  C.topLeftCorner<2, 2>() += kernel_cov_;
  const Step st{t, nav_.depth_m, nav_.rpy_rad.cast<float>(), C.cast<float>()};
  if (!steps_.empty() && steps_.back().t == t) {
    steps_.back() = st;  // same instant again: replace
  } else {
    steps_.push_back(st);
    history_.AddStep();
  }
  for (int k = 0; k < n; ++k) {
    if (headings_)
      history_.Record(tree_.leaf(k), xy[k].cast<float>(),
                      static_cast<float>(yaw[k]));
    else
      history_.Record(tree_.leaf(k), xy[k].cast<float>());
  }
  if (o_.snapshot_interval_s > 0 &&
      (clouds_.empty() ||
       t.seconds() >= clouds_.back().t.seconds() + o_.snapshot_interval_s)) {
    CloudSnapshot snap;
    snap.t = t;
    for (const Eigen::Vector2d& x : xy) snap.xy.push_back(x.cast<float>());
    clouds_.push_back(std::move(snap));
  }
}

void LineageParticleFilter::RecordStep(Time t, const std::vector<SE2>& poses) {
  std::vector<Eigen::Vector2d> xy(poses.size());
  std::vector<double> yaw(poses.size());
  for (size_t k = 0; k < poses.size(); ++k)
    xy[k] = poses[k].translation(), yaw[k] = poses[k].yaw();
  RecordStep(t, xy, yaw);
}

bool LineageParticleFilter::ResampleIfDegenerate(std::vector<int>* parents) {
  const int n = particles();
  const std::vector<double> w = NormalizeLogWeights(logw_);
  const double ess = EffectiveSampleSize(w);
  const bool degenerate = ess < o_.ess_threshold * n;
  ess_.push_back({steps_.empty() ? 0.0 : steps_.back().t.seconds(), ess / n,
                  degenerate ? 1.0 : 0.0});
  if (!degenerate) return false;
  const auto t0 = Clock::now();
  *parents = Resample(w, n, scheme_, &rng_);
  // New leaves start their trajectory segments at the next step.
  tree_.Resample(*parents, this);
  std::fill(logw_.begin(), logw_.end(), 0.0);
  ++resamplings_;
  resample_s_ += Since(t0);
  return true;
}

void LineageParticleFilter::SubtractMaxLogWeight() {
  const double m = *std::max_element(logw_.begin(), logw_.end());
  for (double& l : logw_) l -= m;
}

void LineageParticleFilter::FindOwners(uint32_t step) {
  if (stamp_.size() < static_cast<size_t>(tree_.capacity()))
    stamp_.resize(tree_.capacity(), 0);
  if (++serial_ == 0) std::fill(stamp_.begin(), stamp_.end(), 0), serial_ = 1;
  owners_.clear();
  for (int k = 0; k < tree_.particles(); ++k) {
    const Node owner = history_.OwnerOf(tree_, tree_.leaf(k), step);
    if (owner == AncestryTree::kNone || stamp_[owner] == serial_) continue;
    stamp_[owner] = serial_;
    owners_.push_back({owner, k});
  }
  std::sort(owners_.begin(), owners_.end(),
            [](const Owner& a, const Owner& b) { return a.node < b.node; });
}

int LineageParticleFilter::StepNear(Time t, double tolerance_s) const {
  const auto it = std::lower_bound(
      steps_.begin() + prior_steps_, steps_.end(), t,
      [](const Step& s, Time x) { return s.t.seconds() < x.seconds(); });
  int best = -1;
  double bd = tolerance_s + 1e-9;
  for (auto c : {it, it == steps_.begin() ? it : it - 1}) {
    if (c == steps_.end()) continue;
    const double d = std::fabs((c->t - t).seconds());
    if (d <= bd) bd = d, best = static_cast<int>(c - steps_.begin());
  }
  return best;
}

bool LineageParticleFilter::WeightByConstraint(
    const LoopConstraint& lc, const ConstraintWeightingOptions& o,
    const std::vector<Eigen::Vector2d>& xy_now) {
  const int from = StepNear(lc.t_from, o.constraint_time_tolerance_s);
  const uint32_t now = last_step();
  if (from < 0 || static_cast<uint32_t>(from) >= now ||
      StepNear(lc.t_to, o.constraint_time_tolerance_s) !=
          static_cast<int>(now)) {
    ++constraints_unplaced_;
    return false;
  }
  const Eigen::Matrix2d S = lc.covariance.topLeftCorner<2, 2>();
  Eigen::LLT<Eigen::Matrix2d> llt(S);
  if (llt.info() != Eigen::Success) {
    ++constraints_rejected_;
    return false;
  }
  const double log_norm =
      -std::log(2 * M_PI) -
      std::log(llt.matrixL().toDenseMatrix().diagonal().prod());
  const Eigen::Vector2d z = lc.relative.head<2>();
  std::vector<Eigen::Vector2d> rel(xy_now.size());
  for (size_t i = 0; i < xy_now.size(); ++i) {
    const Node owner = history_.OwnerOf(tree_, tree_.leaf(i), from);
    if (owner == AncestryTree::kNone) {
      ++constraints_unplaced_;
      return false;
    }
    const double yaw0 = headings_ ? history_.YawAt(owner, from) : StepYaw(from);
    rel[i] = Eigen::Rotation2Dd(-yaw0) *
             (xy_now[i] - history_.PositionAt(owner, from).cast<double>());
  }
  double inlier = 0;
  AddRobustLogLikelihood(
      [&](size_t i) {
        const Eigen::Vector2d w = llt.matrixL().solve(z - rel[i]);
        return log_norm - 0.5 * w.squaredNorm();
      },
      2, o.constraint_outlier_window_m, o.constraint_outlier_prob,
      [&](size_t, double rho) { inlier += rho; });
  (inlier >= 0.5 * xy_now.size() ? constraints_used_ : constraints_rejected_)++;
  return true;
}

void LineageParticleFilter::SampleMapMemory() {
  peak_map_bytes_ = std::max(peak_map_bytes_, map_->MemoryBytes());
}

int LineageParticleFilter::SelectParticle() {
  return static_cast<int>(std::max_element(logw_.begin(), logw_.end()) -
                          logw_.begin());
}

Status LineageParticleFilter::Finish(BackendResult* result) {
  BeforeSelection();
  const int best = SelectParticle();
  const Node leaf = tree_.leaf(best);
  const std::vector<Eigen::Vector2f> xy = history_.Path(tree_, leaf);
  const std::vector<float> yaw =
      headings_ ? history_.YawPath(tree_, leaf) : std::vector<float>();
  for (size_t k = prior_steps_; k < steps_.size(); ++k) {
    const Step& st = steps_[k];
    const Eigen::Vector3d p(xy[k].x(), xy[k].y(), st.z);
    // Position-only particles: the navigation heading, the cloud's [x, y].
    AppendOrReplace(
        &result->trajectory,
        headings_
            ? PlanarTrajectoryPose(st.t, p, st.rpy.x(), st.rpy.y(), yaw[k],
                                   st.cov.cast<double>(), kPose6XyYaw)
            : PlanarTrajectoryPose(st.t, p, st.rpy.x(), st.rpy.y(), st.rpy.z(),
                                   st.cov.topLeftCorner<2, 2>().cast<double>(),
                                   kPose6Xy));
  }
  result->map = map_->Render(tree_, leaf);
  result->clouds = std::move(clouds_);
  result->ess_over_time = std::move(ess_);
  auto& c = result->summary.counters;
  c["particles"] = o_.particles;
  c["resamplings"] = resamplings_;
  c["map_entries"] = static_cast<double>(map_->Entries());
  c["map_peak_mb"] = peak_map_bytes_ / 1048576.0;
  c["history_mb"] = history_.MemoryBytes() / 1048576.0;
  c["tree_nodes"] = tree_.live_nodes();
  c["selected_particle"] = best;
  c["time_resample_s"] = resample_s_;  // wall time: resampling, pruning
  c["time_map_insert_s"] = insert_s_;  // map updates
  if (constraints_used_ + constraints_rejected_ + constraints_unplaced_ > 0) {
    c["loop_closures_used"] = constraints_used_;
    c["loop_closures_rejected"] = constraints_rejected_;
    c["loop_closures_unplaced"] = constraints_unplaced_;
  }
  AddCounters(&c);
  return Status::Ok();
}

// Tree listener: the map first (it reads the segments), then the history.
void LineageParticleFilter::Merge(Node child, Node into) {
  map_->Merge(child, into);
  history_.Merge(child, into);
}
void LineageParticleFilter::Remove(Node node) {
  map_->Remove(node);
  history_.Remove(node);
}
void LineageParticleFilter::Settle() { map_->Settle(); }
void LineageParticleFilter::Relabel(const std::vector<Node>& new_id) {
  map_->Relabel(new_id);
  history_.Relabel(new_id);
  std::fill(stamp_.begin(), stamp_.end(), 0);
}

}  // namespace auvslam
