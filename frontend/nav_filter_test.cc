#include "frontend/nav_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "datasets/config_binder.h"
#include "datasets/random.h"
#include "frontend/pose_filter.h"

namespace auvslam {
namespace {

NavigationEkf::Vec RandomState(Rng* rng) {
  NavigationEkf::Vec x;
  for (int i = 0; i < NavigationEkf::kDim; ++i) x(i) = rng->Gaussian();
  x(NavigationEkf::kPitch) = rng->Uniform(-1.2, 1.2);
  return x;
}

TEST(NavigationEkf, PropagateJacobianMatchesNumericDifferentiation) {
  Rng rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const NavigationEkf::Vec x = RandomState(&rng);
    const double dt = rng.Uniform(0.01, 0.5);
    const NavigationEkf::Mat F = NavigationEkf::PropagateJacobian(x, dt);
    for (int j = 0; j < NavigationEkf::kDim; ++j) {
      const double h = 1e-6;
      NavigationEkf::Vec a = x, b = x;
      a(j) += h;
      b(j) -= h;
      const NavigationEkf::Vec col =
          (NavigationEkf::Propagate(a, dt) - NavigationEkf::Propagate(b, dt)) /
          (2 * h);
      EXPECT_TRUE(col.isApprox(F.col(j), 1e-6) ||
                  (col - F.col(j)).norm() < 1e-8)
          << "column " << j;
    }
  }
}

TEST(PlanarPose, RelativeAndComposeJacobiansMatchNumericDifferentiation) {
  Rng rng(2);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector4d a(rng.Gaussian(), rng.Gaussian(), rng.Gaussian(),
                            rng.Uniform(-3, 3));
    const Eigen::Vector4d b(rng.Gaussian(), rng.Gaussian(), rng.Gaussian(),
                            rng.Uniform(-3, 3));
    Eigen::Vector4d rel, out;
    Eigen::Matrix4d Ja, Jb, Jp, Ju;
    RelativePlanarPose(a, b, &rel, &Ja, &Jb);
    ComposePlanarPose(a, rel, &out, &Jp, &Ju);
    // Compose(a, Relative(a, b)) = b.
    EXPECT_NEAR(out(0), b(0), 1e-12);
    EXPECT_NEAR(out(1), b(1), 1e-12);
    EXPECT_NEAR(out(2), b(2), 1e-12);
    EXPECT_NEAR(WrapAngle(out(3) - b(3)), 0, 1e-12);
    for (int j = 0; j < 4; ++j) {
      const double h = 1e-6;
      Eigen::Vector4d ap = a, am = a, bp = b, bm = b, r1, r2, o1, o2;
      ap(j) += h;
      am(j) -= h;
      bp(j) += h;
      bm(j) -= h;
      Eigen::Matrix4d d1, d2;
      RelativePlanarPose(ap, b, &r1, &d1, &d2);
      RelativePlanarPose(am, b, &r2, &d1, &d2);
      EXPECT_LT(((r1 - r2) / (2 * h) - Ja.col(j)).norm(), 1e-6);
      RelativePlanarPose(a, bp, &r1, &d1, &d2);
      RelativePlanarPose(a, bm, &r2, &d1, &d2);
      EXPECT_LT(((r1 - r2) / (2 * h) - Jb.col(j)).norm(), 1e-6);
      ComposePlanarPose(ap, rel, &o1, &d1, &d2);
      ComposePlanarPose(am, rel, &o2, &d1, &d2);
      EXPECT_LT(((o1 - o2) / (2 * h) - Jp.col(j)).norm(), 1e-6);
      Eigen::Vector4d up = rel, um = rel;
      up(j) += h;
      um(j) -= h;
      ComposePlanarPose(a, up, &o1, &d1, &d2);
      ComposePlanarPose(a, um, &o2, &d1, &d2);
      EXPECT_LT(((o1 - o2) / (2 * h) - Ju.col(j)).norm(), 1e-6);
    }
  }
}

TEST(NavigationEkf, StaticDepthMatchesTheClosedForm) {
  // No process noise on depth, velocity known to be zero: the filter is the
  // static scalar estimator, posterior = precision-weighted mean.
  NavFilterOptions o;
  o.accel_std_mps2 = 0;
  o.init_velocity_std_mps = 1e-9;
  o.init_position_std_m = 2.0;
  NavigationEkf ekf(o);
  Eigen::Matrix<double, 6, 1> pose;
  pose << 0, 0, 10, 0, 0, 0;
  ekf.Initialize(Time::FromSeconds(0), pose);
  Rng rng(3);
  double info = 1 / 4.0, weighted = 10 / 4.0;
  for (int k = 1; k <= 50; ++k) {
    const double z = 12 + rng.Gaussian(0, 0.5);
    ekf.UpdateDepth(DepthRecord{Time::FromSeconds(k), z, 0.5});
    info += 1 / 0.25;
    weighted += z / 0.25;
  }
  EXPECT_NEAR(ekf.state()(NavigationEkf::kZ), weighted / info, 1e-6);
  EXPECT_NEAR(ekf.covariance()(NavigationEkf::kZ, NavigationEkf::kZ), 1 / info,
              1e-9);
}

TEST(NavigationEkf, CovarianceStaysSymmetricPositiveDefiniteAndYawWraps) {
  NavigationEkf ekf(NavFilterOptions{});
  Eigen::Matrix<double, 6, 1> pose;
  pose << 0, 0, 5, 0, 0, 3.0;
  ekf.Initialize(Time::FromSeconds(0), pose);
  ekf.StartIncrement();
  Rng rng(4);
  double yaw = 3.0;
  for (int k = 1; k <= 2000; ++k) {
    const Time t = Time::FromSeconds(k * 0.05);
    yaw = WrapAngle(yaw + 0.01);  // turning through +-pi
    AttitudeRecord a;
    a.t = t;
    a.yaw_rad = WrapAngle(yaw + rng.Gaussian(0, 0.001));
    a.rate_body_radps = Eigen::Vector3d(0, 0, 0.2);
    a.std_rad = Eigen::Vector3d::Constant(0.001);
    a.rate_std_radps = 0.005;
    ekf.UpdateAttitude(a);
    if (k % 4 == 0) {
      DvlRecord d;
      d.t = t;
      d.velocity_body_mps = Eigen::Vector3d(1.0 + rng.Gaussian(0, 0.01),
                                            rng.Gaussian(0, 0.01), 0);
      d.velocity_std_mps = Eigen::Vector3d::Constant(0.01);
      ekf.UpdateDvl(d, Eigen::Matrix3d::Identity());
    }
    if (k % 20 == 0)
      ekf.UpdateDepth(DepthRecord{t, 5 + rng.Gaussian(0, 0.05), 0.05});
    const NavigationEkf::Vec x = ekf.state();
    ASSERT_GT(x(NavigationEkf::kYaw), -M_PI);
    ASSERT_LE(x(NavigationEkf::kYaw), M_PI);
    const NavigationEkf::Mat P = ekf.covariance();
    ASSERT_LT((P - P.transpose()).norm(), 1e-12);
    ASSERT_GT(Eigen::SelfAdjointEigenSolver<NavigationEkf::Mat>(P)
                  .eigenvalues()
                  .minCoeff(),
              0.0);
  }
  // The yaw estimate followed the wrap-around turn.
  EXPECT_NEAR(WrapAngle(ekf.state()(NavigationEkf::kYaw) - yaw), 0.0, 0.01);
  const PlanarIncrement inc = ekf.Increment();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(inc.covariance)
                .eigenvalues()
                .minCoeff(),
            0.0);
}

