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
#include "datasets/status.h"
#include "frontend/registration_error.h"

namespace auvslam {

struct StampedPose {
  Time t;
  SE3 pose;
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
};

enum class Alignment { kNone, kSE2, kSE3 };
bool ParseAlignment(const std::string& s, Alignment* a);

struct TrajectoryMetrics {
  long matched = 0;
  double ate_rmse_m = 0, ate_max_m = 0, ate_mean_m = 0;
  double rpe_trans_rmse_m = 0, rpe_rot_rmse_deg = 0;
  double final_drift_m = 0;  // unaligned, last matched pose
  std::optional<double> nees_mean;  // horizontal position NEES (2 dof), unaligned only
  std::vector<double> times_s, errors_m;  // per matched pose, for plots
};

// Reads a TUM file (`t x y z qx qy qz qw`, '#' comments); errors name line and field.
Status ReadTum(const std::string& path, std::vector<StampedPose>* poses);
Status WriteTum(const std::string& path, const std::vector<StampedPose>& poses);

// Pairs each estimate pose with the reference at its time: the nearest
// reference within `max_dt_s`, else the reference interpolated between its
// neighbours (estimates outside the reference's time span are dropped).
void Associate(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& reference,
               double max_dt_s, std::vector<StampedPose>* est_matched, std::vector<StampedPose>* ref_matched);

// Rigid transform T minimising sum |ref_i - T est_i|^2 (Umeyama 1991 without
// scale); SE(2) keeps rotation about z only (and z offset).
SE3 AlignTrajectories(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& ref,
                      Alignment alignment);

Status ComputeMetrics(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& reference,
                      Alignment alignment, TrajectoryMetrics* metrics);

// Map registration error (seed 001 §3.8) of a trajectory: the dataset's
// multibeam pings georeferenced with it, scored by frontend/'s Algorithm 5.
Status TrajectoryRegistrationError(const std::string& dataset_dir, const std::vector<StampedPose>& trajectory,
                                   const RegistrationErrorOptions& options, RegistrationErrorResult* result);

std::vector<StampedPose> ToStamped(const std::vector<TrajectoryPose>& trajectory);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_METRICS_H_
