// What several backends share, below the backend layer (backends never
// include each other): the trajectory poses of the planar-state backends,
// the heading options of those that predict with dead-reckoning increments,
// the filters' innovation statistics, and DescribeConfig for an options
// struct.
#ifndef AUVSLAM_FRONTEND_BACKEND_COMMON_H_
#define AUVSLAM_FRONTEND_BACKEND_COMMON_H_

#include <Eigen/Core>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "datasets/config_binder.h"
#include "datasets/stamped_pose.h"
#include "datasets/status.h"
#include "datasets/yaml_config.h"
#include "filters/kalman.h"
#include "frontend/pose_filter.h"

namespace auvslam {

// A pose of a planar-state backend: translation, roll/pitch (observed by
// the navigation filter) and yaw, with the state covariance `cov` (k x k)
// placed at rows/columns `idx` (n of them, n = k) of the 6 x 6 over
// [x y z roll pitch yaw] (datasets/pose_layout.h names them).
StampedPose PlanarTrajectoryPose(Time t, const Eigen::Vector3d& xyz,
                                 double roll, double pitch, double yaw,
                                 const Eigen::MatrixXd& cov, const int* idx,
                                 int n);
template <size_t N>
StampedPose PlanarTrajectoryPose(Time t, const Eigen::Vector3d& xyz,
                                 double roll, double pitch, double yaw,
                                 const Eigen::MatrixXd& cov,
                                 const std::array<int, N>& idx) {
  return PlanarTrajectoryPose(t, xyz, roll, pitch, yaw, cov, idx.data(),
                              static_cast<int>(N));
}
// The same for a PlanarPoseEkf's pose [x, y, z, yaw] and covariance, with
// roll and pitch from the navigation filter.
StampedPose PlanarTrajectoryPose(Time t, const PlanarPoseEkf& filter,
                                 const Eigen::Vector2d& roll_pitch);
// Appends `p`, or replaces the last pose when it has the same time (several
// updates at one instant keep the latest estimate).
void AppendOrReplace(std::vector<StampedPose>* trajectory,
                     const StampedPose& p);

// Innovation consistency of a filter backend: the mean of NIS / dof over
// the applied updates (1 for a consistent filter; 95 % bounds of the mean
// of n values of chi2(d)/d: 1 +- 1.96 sqrt(2 / (d n))). Reported as
// nis_per_dof_mean and nis_updates.
// `series` keeps (t s, NIS / dof) of each applied update, in order, for
// the report's NIS-over-time plot (BackendResult::nis_over_time).
struct NisStats {
  double sum = 0;
  long n = 0;
  std::vector<std::array<double, 2>> series;
  void Add(const KalmanUpdateResult& r, Time t) {
    if (!(r.applied && r.dof > 0)) return;
    sum += r.nis / r.dof, ++n;
    series.push_back({t.seconds(), r.nis / r.dof});
  }
  void Report(std::map<std::string, double>* counters) const {
    if (n == 0) return;
    (*counters)["nis_per_dof_mean"] = sum / n;
    (*counters)["nis_updates"] = static_cast<double>(n);
  }
};

// Backend::DescribeConfig for a backend whose options struct is `Options`.
template <class Options>
Status DescribeOptions(const YamlMap& config, std::string* yaml) {
  Options o;
  if (Status s = LoadOptions(config, &o); !s.ok()) return s;
  *yaml = OptionsToYaml(o);
  return Status::Ok();
}

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_BACKEND_COMMON_H_