// With no measurement between clone and query, the increment is the exact
// relative pose: chaining reproduces the filter's pose.
TEST(NavigationEkf, ChainedIncrementsReproduceThePredictedPose) {
  NavigationEkf ekf(NavFilterOptions{});
  Eigen::Matrix<double, 6, 1> pose;
  pose << 3, -2, 5, 0, 0, 0.5;
  ekf.Initialize(Time::FromSeconds(0), pose);
  // Give it a velocity and a turn rate, then only predict.
  DvlRecord d;
  d.t = Time::FromSeconds(0.1);
  d.velocity_body_mps = Eigen::Vector3d(1.0, 0.2, 0.05);
  d.velocity_std_mps = Eigen::Vector3d::Constant(0.001);
  ekf.UpdateDvl(d, Eigen::Matrix3d::Identity());
  AttitudeRecord a;
  a.t = Time::FromSeconds(0.1);
  a.yaw_rad = 0.5;
  a.rate_body_radps = Eigen::Vector3d(0, 0, 0.1);
  a.std_rad = Eigen::Vector3d::Constant(0.001);
  a.rate_std_radps = 0.005;
  ekf.UpdateAttitude(a);
  const NavigationEkf::Vec x0 = ekf.state();
  PlanarPoseEkf chain;
  chain.Initialize(ekf.time(), PlanarPose{x0(0), x0(1), x0(2), x0(5)},
                   Eigen::Matrix4d::Zero());
  ekf.StartIncrement();
  double last_var = 0;
  for (int k = 1; k <= 50; ++k) {
    ekf.Predict(Time::FromSeconds(0.1 + k * 0.5));
    chain.Predict(ekf.Increment());
    ekf.StartIncrement();
    const NavigationEkf::Vec x = ekf.state();
    EXPECT_NEAR(chain.pose().x_m, x(NavigationEkf::kX), 1e-9);
    EXPECT_NEAR(chain.pose().y_m, x(NavigationEkf::kY), 1e-9);
    EXPECT_NEAR(chain.pose().z_m, x(NavigationEkf::kZ), 1e-9);
    EXPECT_NEAR(WrapAngle(chain.pose().yaw_rad - x(NavigationEkf::kYaw)), 0,
                1e-9);
    // Chained uncertainty grows monotonically.
    const double var = chain.covariance()(0, 0) + chain.covariance()(1, 1);
    EXPECT_GT(var, last_var);
    last_var = var;
  }
}

// With measurements, later updates also refine the clone (that is the point
// of stochastic cloning); the chain stays within the filter's uncertainty.
TEST(NavigationEkf, ChainedIncrementsStayWithinTheFilterUncertainty) {
  NavigationEkf ekf(NavFilterOptions{});
  Eigen::Matrix<double, 6, 1> pose;
  pose << 3, -2, 5, 0, 0, 0.5;
  ekf.Initialize(Time::FromSeconds(0), pose);
  ekf.StartIncrement();
  PlanarPoseEkf chain;
  chain.Initialize(Time::FromSeconds(0), PlanarPose{3, -2, 5, 0.5},
                   Eigen::Matrix4d::Zero());
  for (int k = 1; k <= 300; ++k) {
    const Time t = Time::FromSeconds(k * 0.2);
    DvlRecord d;
    d.t = t;
    d.velocity_body_mps = Eigen::Vector3d(1.0, 0.1 * std::sin(k * 0.1), 0.02);
    d.velocity_std_mps = Eigen::Vector3d::Constant(0.005);
    ekf.UpdateDvl(d, Eigen::Matrix3d::Identity());
    AttitudeRecord a;
    a.t = t;
    a.yaw_rad = WrapAngle(0.5 + 0.02 * k);
    a.rate_body_radps = Eigen::Vector3d(0, 0, 0.1);
    a.std_rad = Eigen::Vector3d::Constant(0.001);
    a.rate_std_radps = 0.005;
    ekf.UpdateAttitude(a);
    if (k % 10 == 0) {
      chain.Predict(ekf.Increment());
      ekf.StartIncrement();
      const NavigationEkf::Vec x = ekf.state();
      const double sigma =
          std::sqrt(ekf.covariance()(0, 0) + ekf.covariance()(1, 1));
      EXPECT_LT(std::hypot(chain.pose().x_m - x(0), chain.pose().y_m - x(1)),
                3 * sigma + 1e-3);
    }
  }
}

TEST(PlanarPoseEkf, RangeUpdatesPullTowardsTheBeacons) {
  PlanarPoseEkf f;
  f.Initialize(Time::FromSeconds(0), PlanarPose{13, 5, 0, 0},
               Eigen::Matrix4d::Identity() * 25);
  const Eigen::Vector3d b1(0, 0, 0), b2(30, 0, 0), truth(10, 10, 0);
  for (int k = 0; k < 30; ++k) {
    f.UpdateRange(
        LblRangeRecord{Time::FromSeconds(k), 1, (truth - b1).norm(), 0.1}, b1,
        true, 0);
    f.UpdateRange(
        LblRangeRecord{Time::FromSeconds(k), 2, (truth - b2).norm(), 0.1}, b2,
        true, 0);
  }
  EXPECT_NEAR(f.pose().x_m, 10, 0.1);
  EXPECT_NEAR(f.pose().y_m, 10, 0.1);
}

// With a Huber threshold k, a range's log-likelihood is Gaussian up to
// NIS = k and grows only linearly in the residual beyond (Huber's rho),
// continuous at k; below k it equals the plain update's.
TEST(PlanarPoseEkf,
     HuberRangeLikelihoodIsContinuousAndLinearBeyondTheThreshold) {
  const Eigen::Vector3d b(0, 0, 0);
  const double k = 3.84, sigma = 1.0;  // prior P = 0: S = sigma^2
  auto ll = [&](double residual, double huber) {
    PlanarPoseEkf f;
    f.Initialize(Time::FromSeconds(0), PlanarPose{100, 0, 0, 0},
                 Eigen::Matrix4d::Zero());
    return f
        .UpdateRange(
            LblRangeRecord{Time::FromSeconds(1), 1, 100 + residual, sigma}, b,
            true, 0, huber)
        .log_likelihood;
  };
  const double c = -0.5 * std::log(2 * M_PI);
  EXPECT_NEAR(ll(1.0, k), c - 0.5, 1e-9);
  EXPECT_NEAR(ll(1.0, k), ll(1.0, 0), 1e-12);
  const double at = std::sqrt(k);
  EXPECT_NEAR(ll(at * (1 + 1e-9), k), ll(at * (1 - 1e-9), k), 1e-6);
  // rho(u) = 2 sqrt(k u) - k: at residual 10, u = 100.
  EXPECT_NEAR(ll(10.0, k), c - 0.5 * (2 * std::sqrt(k * 100) - k), 1e-9);
  EXPECT_GT(ll(10.0, k), ll(10.0, 0));
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// The UKF prediction (Mu et al. 2022 §4.2) agrees with the EKF's when the
// increments are small and certain, and keeps the covariance symmetric PSD
// with the heading wrapped when they are not.
TEST(PlanarPoseEkf, UnscentedPredictionAgreesWithTheLinearisedOne) {
  PlanarPoseEkf ekf, ukf;
  Eigen::Matrix4d P0 = Eigen::Vector4d(0.01, 0.02, 0.001, 1e-4).asDiagonal();
  ekf.Initialize(Time::FromSeconds(0), PlanarPose{1, 2, 10, 3.1}, P0);
  ukf.Initialize(Time::FromSeconds(0), PlanarPose{1, 2, 10, 3.1}, P0);
  PlanarIncrement inc;
  inc.delta = SE2(0.5, 0.01, 0.02);
  inc.dz_m = 0.01;
  inc.covariance = Eigen::Vector4d(1e-6, 1e-6, 1e-6, 1e-8).asDiagonal();
  for (int k = 0; k < 50; ++k) {
    inc.t_from = Time::FromSeconds(k);
    inc.t_to = Time::FromSeconds(k + 1);
    ekf.Predict(inc);
    ASSERT_TRUE(ukf.PredictUnscented(inc));
  }
  Eigen::Vector4d d = ukf.pose().ToVector() - ekf.pose().ToVector();
  d(3) = WrapAngle(d(3));
  EXPECT_LT(d.norm(),
            2e-3);  // second-order effects of the 1e-2 rad yaw spread over 25 m
  EXPECT_LT((ukf.covariance() - ekf.covariance()).norm(),
            0.05 * ekf.covariance().norm());
  EXPECT_LT(std::fabs(ukf.pose().yaw_rad),
            M_PI + 1e-12);  // 3.1 + 50 * 0.02 wrapped
  // Large uncertainty: still symmetric positive semidefinite.
  inc.covariance = Eigen::Vector4d(0.5, 0.5, 0.1, 0.3).asDiagonal();
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(ukf.PredictUnscented(inc));
  const Eigen::Matrix4d C = ukf.covariance();
  EXPECT_LT((C - C.transpose()).norm(), 1e-12);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(C)
                .eigenvalues()
                .minCoeff(),
            0);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// Mu et al. 2022 eq. (9)-(10): after SetHeading the heading is the sensor's,
// uncorrelated with the rest (zero heading row of F_X), its variance the
// sensor's; the covariance stays symmetric positive semidefinite, the
// position keeps its own uncertainty, and the heading wraps.
TEST(PlanarPoseEkf, SetHeadingReplacesTheHeadingAndItsCorrelations) {
  PlanarPoseEkf f;
  f.Initialize(Time::FromSeconds(0), PlanarPose{0, 0, 5, 0.3},
               Eigen::Vector4d(0.1, 0.1, 0.01, 0.01).asDiagonal(), 0.02,
               1.0);  // with the range-model states
  PlanarIncrement inc;
  inc.delta = SE2(2.0, 0.1, 0.05);
  inc.covariance = Eigen::Vector4d(1e-3, 1e-3, 1e-4, 1e-4).asDiagonal();
  inc.t_from = Time::FromSeconds(0);
  inc.t_to = Time::FromSeconds(1);
  f.Predict(inc);
  ASSERT_GT(std::abs(f.covariance()(1, 3)),
            1e-4);  // the prediction correlated y with the heading
  const Eigen::Matrix4d before = f.covariance();
  f.SetHeading(3 * M_PI / 2, 0.002);
  EXPECT_NEAR(f.pose().yaw_rad, -M_PI / 2, 1e-12);
  const Eigen::Matrix4d P = f.covariance();
  EXPECT_DOUBLE_EQ(P(3, 3), 0.002 * 0.002);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(P(i, 3), 0.0);
    EXPECT_EQ(P(3, i), 0.0);
  }
  EXPECT_TRUE(
      (P.topLeftCorner<3, 3>() - before.topLeftCorner<3, 3>()).isZero(0));
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(P)
                .eigenvalues()
                .minCoeff(),
            0);
  // The next prediction turns the new heading's variance into position
  // variance again.
  f.Predict(inc);
  EXPECT_GT(std::abs(f.covariance()(1, 3)), 0);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// The slowly varying velocity error enters as its long-run white
