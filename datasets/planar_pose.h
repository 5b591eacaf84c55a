// A planar pose [x y z yaw] by name: the pose the planar filters report
// (PlanarPoseEkf::pose), the dead reckoning's, ICP's guess and result, a
// submap's anchor. Where the same four numbers are a filter state or enter
// a matrix product they stay an Eigen vector in the PlanarState order
// (datasets/pose_layout.h); ToVector and FromVector convert, exactly.
#ifndef AUVSLAM_DATASETS_PLANAR_POSE_H_
#define AUVSLAM_DATASETS_PLANAR_POSE_H_

#include <Eigen/Core>

#include "datasets/pose_layout.h"
#include "datasets/se2.h"

namespace auvslam {

struct PlanarPose {
  double x_m = 0, y_m = 0;  // horizontal position
  double z_m = 0;           // vertical position (the depth in AUV datasets)
  double yaw_rad = 0;       // heading about z

  // [x y z yaw] in the PlanarState order.
  Eigen::Vector4d ToVector() const {
    Eigen::Vector4d v;
    v(PlanarState::kX) = x_m;
    v(PlanarState::kY) = y_m;
    v(PlanarState::kZ) = z_m;
    v(PlanarState::kYaw) = yaw_rad;
    return v;
  }
  static PlanarPose FromVector(const Eigen::Vector4d& v) {
    return {v(PlanarState::kX), v(PlanarState::kY), v(PlanarState::kZ),
            v(PlanarState::kYaw)};
  }
  // The horizontal part, x, y and yaw (SE2 wraps the yaw to (-pi, pi]).
  SE2 ToSe2() const { return SE2(x_m, y_m, yaw_rad); }
  Eigen::Vector2d xy_m() const { return Eigen::Vector2d(x_m, y_m); }
  Eigen::Vector3d xyz_m() const { return Eigen::Vector3d(x_m, y_m, z_m); }
};

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_PLANAR_POSE_H_
