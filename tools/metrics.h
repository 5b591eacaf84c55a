// Trajectory metrics (formulas in docs/METRICS.md), defined as evo defines
// them so that numbers agree: ATE after an optional rigid alignment
// (Umeyama, no scale), RPE between consecutive matched poses, final drift,
// and NEES when the estimate carries covariances.
#ifndef AUVSLAM_TOOLS_METRICS_H_
#define AUVSLAM_TOOLS_METRICS_H_

#include <optional>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "datasets/se3.h"
#include "datasets/stamped_pose.h"
#include "datasets/status.h"
#include "datasets/tum.h"
#include "frontend/registration_error.h"

namespace auvslam {

enum class Alignment { kNone, kSE2, kSE3 };
bool ParseAlignment(const std::string& s, Alignment* a);

struct TrajectoryMetrics {
  long matched = 0;
  double ate_rmse_m = 0, ate_max_m = 0, ate_mean_m = 0;
  double rpe_trans_rmse_m = 0, rpe_rot_rmse_deg = 0;
  double final_drift_m = 0;  // unaligned, last matched pose
  // Path length of the reference over the matched poses, m: the "distance
  // travelled" that AUV navigation drift is quoted against (final_drift_m /
  // distance_m, %).
  double distance_m = 0;
  std::optional<double>
      nees_mean;  // horizontal position NEES (2 dof), unaligned only
  // RPE over distance segments (KITTI style): for every matched pose i and
  // segment length d, the first j with path length(i, j) >= d (reference);
  // per length the mean translation error / d (%) and rotation error / d.
  struct Segment {
    double length_m = 0;
    long pairs = 0;
    double trans_pct = 0;         // mean ||trans(E_ij)|| / d * 100
    double rot_deg_per_100m = 0;  // mean angle(E_ij) / d * 100
  };
  std::vector<Segment> segments;
  double rpe_dist_trans_pct = 0;  // mean over the lengths that had pairs
  double rpe_dist_rot_deg_per_100m = 0;
  std::vector<double> times_s, errors_m;  // per matched pose, for plots
  // Per matched pose, the horizontal-position NEES (NaN where the estimate
  // has no usable covariance); unaligned metrics only, else empty.
  std::vector<double> nees;
};

// Pairs each estimate pose with the reference at its time: the nearest
// reference within `max_dt_s`, else the reference interpolated between its
// neighbours (estimates outside the reference's time span are dropped).
void Associate(const std::vector<StampedPose>& estimate,
               const std::vector<StampedPose>& reference, double max_dt_s,
               std::vector<StampedPose>* est_matched,
               std::vector<StampedPose>* ref_matched);

// Rigid transform T minimising sum |ref_i - T est_i|^2 (Umeyama 1991 without
// scale); SE(2) keeps rotation about z only (and z offset).
SE3 AlignTrajectories(const std::vector<Eigen::Vector3d>& est,
                      const std::vector<Eigen::Vector3d>& ref,
                      Alignment alignment);

// `segment_lengths_m` empty: 10, 25, 50, 100, 200, 400, 800 m (those
// shorter than the reference path).
Status ComputeMetrics(const std::vector<StampedPose>& estimate,
                      const std::vector<StampedPose>& reference,
                      Alignment alignment, TrajectoryMetrics* metrics,
                      const std::vector<double>& segment_lengths_m = {});
// The same against a dataset's ground truth as it is stored (each pose as
// ToStampedPose gives it, without a 360-byte StampedPose per record).
Status ComputeMetrics(const std::vector<StampedPose>& estimate,
                      const std::vector<GroundTruthPose>& reference,
                      Alignment alignment, TrajectoryMetrics* metrics,
                      const std::vector<double>& segment_lengths_m = {});

// The pairing of ComputeMetrics (nearest reference within 10 ms, else
// interpolated) built from the dataset's ground truth streamed in time
// order, one record at a time, so that the reference is never held: Add
// every record, then Finish. Holds an index and a pose per matched
// estimate; `estimate` must outlive it.
class StreamedReference {
 public:
  explicit StreamedReference(const std::vector<StampedPose>* estimate);
  void Add(const GroundTruthPose& record);
  void Finish();
  long records() const { return records_; }

 private:
  friend Status ComputeMetrics(const StreamedReference& reference,
                               Alignment alignment, TrajectoryMetrics* metrics,
                               const std::vector<double>& segment_lengths_m);
  // Pairs the estimates before `next`'s time (all of them when null) with
  // the reference between prev_ and `next`.
  void Decide(const GroundTruthPose* next);
  const std::vector<StampedPose>* estimate_;
  size_t next_estimate_ = 0;
  long records_ = 0;
  GroundTruthPose prev_;
  std::vector<size_t> matched_;  // estimate indices
  std::vector<SE3> at_matched_;  // the reference at their times
};
// ComputeMetrics against the streamed reference (after Finish): the same
// numbers as against the whole ground truth.
Status ComputeMetrics(const StreamedReference& reference, Alignment alignment,
                      TrajectoryMetrics* metrics,
                      const std::vector<double>& segment_lengths_m = {});

// Relation error (Kümmerle et al. 2009): relations t_i t_j x y z roll pitch
// yaw (the true pose at t_j in the frame at t_i, one per line, '#'
// comments); the estimate's relative pose at the same times (interpolated)
// against each: mean and RMS translation error, mean and RMS angle.
struct RelationMetrics {
  long relations = 0;  // relations whose both times fall inside the estimate
  double trans_mean_m = 0, trans_rmse_m = 0, rot_mean_deg = 0, rot_rmse_deg = 0;
};
Status ComputeRelationError(const std::vector<StampedPose>& estimate,
                            const std::string& relations_path,
                            RelationMetrics* metrics);

// Map registration error (Barkby et al. 2012 §3.8) of a trajectory: the
// dataset's multibeam pings georeferenced with it as they are read (none
// held), scored by frontend/'s Algorithm 5.
Status TrajectoryRegistrationError(const Dataset& dataset,
                                   const std::vector<StampedPose>& trajectory,
                                   const RegistrationErrorOptions& options,
                                   RegistrationErrorResult* result,
                                   const RegistrationErrorLayout& layout = {});

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_METRICS_H_