// equivalent: each horizontal position variance grows by 2 std^2 tau per
// second on top of the filter without it (the velocity states are exact
// here, so nothing else moves the position).
TEST(NavigationEkf,
     VelocityBiasGrowsThePositionVarianceAsItsLongRunEquivalent) {
  NavFilterOptions o;
  o.accel_std_mps2 = 0;
  o.init_velocity_std_mps = 1e-9;
  NavFilterOptions b = o;
  b.velocity_bias_std_mps = 0.01;
  b.velocity_bias_tau_s = 100;
  NavigationEkf plain(o), biased(b);
  Eigen::Matrix<double, 6, 1> pose;
  pose << 0, 0, 10, 0, 0, 0;
  plain.Initialize(Time::FromSeconds(0), pose);
  biased.Initialize(Time::FromSeconds(0), pose);
  plain.Predict(Time::FromSeconds(50));
  biased.Predict(Time::FromSeconds(50));
  for (int i : {NavigationEkf::kX, NavigationEkf::kY})
    EXPECT_NEAR(biased.covariance()(i, i) - plain.covariance()(i, i),
                2 * 0.01 * 0.01 * 100 * 50, 1e-9);
}

// A velocity-bias correlation time of 0 is refused when read, with the
// key's file and line; a positive one is accepted.
TEST(NavFilterOptions, RefuseANonPositiveBiasCorrelationTime) {
  YamlMap map;
  ASSERT_TRUE(
      YamlMap::LoadString("velocity_bias_tau_s: 0\n", "nav.yaml", &map).ok());
  NavFilterOptions o;
  const Status s = LoadOptions(map, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("nav.yaml:1"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("velocity_bias_tau_s"), std::string::npos);
  ASSERT_TRUE(
      YamlMap::LoadString("velocity_bias_tau_s: 10\n", "nav.yaml", &map).ok());
  EXPECT_TRUE(LoadOptions(map, &o).ok());
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

PlanarIncrement GyroIncrement(double t0, double dt, double yaw_rate_radps) {
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(t0);
  inc.t_to = Time::FromSeconds(t0 + dt);
  inc.delta = SE2(1.0 * dt, 0, yaw_rate_radps * dt);
  inc.covariance = Eigen::Vector4d(1e-6, 1e-6, 1e-8, 1e-6).asDiagonal() * dt;
  return inc;
}

// The yaw-rate bias state: one prediction's cross-covariance between the
// pose and b is the numeric derivative of the composed pose with respect to
// b (the yaw increment loses b dt) times b's variance; b's variance decays
// as a Gauss-Markov process; the UKF prediction agrees with the EKF's; the
// covariance stays symmetric positive semidefinite.
TEST(PlanarPoseEkf, YawRateBiasPredictionMatchesNumericDerivative) {
  const double sb = 50.0 * M_PI / 180 / 3600, tau = 600, dt = 0.5;
  PlanarPoseEkf ekf, ukf;
  const Eigen::Vector4d x0(3, -2, 5, 2.0);
  ekf.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
                 Eigen::Matrix4d::Zero());
  ukf.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
                 Eigen::Matrix4d::Zero());
  ekf.AddYawRateBias(sb, tau);
  ukf.AddYawRateBias(sb, tau);
  ASSERT_EQ(ekf.full_covariance().rows(), 5);
  PlanarIncrement inc = GyroIncrement(0, dt, 0.1);
  inc.covariance.setZero();
  ekf.Predict(inc);
  ASSERT_TRUE(ukf.PredictUnscented(inc));
  // Numeric d(pose)/db at b = 0 (the yaw increment becomes dyaw - b dt).
  const double eps = 1e-4;
  Eigen::Vector4d up, um;
  Eigen::Matrix4d J1, J2;
  ComposePlanarPose(x0,
                    Eigen::Vector4d(inc.delta.x(), inc.delta.y(), 0,
                                    inc.delta.yaw() - eps * dt),
                    &up, &J1, &J2);
  ComposePlanarPose(x0,
                    Eigen::Vector4d(inc.delta.x(), inc.delta.y(), 0,
                                    inc.delta.yaw() + eps * dt),
                    &um, &J1, &J2);
  const Eigen::Vector4d dpose_db = (up - um) / (2 * eps);
  const Eigen::MatrixXd& P = ekf.full_covariance();
  const double phi = std::exp(-dt / tau);
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(P(i, 4), dpose_db(i) * phi * sb * sb, 1e-9 * sb * sb)
        << "row " << i;
  EXPECT_NEAR(P(3, 3), dpose_db(3) * dpose_db(3) * sb * sb, 1e-12);
  EXPECT_NEAR(P(4, 4), sb * sb,
              1e-15);  // phi^2 sb^2 + sb^2 (1 - phi^2): stationary
  EXPECT_LT((ukf.full_covariance() - P).norm(), 1e-3 * P.norm());
  EXPECT_LT((P - P.transpose()).norm(), 1e-18);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P)
                .eigenvalues()
                .minCoeff(),
            -1e-20);
}

