#include "frontend/backend_common.h"

#include "datasets/pose_layout.h"

namespace auvslam {

StampedPose PlanarTrajectoryPose(Time t, const Eigen::Vector3d& xyz,
                                 double roll, double pitch, double yaw,
                                 const Eigen::MatrixXd& cov, const int* idx,
                                 int n) {
  StampedPose p;
  p.t = t;
  p.pose = SE3::FromRollPitchYaw(xyz, roll, pitch, yaw);
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) C(idx[i], idx[j]) = cov(i, j);
  p.covariance = C;
  return p;
}

StampedPose PlanarTrajectoryPose(Time t, const PlanarPoseEkf& f,
                                 const Eigen::Vector2d& rp) {
  const PlanarPose x = f.pose();
  return PlanarTrajectoryPose(t, x.xyz_m(), rp(0), rp(1), x.yaw_rad,
                              f.covariance(), kPose6XyzYaw);
}

void AppendOrReplace(std::vector<StampedPose>* trajectory,
                     const StampedPose& p) {
  if (!trajectory->empty() && trajectory->back().t == p.t)
    trajectory->back() = p;
  else
    trajectory->push_back(p);
}

}  // namespace auvslam
