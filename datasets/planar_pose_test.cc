// PlanarPose against the PlanarState order it converts to and from.
#include "datasets/planar_pose.h"

#include <gtest/gtest.h>

#include <cmath>

namespace auvslam {
namespace {

// Each named field is the state component PlanarState names, both ways,
// bit for bit.
TEST(PlanarPose, FieldsAreThePlanarStateComponents) {
  Eigen::Vector4d v;
  v(PlanarState::kX) = 1.25;
  v(PlanarState::kY) = -3.5;
  v(PlanarState::kZ) = 42.0;
  v(PlanarState::kYaw) = 0.1 + 0.2;  // not a short binary fraction
  const PlanarPose p = PlanarPose::FromVector(v);
  EXPECT_EQ(p.x_m, 1.25);
  EXPECT_EQ(p.y_m, -3.5);
  EXPECT_EQ(p.z_m, 42.0);
  EXPECT_EQ(p.yaw_rad, 0.1 + 0.2);
  EXPECT_EQ(p.ToVector(), v);
  const PlanarPose q{7, 8, 9, -1};
  EXPECT_EQ(PlanarPose::FromVector(q.ToVector()).ToVector(), q.ToVector());
  EXPECT_EQ(q.ToVector()(PlanarState::kYaw), -1);
  EXPECT_EQ(q.xyz_m(), Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(q.xy_m(), Eigen::Vector2d(7, 8));
}

// The horizontal part keeps x and y and wraps the yaw; z is dropped.
TEST(PlanarPose, ToSe2IsTheHorizontalPart) {
  const SE2 t = PlanarPose{2, -1, 30, 3 * M_PI / 2}.ToSe2();
  EXPECT_EQ(t.x(), 2);
  EXPECT_EQ(t.y(), -1);
  EXPECT_NEAR(t.yaw(), -M_PI / 2, 1e-12);
}

}  // namespace
}  // namespace auvslam