// A gyro-chained heading with a constant 40 deg/h bias, corrected by an
// absolute heading fix (0.05 deg) every 10 s, as a scan match gives it: the
// bias state converges to the true bias within 3 sigma, and in the second
// half the mean heading error just before a fix is far below that of the
// filter without the state.
TEST(PlanarPoseEkf, YawRateBiasIsEstimatedFromHeadingUpdates) {
  const double b = 40.0 * M_PI / 180 / 3600, sh = 0.05 * M_PI / 180;
  Rng rng(3);
  PlanarPoseEkf with, without;
  for (PlanarPoseEkf* f : {&with, &without})
    f->Initialize(Time::FromSeconds(0), PlanarPose(), Eigen::Matrix4d::Zero());
  with.AddYawRateBias(50.0 * M_PI / 180 / 3600, 3600);
  double yaw = 0, sum_with = 0, sum_without = 0;
  const double dt = 0.2, rate = 0.05;
  for (int k = 0; k < 6000; ++k) {  // 1200 s
    const PlanarIncrement inc =
        GyroIncrement(k * dt, dt, rate + b);  // the gyro reads the bias too
    yaw = WrapAngle(yaw + rate * dt);
    with.Predict(inc);
    without.Predict(inc);
    if ((k + 1) % 50 == 0) {
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(1, 4);
      H(0, 3) = 1;
      const double z = yaw + rng.Gaussian(0, sh);
      for (PlanarPoseEkf* f : {&with, &without}) {
        const double e = std::fabs(WrapAngle(f->pose().yaw_rad - yaw));
        if (k > 3000) (f == &with ? sum_with : sum_without) += e;
        Eigen::VectorXd y(1);
        y(0) = WrapAngle(z - f->pose().yaw_rad);
        f->UpdatePose(y, H, Eigen::MatrixXd::Constant(1, 1, sh * sh), 0);
      }
    }
  }
  const double sigma_b = std::sqrt(with.full_covariance()(4, 4));
  EXPECT_LT(sigma_b,
            0.4 * 50.0 * M_PI / 180 /
                3600);  // the updates made b observable (the GM keeps some)
  EXPECT_NEAR(with.yaw_rate_bias(), b, 3 * sigma_b);
  EXPECT_LT(sum_with, 0.5 * sum_without);
  const Eigen::MatrixXd& P = with.full_covariance();
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P)
                .eigenvalues()
                .minCoeff(),
            0);
}

// Innovation consistency of the EKF-SLAM update (Mu et al. 2022 eq. 14-15: the
// matched pose [x, y, psi] with H = I) on a linear toy: a hovering vehicle
// whose pose random-walks with isotropic position noise (so the prediction
// is exactly linear) and a correlated 3x3 match covariance R. The mean NIS
// and the mean NEES over 2000 updates lie in their 95 % chi-square(3)
// bounds; the same filter told R / 4 fails the NIS bound.
double MeanNisOnTheToy(double r_scale_told, double* mean_nees) {
  Rng rng(11);
  Eigen::Matrix3d R;
  R << 0.04, 0.01, 0.001, 0.01, 0.09, -0.002, 0.001, -0.002, 0.0004;
  const Eigen::Matrix3d L = R.llt().matrixL();
  const double q_xy = 0.01, q_yaw = 1e-4;
  PlanarPoseEkf f;
  f.Initialize(Time::FromSeconds(0), PlanarPose(),
               Eigen::Vector4d(0.1, 0.1, 0.01, 0.001).asDiagonal());
  Eigen::Vector4d truth(std::sqrt(0.1) * rng.Gaussian(),
                        std::sqrt(0.1) * rng.Gaussian(), 0,
                        std::sqrt(0.001) * rng.Gaussian());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 4);
  H(0, 0) = H(1, 1) = H(2, 3) = 1;
  const int n = 2000;
  double nis = 0, nees = 0;
  for (int k = 0; k < n; ++k) {
    PlanarIncrement inc;
    inc.t_from = Time::FromSeconds(k);
    inc.t_to = Time::FromSeconds(k + 1);
    inc.delta = SE2(0, 0, 0);
    inc.covariance = Eigen::Vector4d(q_xy, q_xy, 1e-12, q_yaw)
                         .asDiagonal();  // [dx, dy, dz, dyaw]
    f.Predict(inc);
    truth += Eigen::Vector4d(std::sqrt(q_xy) * rng.Gaussian(),
                             std::sqrt(q_xy) * rng.Gaussian(), 0,
                             std::sqrt(q_yaw) * rng.Gaussian());
    const Eigen::Vector3d z =
        Eigen::Vector3d(truth(0), truth(1), truth(3)) +
        L * Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
    Eigen::VectorXd y(3);
    y << z(0) - f.pose().x_m, z(1) - f.pose().y_m,
        WrapAngle(z(2) - f.pose().yaw_rad);
    const KalmanUpdateResult u = f.UpdatePose(y, H, R * r_scale_told, 0);
    EXPECT_TRUE(u.applied);
    nis += u.nis;
    Eigen::Vector3d e(f.pose().x_m - truth(0), f.pose().y_m - truth(1),
                      WrapAngle(f.pose().yaw_rad - truth(3)));
    const Eigen::Matrix4d P = f.covariance();
    Eigen::Matrix3d P3;
    P3 << P(0, 0), P(0, 1), P(0, 3), P(1, 0), P(1, 1), P(1, 3), P(3, 0),
        P(3, 1), P(3, 3);
    nees += e.dot(P3.ldlt().solve(e));
  }
  *mean_nees = nees / n;
  return nis / n;
}

TEST(PlanarPoseEkf, InnovationsAreConsistentOnALinearToy) {
  double lo, hi, nees;
  ChiSquareMeanBounds95(3, 2000, &lo, &hi);
  const double nis = MeanNisOnTheToy(1.0, &nees);
  EXPECT_GT(nis, lo);
  EXPECT_LT(nis, hi);
  EXPECT_GT(nees, lo);
  EXPECT_LT(nees, hi);
  double nees_told_less;
  EXPECT_GT(MeanNisOnTheToy(0.25, &nees_told_less),
            hi);  // an overconfident R is caught
  EXPECT_GT(nees_told_less, hi);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// The pose after one increment with the navigation errors: the heading
// corrected by b(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi,
// the displacement divided by (1 + s), the sensor's heading kept.
Eigen::Vector4d ComposeWithErrors(const Eigen::Vector4d& x,
                                  const Eigen::Vector4d& u,
                                  const Eigen::VectorXd& beta, double s) {
  const double p = x(3);
  const double b = beta(0) + beta(1) * std::sin(p) + beta(2) * std::cos(p) +
                   beta(3) * std::sin(2 * p) + beta(4) * std::cos(2 * p);
  Eigen::Vector4d xe = x, ue = u, out;
  xe(3) -= b;
  ue.head<2>() /= 1 + s;
  Eigen::Matrix4d J1, J2;
  ComposePlanarPose(xe, ue, &out, &J1, &J2);
  out(3) = WrapAngle(out(3) + b);
  return out;
}

// One prediction's cross-covariance between the pose and each error state
// is the numeric derivative of the composed pose with respect to that state
// times its prior variance; the covariance stays symmetric PSD.
TEST(PlanarPoseEkf, NavigationErrorPredictionMatchesNumericDerivative) {
  const double sa = 0.5 * M_PI / 180, sd = 0.3 * M_PI / 180, ss = 0.004;
  PlanarPoseEkf f;
  const Eigen::Vector4d x0(3, -2, 5, 2.0);
  f.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
               Eigen::Matrix4d::Zero());
  f.AddNavigationErrors(sa, sd, ss);
  ASSERT_EQ(f.full_covariance().rows(), 4 + 5 + 1);
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(0);
  inc.t_to = Time::FromSeconds(1);
  inc.delta = SE2(2.0, 0.5, 0.1);
  inc.dz_m = 0.2;
  inc.covariance.setZero();
  f.Predict(inc);
  const Eigen::Vector4d u(2.0, 0.5, 0.2, 0.1);
  EXPECT_LT((f.pose().ToVector() -
             ComposeWithErrors(x0, u, Eigen::VectorXd::Zero(5), 0))
                .norm(),
            1e-12);
  const Eigen::MatrixXd& P = f.full_covariance();
  const double eps = 1e-6;
  for (int j = 0; j < 6; ++j) {
    Eigen::VectorXd bp = Eigen::VectorXd::Zero(5), bm = bp;
    double sp = 0, sm = 0;
    if (j < 5)
      bp(j) = eps, bm(j) = -eps;
    else
      sp = eps, sm = -eps;
    const Eigen::Vector4d d =
        (ComposeWithErrors(x0, u, bp, sp) - ComposeWithErrors(x0, u, bm, sm)) /
        (2 * eps);
    const double var = j == 0 ? sa * sa : j < 5 ? sd * sd : ss * ss;
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(P(i, 4 + j), d(i) * var, 1e-7 * var) << i << "," << j;
  }
  EXPECT_LT((P - P.transpose()).norm(), 1e-18);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P)
                .eigenvalues()
                .minCoeff(),
            -1e-18);
}

