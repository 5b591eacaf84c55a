// The ice model's exact Gauss-Markov step (NTNU SAMCoT 2016 "Propagate")
// against the closed form of the Ornstein-Uhlenbeck process and its
// integral, by fine Euler integration of the moment equations and by
// sampling.
#include "backend/rbpf/ice_motion.h"

#include <gtest/gtest.h>

#include <cmath>

namespace auvslam {
namespace {

// The moments of [x, v] over dt by Euler steps of the moment ODEs:
// m_dot = A m, P_dot = A P + P A' + diag(0, sigma^2), A = [0 1; 0 -1/T].
void IntegrateMoments(double T, double sigma, double dt, Eigen::Vector2d* m,
                      Eigen::Matrix2d* P) {
  Eigen::Matrix2d A;
  A << 0, 1, 0, -1 / T;
  Eigen::Matrix2d Q = Eigen::Matrix2d::Zero();
  Q(1, 1) = sigma * sigma;
  const int n = 200000;
  const double h = dt / n;
  for (int k = 0; k < n; ++k) {
    *m += h * A * *m;
    *P += h * (A * *P + *P * A.transpose() + Q);
  }
}

TEST(IceMotion, StepMatchesTheMomentEquations) {
  for (double dt : {0.2, 60.0, 3000.0}) {
    const double T = 1800, sigma = 2e-4;
    const GaussMarkovStep s = DiscretizeGaussMarkov(T, sigma, dt);
    Eigen::Vector2d m(0, 0.15);
    Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
    IntegrateMoments(T, sigma, dt, &m, &P);
    EXPECT_NEAR(s.phi * 0.15, m(1), 5e-5 * m(1)) << dt;
    EXPECT_NEAR(s.gain * 0.15, m(0), 5e-5 * m(0)) << dt;
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < 2; ++k)
        EXPECT_NEAR(s.q(i, k), P(i, k), 5e-5 * std::fabs(P(i, k)))
            << dt << " " << i << k;
  }
}

// The stationary variance sigma^2 T / 2 after many time constants, and the
// closed-form mean decay.
TEST(IceMotion, StepHasTheStationaryVarianceAndDecay) {
  const GaussMarkovStep s = DiscretizeGaussMarkov(100, 0.01, 1e4);
  EXPECT_NEAR(s.q(1, 1), 0.01 * 0.01 * 100 / 2, 1e-12);
  EXPECT_NEAR(s.phi, std::exp(-100.0), 1e-50);
  EXPECT_NEAR(s.gain, 100, 1e-9);
}

// Sampled yaw and rate after one step have the closed-form moments.
TEST(IceMotion, SampledYawStepHasTheClosedFormMoments) {
  const double T = 600, sigma = 1e-5, dt = 300, r0 = 2e-4;
  const GaussMarkovStep s = DiscretizeGaussMarkov(T, sigma, dt);
  Rng rng(7);
  const int n = 40000;
  double my = 0, mr = 0, vy = 0, vr = 0, cyr = 0;
  for (int k = 0; k < n; ++k) {
    IceYawState x{0, r0};
    SampleYawStep(s, rng, &x);
    const double dy = x.yaw_rad - T * (1 - std::exp(-dt / T)) * r0;
    const double dr = x.rate_radps - std::exp(-dt / T) * r0;
    my += dy, mr += dr, vy += dy * dy, vr += dr * dr, cyr += dy * dr;
  }
  my /= n, mr /= n, vy /= n, vr /= n, cyr /= n;
  // Means within 4 standard errors; variances within 5 %.
  EXPECT_NEAR(my, 0, 4 * std::sqrt(s.q(0, 0) / n));
  EXPECT_NEAR(mr, 0, 4 * std::sqrt(s.q(1, 1) / n));
  EXPECT_NEAR(vy, s.q(0, 0), 0.05 * s.q(0, 0));
  EXPECT_NEAR(vr, s.q(1, 1), 0.05 * s.q(1, 1));
  EXPECT_NEAR(cyr, s.q(0, 1), 0.05 * s.q(0, 1));
}

// The translation filter: a berg drifting at a constant 0.2 m/s along a
// yawed axis, fixed every 5 s with 1 m noise, is recovered (velocity in
// the ice axes), and its covariance stays symmetric.
TEST(IceMotion, TranslationFilterRecoversAConstantDrift) {
  IceTranslationFilter f;
  f.cov.bottomRightCorner<2, 2>() = 0.09 * Eigen::Matrix2d::Identity();
  const double yaw = 0.5, dt = 5;
  const Eigen::Vector2d v_ice(0.2, -0.05);
  const Eigen::Matrix2d R = SE2(0, 0, yaw).rotation();
  Rng rng(3);
  const GaussMarkovStep s = DiscretizeGaussMarkov(1e9, 1e-5, dt);
  for (int k = 1; k <= 200; ++k) {
    f.Predict(s, yaw);
    const Eigen::Vector2d z =
        R * v_ice * (k * dt) + GaussianVector<2>(rng, 1.0);
    ASSERT_TRUE(f.Update(z, Eigen::Matrix2d::Identity()));
  }
  EXPECT_NEAR(f.mean(2), v_ice(0), 0.005);
  EXPECT_NEAR(f.mean(3), v_ice(1), 0.005);
  EXPECT_LT(std::sqrt(f.cov(2, 2)), 0.005);
  EXPECT_NEAR((f.cov - f.cov.transpose()).norm(), 0, 1e-12);
}

}  // namespace
}  // namespace auvslam
