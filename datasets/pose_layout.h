// The component orders of the project's pose vectors and covariances, by
// name, so that no index array is written as bare numbers.
//
// - A 6-DoF pose error or covariance (StampedPose::covariance, loop-closure
//   constraints, CONTRACTS.md): [x y z roll pitch yaw].
// - A planar filter state (PlanarPoseEkf, the EKF backends' poses, the
//   composed dead reckoning): [x y z yaw]; the same pose by name is
//   PlanarPose (datasets/planar_pose.h).
// - A dead-reckoning increment (PlanarIncrement::covariance, the u of
//   ComposePlanarPose): [dx dy dz dyaw], the planar state's order.
#ifndef AUVSLAM_DATASETS_POSE_LAYOUT_H_
#define AUVSLAM_DATASETS_POSE_LAYOUT_H_

#include <array>

namespace auvslam {

// [x y z roll pitch yaw].
struct Pose6 {
  static constexpr int kX = 0, kY = 1, kZ = 2, kRoll = 3, kPitch = 4, kYaw = 5;
};
// [x y], [x y yaw] and [x y z yaw] within a 6-DoF pose.
inline constexpr std::array<int, 2> kPose6Xy = {Pose6::kX, Pose6::kY};
inline constexpr std::array<int, 3> kPose6XyYaw = {Pose6::kX, Pose6::kY,
                                                   Pose6::kYaw};
inline constexpr std::array<int, 4> kPose6XyzYaw = {Pose6::kX, Pose6::kY,
                                                    Pose6::kZ, Pose6::kYaw};

// [x y z yaw].
struct PlanarState {
  static constexpr int kX = 0, kY = 1, kZ = 2, kYaw = 3;
};
// [x y yaw] and all four within a planar state.
inline constexpr std::array<int, 3> kPlanarXyYaw = {
    PlanarState::kX, PlanarState::kY, PlanarState::kYaw};
inline constexpr std::array<int, 4> kPlanarXyzYaw = {
    PlanarState::kX, PlanarState::kY, PlanarState::kZ, PlanarState::kYaw};

// [dx dy dz dyaw].
struct IncrementLayout {
  static constexpr int kDx = 0, kDy = 1, kDz = 2, kDyaw = 3;
};
// [dx dy dyaw] (the SE(2) part) within an increment.
inline constexpr std::array<int, 3> kIncrementDxDyDyaw = {
    IncrementLayout::kDx, IncrementLayout::kDy, IncrementLayout::kDyaw};

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_POSE_LAYOUT_H_