// The slow heading error g is a Gauss-Markov heading state: over dt its
// variance stays the stationary sigma^2 (decay phi^2 plus the driving
// noise 1 - phi^2), its cross-covariance with the pose is the numeric
// derivative of the composed pose with respect to g times sigma^2 phi.
TEST(PlanarPoseEkf, SlowHeadingErrorIsAStationaryGaussMarkovState) {
  const double sg = 0.3 * M_PI / 180, tau = 600, dt = 200;
  const double phi = std::exp(-dt / tau);
  PlanarPoseEkf f;
  const Eigen::Vector4d x0(1, 2, 3, 0.7);
  f.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
               Eigen::Matrix4d::Zero());
  f.AddNavigationErrors(0, 0, 0, sg, tau);
  ASSERT_EQ(f.full_covariance().rows(), 5);
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(0);
  inc.t_to = Time::FromSeconds(dt);
  inc.delta = SE2(300.0, -20.0, 0.05);
  inc.covariance.setZero();
  f.Predict(inc);
  const Eigen::MatrixXd& P = f.full_covariance();
  EXPECT_NEAR(P(4, 4), sg * sg, 1e-15);
  const Eigen::Vector4d u(300.0, -20.0, 0.0, 0.05);
  const double eps = 1e-6;
  Eigen::VectorXd bp = Eigen::VectorXd::Zero(5), bm = bp;
  bp(0) = eps, bm(0) = -eps;
  const Eigen::Vector4d d =
      (ComposeWithErrors(x0, u, bp, 0) - ComposeWithErrors(x0, u, bm, 0)) /
      (2 * eps);
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(P(i, 4), d(i) * sg * sg * phi, 1e-6 * sg * sg) << i;
  // The cross-track variance is that of a bias of std sigma over 300 m.
  EXPECT_NEAR(P(1, 1), d(1) * d(1) * sg * sg, 1e-9);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P)
                .eigenvalues()
                .minCoeff(),
            -1e-15);
}

// Dead reckoning along +x with a heading sensor reading 1 deg too much and
// a DVL reading 0.4 % long: with the states the position covariance grows
// as the errors predict (cross-track sigma_A d, along-track sigma_s d);
// with position fixes (1 m, every 10 s) both errors are estimated within
// 3 sigma and the position error before each fix falls well below that of
// the filter without the states.
TEST(PlanarPoseEkf, HeadingBiasAndDvlScaleAreEstimatedFromFixes) {
  const double A = 1.0 * M_PI / 180, s = 0.004, sa = 1.0 * M_PI / 180,
               ss = 0.005, sf = 1.0;
  Rng rng(5);
  PlanarPoseEkf with, without, grow;
  for (PlanarPoseEkf* f : {&with, &without, &grow})
    f->Initialize(Time::FromSeconds(0), PlanarPose(), Eigen::Matrix4d::Zero());
  with.AddNavigationErrors(sa, 0, ss);
  grow.AddNavigationErrors(sa, 0, ss);
  double x = 0, sum_with = 0, sum_without = 0;
  for (int k = 1; k <= 1200; ++k) {  // 1200 s at 1 m/s
    PlanarIncrement inc;
    inc.t_from = Time::FromSeconds(k - 1);
    inc.t_to = Time::FromSeconds(k);
    inc.delta = SE2(1.0 + s, 0, 0);  // the DVL's (scaled) displacement
    inc.covariance = Eigen::Vector4d(1e-6, 1e-6, 1e-8, 1e-8).asDiagonal();
    x += 1.0;
    for (PlanarPoseEkf* f : {&with, &without, &grow}) {
      f->Predict(inc);
      f->SetHeading(A, 0.01 * M_PI / 180);  // the biased sensor
    }
    if (k % 10 != 0) continue;
    PositionFixRecord fix;
    fix.t = Time::FromSeconds(k);
    fix.source = PositionFixRecord::Source::kGps;
    fix.position_m =
        Eigen::Vector3d(x + rng.Gaussian(0, sf), rng.Gaussian(0, sf), 0);
    fix.covariance_m2 = Eigen::Matrix3d::Identity() * sf * sf;
    for (PlanarPoseEkf* f : {&with, &without}) {
      const double e = (f->pose().xy_m() - Eigen::Vector2d(x, 0)).norm();
      if (k > 600) (f == &with ? sum_with : sum_without) += e;
      f->UpdateFix(fix, 0);
    }
  }
  // Unaided: the covariance the errors imply after 1200 m.
  const Eigen::MatrixXd& G = grow.full_covariance();
  EXPECT_NEAR(std::sqrt(G(1, 1)), sa * 1200, 0.02 * sa * 1200);
  EXPECT_NEAR(std::sqrt(G(0, 0)), ss * 1200, 0.02 * ss * 1200);
  // Aided: the errors estimated.
  const Eigen::MatrixXd& P = with.full_covariance();
  EXPECT_NEAR(with.heading_error(A), A, 3 * std::sqrt(P(4, 4)));
  EXPECT_NEAR(with.dvl_scale_error(), s, 3 * std::sqrt(P(5, 5)));
  EXPECT_LT(std::sqrt(P(4, 4)), 0.3 * sa);
  EXPECT_LT(sum_with, 0.7 * sum_without);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

PlanarIncrement StepIncrement(int k, const Eigen::Vector4d& u,
                              const Eigen::Matrix4d& Q) {
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(k);
  inc.t_to = Time::FromSeconds(k + 1);
  inc.delta = SE2(u(IncrementLayout::kDx), u(IncrementLayout::kDy),
                  u(IncrementLayout::kDyaw));
  inc.dz_m = u(IncrementLayout::kDz);
  inc.covariance = Q;
  return inc;
}

Eigen::Vector3d XyYaw(const Eigen::Vector4d& p) { return {p(0), p(1), p(3)}; }

// A mean of `runs` chi-square(dof) values within the two-sided 95 % bounds.
void ExpectConsistentMean(double mean, int dof, int runs, const char* what) {
  double lo, hi;
  ChiSquareMeanBounds95(dof, runs, &lo, &hi);
  EXPECT_GT(mean, lo) << what;
  EXPECT_LT(mean, hi) << what;
}

// Stochastic cloning (Roman & Singh 2005): a clone is a copy of the pose
// that predictions leave alone; the moving states evolve exactly as in a
// filter without it, and the clone's cross-covariance with the current pose
// follows the transitions. The EKF and UKF predictions agree on it.
TEST(PlanarPoseEkf, ClonesLeaveThePredictionAloneAndTrackTheirCorrelation) {
  const Eigen::Matrix4d P0 =
      Eigen::Vector4d(0.01, 0.02, 0.001, 1e-4).asDiagonal();
  const Eigen::Matrix4d Q =
      Eigen::Vector4d(1e-4, 1e-4, 1e-6, 1e-6).asDiagonal();
  PlanarPoseEkf plain, cloned, ukf;
  for (PlanarPoseEkf* f : {&plain, &cloned, &ukf}) {
    f->Initialize(Time::FromSeconds(0), PlanarPose{1, 2, 10, 3.1}, P0);
    f->AddYawRateBias(1e-4, 600);
    f->AddNavigationErrors(0.01, 0, 0.003);
  }
  // The UKF has no model of the navigation errors: its own pair.
  PlanarPoseEkf ekf_ref, ukf_ref;
  for (PlanarPoseEkf* f : {&ekf_ref, &ukf_ref}) {
    f->Initialize(Time::FromSeconds(0), PlanarPose{1, 2, 10, 3.1}, P0);
    f->AddYawRateBias(1e-4, 600);
  }
  const Eigen::Vector4d u(0.5, 0.01, 0.01, 0.02);
  Eigen::Vector4d at_clone;
  Eigen::Matrix3d P_at_clone;
  for (int k = 0; k < 60; ++k) {
    if (k == 10) {
      EXPECT_EQ(cloned.ClonePose(), 0);
      EXPECT_EQ(ekf_ref.ClonePose(), 0);
      EXPECT_EQ(ukf_ref.ClonePose(), 0);
      at_clone = cloned.pose().ToVector();
      const Eigen::MatrixXd& P = cloned.full_covariance();
      const int idx[3] = {0, 1, 3};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) P_at_clone(i, j) = P(idx[i], idx[j]);
    }
    const PlanarIncrement inc = StepIncrement(k, u, Q);
    plain.Predict(inc);
    cloned.Predict(inc);
    ekf_ref.Predict(inc);
    ASSERT_TRUE(ukf_ref.PredictUnscented(inc));
  }
  EXPECT_EQ(cloned.num_clones(), 1);
  const int n = static_cast<int>(plain.full_covariance().rows());
  const Eigen::MatrixXd& Pc = cloned.full_covariance();
  ASSERT_EQ(Pc.rows(), n + 3);
  // The moving states: bit for bit those of the filter without a clone.
  EXPECT_EQ(cloned.pose().ToVector(), plain.pose().ToVector());
  EXPECT_EQ(Eigen::MatrixXd(Pc.topLeftCorner(n, n)), plain.full_covariance());
  // The clone itself: unchanged, its covariance the pose's at the clone
  // time, and correlated with the current pose (the shared past).
  const Eigen::Matrix3d cross = Pc.block(0, n, 3, 3);
  EXPECT_GT(cross.norm(), 1e-3);
  EXPECT_LT((Pc - Pc.transpose()).norm(), 1e-15);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Pc)
                .eigenvalues()
                .minCoeff(),
            -1e-12);
  EXPECT_EQ(cloned.clone(0), XyYaw(at_clone));
  EXPECT_EQ(Eigen::Matrix3d(Pc.block<3, 3>(n, n)), P_at_clone);
  // EKF against UKF: the cross-covariance block agrees to a few per cent.
  const int m = static_cast<int>(ekf_ref.full_covariance().rows()) - 3;
  const Eigen::MatrixXd ce = ekf_ref.full_covariance().block(0, m, 4, 3);
  const Eigen::MatrixXd cu = ukf_ref.full_covariance().block(0, m, 4, 3);
  EXPECT_LT((ce - cu).norm(), 0.05 * ce.norm());
  const Eigen::MatrixXd& Pu = ukf_ref.full_covariance();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Pu)
                .eigenvalues()
                .minCoeff(),
            -1e-12);
}

