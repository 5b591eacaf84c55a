// `ekf` carries both the yaw-rate bias (PlanarPoseEkf::AddYawRateBias) and
// the navigation errors (NavigationErrorOptions::AddTo) in one filter: the
// two sets of states must keep their own indices.
#include <gtest/gtest.h>

#include <cmath>

#include "datasets/random.h"
#include "frontend/navigation_errors.h"
#include "frontend/pose_filter.h"

namespace auvslam {
namespace {

PlanarPoseEkf Filter(bool gyro, const NavigationErrorOptions& errors) {
  PlanarPoseEkf f;
  f.Initialize(Time::FromSeconds(0), PlanarPose{1, 2, 3, 0.4},
               Eigen::Matrix4d::Identity() * 0.01);
  if (gyro) f.AddYawRateBias(20 * M_PI / 180 / 3600, 600);  // as ekf does
  errors.AddTo(&f);
  return f;
}

// At the prior (all error states 0) the means agree, and each set of
// states' cross-covariances with the pose evolve as in a filter with that
// set alone: [pose, gyro bias] as with the bias only, [pose, errors] as
// with the errors only, and the two sets stay uncorrelated.
TEST(EkfNavigationErrors, GyroBiasAndErrorStatesKeepTheirIndices) {
  NavigationErrorOptions errors;
  errors.heading_bias_std_deg = 0.5;
  errors.compass_deviation_std_deg = 0.3;
  errors.dvl_scale_std = 0.01;
  errors.heading_gm_std_deg = 0.2;
  PlanarPoseEkf both = Filter(true, errors),
                gyro = Filter(true, NavigationErrorOptions()),
                nav = Filter(false, errors);
  ASSERT_EQ(both.full_covariance().rows(), 4 + 1 + 6 + 1);
  Rng rng(2);
  for (int k = 0; k < 50; ++k) {
    PlanarIncrement inc;
    inc.t_from = Time::FromSeconds(k);
    inc.t_to = Time::FromSeconds(k + 1);
    inc.delta = SE2(1 + rng.Gaussian(0, 0.1), rng.Gaussian(0, 0.1),
                    rng.Gaussian(0, 0.2));
    inc.covariance = Eigen::Vector4d(1e-4, 1e-4, 1e-6, 1e-6).asDiagonal();
    for (PlanarPoseEkf* f : {&both, &gyro, &nav}) f->Predict(inc);
  }
  const Eigen::MatrixXd &Pb = both.full_covariance(),
                        &Pg = gyro.full_covariance(),
                        &Pn = nav.full_covariance();
  EXPECT_LT((both.pose().ToVector() - gyro.pose().ToVector()).norm(), 1e-12);
  // The gyro bias at index 4 in both filters, the errors after it.
  EXPECT_LT((Pb.block(0, 4, 5, 1) - Pg.block(0, 4, 5, 1)).norm(),
            1e-12 * Pg.norm());
  EXPECT_GT(Pg.block(0, 4, 4, 1).norm(), 0);
  EXPECT_LT((Pb.block(0, 5, 4, 7) - Pn.block(0, 4, 4, 7)).norm(),
            1e-12 * Pn.norm());
  EXPECT_LT((Pb.block(5, 5, 7, 7) - Pn.block(4, 4, 7, 7)).norm(),
            1e-12 * Pn.norm());
  EXPECT_EQ(Pb.block(4, 5, 1, 7).norm(), 0);
  EXPECT_GT(Pn.block(0, 4, 2, 7).norm(), 0);
}

}  // namespace
}  // namespace auvslam