// A relative-pose measurement to a clone (the loop-closure update of Roman
// & Singh 2005): over 1 000 simulated runs from a noisy start, the
// innovations and the updated current and cloned poses are consistent
// (mean NIS and NEES within the chi-square band of 3 dof). Without the
// clone's correlation with the current pose the update would count the
// shared past twice and both would leave the band.
TEST(PlanarPoseEkf, RelativePoseUpdatesToAClonedPoseAreConsistent) {
  const Eigen::Matrix4d P0 =
      Eigen::Vector4d(0.04, 0.04, 0.01, 1e-4).asDiagonal();
  const Eigen::Matrix4d Q =
      Eigen::Vector4d(4e-3, 4e-3, 1e-4, 1e-5).asDiagonal();
  const Eigen::Matrix3d R = Eigen::Vector3d(0.01, 0.01, 2e-5).asDiagonal();
  const Eigen::Vector4d u(1.0, 0.0, 0.0, 0.05);
  const int kRuns = 1000;
  Rng rng(7);
  auto gauss = [&](const Eigen::MatrixXd& C) {
    Eigen::VectorXd v(C.rows());
    for (int i = 0; i < v.size(); ++i) v(i) = rng.Gaussian();
    return Eigen::VectorXd(C.llt().matrixL() * v);
  };
  double nis = 0, nees = 0, nees_clone = 0;
  for (int run = 0; run < kRuns; ++run) {
    Eigen::Vector4d truth(0, 0, 0, 0);
    PlanarPoseEkf f;
    const Eigen::Vector4d x0 = truth + gauss(P0);
    f.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0), P0);
    Eigen::Vector4d truth_clone;
    for (int k = 0; k < 30; ++k) {
      if (k == 10) {
        f.ClonePose();
        truth_clone = truth;
      }
      Eigen::Vector4d next;
      Eigen::Matrix4d J1, J2;
      ComposePlanarPose(truth, u, &next, &J1, &J2);
      truth = next;
      f.Predict(StepIncrement(k, u + gauss(Q), Q));
    }
    Eigen::Vector4d rel;
    Eigen::Matrix4d Ja, Jb;
    RelativePlanarPose(truth_clone, truth, &rel, &Ja, &Jb);
    const Eigen::Vector3d noise = gauss(R);
    const Eigen::Vector3d z(rel(0) + noise(0), rel(1) + noise(1),
                            rel(3) + noise(2));
    const KalmanUpdateResult r = f.UpdateRelativePose(0, z, R, 0.0);
    ASSERT_TRUE(r.applied);
    nis += r.nis / kRuns;
    const Eigen::MatrixXd& P = f.full_covariance();
    Eigen::Vector3d e = XyYaw(f.pose().ToVector()) - XyYaw(truth);
    e(2) = WrapAngle(e(2));
    Eigen::Matrix3d Pp;
    const int idx[3] = {0, 1, 3};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Pp(i, j) = P(idx[i], idx[j]);
    nees += e.dot(Pp.ldlt().solve(e)) / kRuns;
    const int c = f.clone_index(0);
    Eigen::Vector3d ec = f.clone(0) - XyYaw(truth_clone);
    ec(2) = WrapAngle(ec(2));
    const Eigen::Matrix3d Pc = P.block<3, 3>(c, c);
    nees_clone += ec.dot(Pc.ldlt().solve(ec)) / kRuns;
  }
  ExpectConsistentMean(nis, 3, kRuns, "NIS");
  ExpectConsistentMean(nees, 3, kRuns, "NEES");
  ExpectConsistentMean(nees_clone, 3, kRuns, "clone NEES");
}

// From a fixed, exactly known pose (no clone; the start of a filter
// initialised with zero covariance): the update is consistent, and it
// equals the clone update of a filter whose clone has zero covariance.
TEST(PlanarPoseEkf, RelativePoseUpdatesFromAFixedPoseAreConsistent) {
  const Eigen::Matrix4d Q =
      Eigen::Vector4d(4e-3, 4e-3, 1e-4, 1e-5).asDiagonal();
  const Eigen::Matrix3d R = Eigen::Vector3d(0.01, 0.01, 2e-5).asDiagonal();
  const Eigen::Vector4d u(1.0, 0.0, 0.0, 0.05);
  const PlanarPose start{3, -2, 0, 0.4};
  const Eigen::Vector3d from(3, -2, 0.4);
  const int kRuns = 8000;
  Rng rng(8);
  auto gauss = [&](const Eigen::MatrixXd& C) {
    Eigen::VectorXd v(C.rows());
    for (int i = 0; i < v.size(); ++i) v(i) = rng.Gaussian();
    return Eigen::VectorXd(C.llt().matrixL() * v);
  };
  double nis = 0, nees = 0;
  for (int run = 0; run < kRuns; ++run) {
    Eigen::Vector4d truth = start.ToVector();
    PlanarPoseEkf f, g;
    f.Initialize(Time::FromSeconds(0), start, Eigen::Matrix4d::Zero());
    g.Initialize(Time::FromSeconds(0), start, Eigen::Matrix4d::Zero());
    g.ClonePose();
    for (int k = 0; k < 20; ++k) {
      Eigen::Vector4d next;
      Eigen::Matrix4d J1, J2;
      ComposePlanarPose(truth, u, &next, &J1, &J2);
      truth = next;
      const PlanarIncrement inc = StepIncrement(k, u + gauss(Q), Q);
      f.Predict(inc);
      g.Predict(inc);
    }
    Eigen::Vector4d rel;
    Eigen::Matrix4d Ja, Jb;
    RelativePlanarPose(start.ToVector(), truth, &rel, &Ja, &Jb);
    const Eigen::Vector3d noise = gauss(R);
    const Eigen::Vector3d z(rel(0) + noise(0), rel(1) + noise(1),
                            rel(3) + noise(2));
    const KalmanUpdateResult r = f.UpdateRelativeToFixedPose(from, z, R, 0.0);
    ASSERT_TRUE(r.applied);
    ASSERT_TRUE(g.UpdateRelativePose(0, z, R, 0.0).applied);
    if (run == 0) {
      EXPECT_LT((f.pose().ToVector() - g.pose().ToVector()).norm(), 1e-9);
      EXPECT_LT((f.covariance() - g.covariance()).norm(), 1e-9);
    }
    nis += r.nis / kRuns;
    Eigen::Vector3d e = XyYaw(f.pose().ToVector()) - XyYaw(truth);
    e(2) = WrapAngle(e(2));
    Eigen::Matrix3d Pp;
    const int idx[3] = {0, 1, 3};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Pp(i, j) = f.covariance()(idx[i], idx[j]);
    nees += e.dot(Pp.ldlt().solve(e)) / kRuns;
  }
  ExpectConsistentMean(nis, 3, kRuns, "NIS");
  ExpectConsistentMean(nees, 3, kRuns, "NEES");
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// LBL beacons surveyed 2 m off (per axis) and ranges with a slowly varying
// error per beacon (Gauss-Markov, 0.8 m, 300 s) on top of white noise: a
// vehicle circling among three beacons for 20 minutes with good odometry.
// With the beacon states (AddBeaconErrors, the true error model) the final
// position's NEES and the survey errors' NEES are consistent over 60
// realisations (mean within the two-sided 95 % chi-square band); without
// them the white-noise filter trusts the ranges, and its NEES is far above
// the band. The survey errors' estimate is closer to the truth than the
// prior (0).
TEST(PlanarPoseEkf, BeaconErrorStatesMakeBiasedRangesConsistent) {
  const double sb = 2.0, sg = 0.8, tau = 300, sr = 0.3, dt = 1.0;
  const Eigen::Vector3d beacons[3] = {
      {-120, -80, 0}, {150, -60, 0}, {20, 160, 0}};
  const Eigen::Vector4d q(4e-4, 4e-4, 1e-8, 1e-8);  // odometry variances
  const int kRuns = 60, kSteps = 1200;
  Rng rng(11);
  double nees_with = 0, nees_without = 0, nees_beacon = 0, err_with = 0,
         err_prior = 0;
  for (int run = 0; run < kRuns; ++run) {
    Eigen::Vector2d offset[3];
    double gm[3];
    for (int b = 0; b < 3; ++b) {
      offset[b] = Eigen::Vector2d(rng.Gaussian(0, sb), rng.Gaussian(0, sb));
      gm[b] = rng.Gaussian(0, sg);
    }
    PlanarPoseEkf truth, with, without;
    for (PlanarPoseEkf* f : {&truth, &with, &without})
      f->Initialize(Time::FromSeconds(0), PlanarPose{100, 0, 0, M_PI / 2},
                    Eigen::Matrix4d::Zero());
    with.AddBeaconErrors(3, sb, sg, tau);
    ASSERT_EQ(with.full_covariance().rows(), 4 + 9);
    const double phi = std::exp(-dt / tau);
    for (int k = 0; k < kSteps; ++k) {
      PlanarIncrement inc;
      inc.t_from = Time::FromSeconds(k * dt);
      inc.t_to = Time::FromSeconds((k + 1) * dt);
      inc.delta = SE2(1.0, 0, 0.01);  // a circle of 100 m radius
      inc.covariance.setZero();
      truth.Predict(inc);
      inc.delta = SE2(1.0 + rng.Gaussian(0, std::sqrt(q(0))),
                      rng.Gaussian(0, std::sqrt(q(1))), 0.01);
      inc.covariance = q.asDiagonal();
      for (int b = 0; b < 3; ++b)
        gm[b] = phi * gm[b] + sg * std::sqrt(1 - phi * phi) * rng.Gaussian();
      for (PlanarPoseEkf* f : {&with, &without}) {
        f->Predict(inc);
        f->SetHeading(truth.pose().yaw_rad, 1e-4);
      }
      if (k % 5 != 4) continue;
      for (int b = 0; b < 3; ++b) {
        Eigen::Vector3d at = beacons[b];
        at.head<2>() += offset[b];
        const double r = (truth.pose().xy_m() - at.head<2>()).norm() + gm[b] +
                         rng.Gaussian(0, sr);
        const LblRangeRecord rec{inc.t_to, b + 1, r, sr};
        with.UpdateRange(rec, beacons[b], true, 0, 0, b);
        without.UpdateRange(rec, beacons[b], true, 0, 0);
      }
    }
    auto nees = [&](const PlanarPoseEkf& f) {
      const Eigen::Vector2d e = f.pose().xy_m() - truth.pose().xy_m();
      return e.dot(f.covariance().topLeftCorner<2, 2>().ldlt().solve(e));
    };
    nees_with += nees(with) / kRuns;
    nees_without += nees(without) / kRuns;
    const Eigen::Vector2d eb = with.beacon_position_error(0) - offset[0];
    const Eigen::Matrix2d Pb = with.full_covariance().block<2, 2>(4, 4);
    nees_beacon += eb.dot(Pb.ldlt().solve(eb)) / kRuns;
    err_with += eb.norm() / kRuns;
    err_prior += offset[0].norm() / kRuns;
  }
  ExpectConsistentMean(nees_with, 2, kRuns, "position NEES with the states");
  ExpectConsistentMean(nees_beacon, 2, kRuns, "beacon 1 survey error NEES");
  EXPECT_GT(nees_without, 10 * nees_with);
  EXPECT_LT(err_with, 0.5 * err_prior);
}

// The beacons' slowly varying range errors are stationary Gauss-Markov
// states: a prediction over dt keeps their variance at gm_std^2 and scales
// their mean and cross-covariances by exp(-dt / tau); the survey errors are
// constant.
TEST(PlanarPoseEkf, BeaconRangeErrorsDecayAsGaussMarkovStates) {
  const double sg = 0.5, tau = 400, dt = 100, phi = std::exp(-dt / tau);
  PlanarPoseEkf f;
  f.Initialize(Time::FromSeconds(0), PlanarPose{50, 0, 0, 0},
               Eigen::Matrix4d::Identity());
  f.AddBeaconErrors(2, 1.5, sg, tau);
  const Eigen::Vector3d b(0, 0, 0);
  f.UpdateRange(LblRangeRecord{Time::FromSeconds(0), 1, 52.0, 0.2}, b, true,
                0, 0, 1);
  const Eigen::MatrixXd P0 = f.full_covariance();
  const double e0 = f.beacon_range_error(1);
  const Eigen::Vector2d d0 = f.beacon_position_error(1);
  ASSERT_GT(e0, 0.01);  // the long range pulled the range error up
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(0);
  inc.t_to = Time::FromSeconds(dt);
  inc.delta = SE2(0, 0, 0);
  inc.covariance.setZero();
  f.Predict(inc);
  const Eigen::MatrixXd& P = f.full_covariance();
  const int e = 4 + 4 + 1;  // slot 1's range error, after 2 x 2 offsets
  EXPECT_NEAR(f.beacon_range_error(1), phi * e0, 1e-12);
  EXPECT_NEAR(P(e, e), phi * phi * P0(e, e) + sg * sg * (1 - phi * phi),
              1e-12);
  EXPECT_NEAR(P(e, 0), phi * P0(e, 0), 1e-12);
  EXPECT_NEAR(P(e, 6), phi * P0(e, 6), 1e-12);  // with slot 1's offset
  EXPECT_EQ(f.beacon_position_error(1), d0);
  EXPECT_NEAR(P(6, 6), P0(6, 6), 1e-15);
  EXPECT_NEAR(P(4, 4), 1.5 * 1.5, 1e-15);  // slot 0 untouched by slot 1
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P)
                .eigenvalues()
                .minCoeff(),
            -1e-12);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// The pose after one increment u over dt seconds with a DVL velocity error
// v (body frame) and scale s: the displacement (u - dt v) / (1 + s).
Eigen::Vector4d ComposeWithVelocityError(const Eigen::Vector4d& x,
                                         const Eigen::Vector4d& u,
                                         const Eigen::Vector2d& v, double s,
                                         double dt) {
  Eigen::Vector4d ue = u, out;
  ue.head<2>() = (u.head<2>() - dt * v) / (1 + s);
  Eigen::Matrix4d J1, J2;
  ComposePlanarPose(x, ue, &out, &J1, &J2);
  return out;
}

// The DVL's slow velocity error is a Gauss-Markov state pair: one
// prediction over dt keeps its variance at the stationary sigma^2, its
// cross-covariance with the pose is the numeric derivative of the composed
// pose times sigma^2 phi, and the scale factor's column accounts for the
// velocity error's share of the displacement. The covariance stays
// symmetric PSD.
TEST(PlanarPoseEkf, DvlVelocityErrorPredictionMatchesNumericDerivative) {
  const double sv = 0.003, tau = 300, dt = 20, ss = 0.004;
  const double phi = std::exp(-dt / tau);
  PlanarPoseEkf f;
  const Eigen::Vector4d x0(3, -2, 5, 2.0);
  f.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
               Eigen::Matrix4d::Zero());
  f.AddNavigationErrors(0, 0, ss);
  f.AddDvlVelocityError(sv, tau);
  ASSERT_EQ(f.full_covariance().rows(), 4 + 1 + 2);
  ASSERT_EQ(f.dvl_velocity_index(), 5);
  PlanarIncrement inc;
  inc.t_from = Time::FromSeconds(0);
  inc.t_to = Time::FromSeconds(dt);
  inc.delta = SE2(30.0, 4.0, 0.1);
  inc.dz_m = 0.2;
  inc.covariance.setZero();
  f.Predict(inc);
  const Eigen::Vector4d u(30.0, 4.0, 0.2, 0.1);
  const Eigen::MatrixXd& P = f.full_covariance();
  const double eps = 1e-6;
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector2d vp = Eigen::Vector2d::Zero(), vm = vp;
    vp(j) = eps, vm(j) = -eps;
    const Eigen::Vector4d d = (ComposeWithVelocityError(x0, u, vp, 0, dt) -
                               ComposeWithVelocityError(x0, u, vm, 0, dt)) /
                              (2 * eps);
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(P(i, 5 + j), d(i) * sv * sv * phi, 1e-7 * sv * sv)
          << i << "," << j;
    EXPECT_NEAR(P(5 + j, 5 + j), sv * sv, 1e-15);
  }
  EXPECT_NEAR(P(5, 6), 0, 1e-18);
  // A second prediction from a state with a velocity error: the scale's
  // column is the derivative at that error.
  PlanarPoseEkf g;
  g.Initialize(Time::FromSeconds(0), PlanarPose::FromVector(x0),
               Eigen::Matrix4d::Zero());
  g.AddNavigationErrors(0, 0, ss);
  g.AddDvlVelocityError(sv, tau);
  PositionFixRecord fix;  // pulls v away from 0 through the prediction
  fix.t = Time::FromSeconds(dt);
  fix.source = PositionFixRecord::Source::kGps;
  g.Predict(inc);
  fix.position_m = Eigen::Vector3d(g.pose().x_m + 0.05, g.pose().y_m - 0.04, 0);
  fix.covariance_m2 = Eigen::Matrix3d::Identity() * 1e-4;
  g.UpdateFix(fix, 0);
  const Eigen::Vector4d x1 = g.pose().ToVector();
  const Eigen::Vector2d v1 = g.dvl_velocity_error();
  const double s1 = g.dvl_scale_error();
  ASSERT_GT(v1.norm(), 1e-5);
  const Eigen::MatrixXd P1 = g.full_covariance();
  g.Predict(inc);
  EXPECT_LT((g.pose().ToVector() -
             ComposeWithVelocityError(x1, u, v1, s1, dt))
                .norm(),
            1e-12);
  // Cov(pose, s) after = J_x Cov(x, s) + J_s Var(s) + J_v Cov(v, s).
  Eigen::VectorXd cross = Eigen::VectorXd::Zero(4);
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector4d xp = x1, xm = x1;
    xp(i) += eps, xm(i) -= eps;
    cross += (ComposeWithVelocityError(xp, u, v1, s1, dt) -
              ComposeWithVelocityError(xm, u, v1, s1, dt)) /
             (2 * eps) * P1(i, 4);
  }
  cross += (ComposeWithVelocityError(x1, u, v1, s1 + eps, dt) -
            ComposeWithVelocityError(x1, u, v1, s1 - eps, dt)) /
           (2 * eps) * P1(4, 4);
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector2d vp = v1, vm = v1;
    vp(j) += eps, vm(j) -= eps;
    cross += (ComposeWithVelocityError(x1, u, vp, s1, dt) -
              ComposeWithVelocityError(x1, u, vm, s1, dt)) /
             (2 * eps) * P1(5 + j, 4);
  }
  const Eigen::MatrixXd& P2 = g.full_covariance();
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(P2(i, 4), cross(i), 1e-9 * ss * ss + 1e-6 * std::abs(cross(i)))
        << i;
  EXPECT_LT((P2 - P2.transpose()).norm(), 1e-15);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P2)
                .eigenvalues()
                .minCoeff(),
            -1e-15);
}

// Dead reckoning east with a DVL whose forward velocity reads 5 mm/s too
// much (a slow error far longer than the run), fixes of 0.5 m every 20 s:
// with the velocity state the error is estimated within 3 sigma and the
// position before each fix is closer to the truth than without it; without
// fixes the covariance grows as the velocity error predicts (sigma_v t for
// t << tau).
TEST(PlanarPoseEkf, DvlVelocityErrorIsEstimatedFromFixes) {
  const double v = 0.005, sv = 0.005, tau = 1e5, sf = 0.5;
  Rng rng(3);
  PlanarPoseEkf with, without, grow;
  for (PlanarPoseEkf* f : {&with, &without, &grow})
    f->Initialize(Time::FromSeconds(0), PlanarPose(), Eigen::Matrix4d::Zero());
  with.AddDvlVelocityError(sv, tau);
  grow.AddDvlVelocityError(sv, tau);
  double x = 0, sum_with = 0, sum_without = 0;
  for (int k = 1; k <= 1800; ++k) {  // 30 min at 1 m/s
    PlanarIncrement inc;
    inc.t_from = Time::FromSeconds(k - 1);
    inc.t_to = Time::FromSeconds(k);
    inc.delta = SE2(1.0 + v, 0, 0);
    inc.covariance = Eigen::Vector4d(1e-6, 1e-6, 1e-8, 1e-8).asDiagonal();
    x += 1.0;
    for (PlanarPoseEkf* f : {&with, &without, &grow}) {
      f->Predict(inc);
      f->SetHeading(0, 1e-4);
    }
    if (k % 20 != 0) continue;
    PositionFixRecord fix;
    fix.t = Time::FromSeconds(k);
    fix.source = PositionFixRecord::Source::kGps;
    fix.position_m =
        Eigen::Vector3d(x + rng.Gaussian(0, sf), rng.Gaussian(0, sf), 0);
    fix.covariance_m2 = Eigen::Matrix3d::Identity() * sf * sf;
    for (PlanarPoseEkf* f : {&with, &without}) {
      if (k > 900) (f == &with ? sum_with : sum_without) +=
          std::abs(f->pose().x_m - x);
      f->UpdateFix(fix, 0);
    }
  }
  const Eigen::MatrixXd& G = grow.full_covariance();
  EXPECT_NEAR(std::sqrt(G(0, 0)), sv * 1800, 0.02 * sv * 1800);
  const Eigen::MatrixXd& P = with.full_covariance();
  const int i = with.dvl_velocity_index();
  EXPECT_NEAR(with.dvl_velocity_error()(0), v, 3 * std::sqrt(P(i, i)));
  EXPECT_LT(std::sqrt(P(i, i)), 0.3 * sv);
  EXPECT_LT(sum_with, 0.7 * sum_without);
}

}  // namespace
}  // namespace auvslam
