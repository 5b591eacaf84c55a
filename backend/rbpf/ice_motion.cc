#include "backend/rbpf/ice_motion.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "datasets/se2.h"

namespace auvslam {

// NTNU SAMCoT 2016, slide "Propagate": v_dot = -T^-1 v + w, integrated.
GaussMarkovStep DiscretizeGaussMarkov(double time_constant_s, double sigma,
                                      double dt_s) {
  GaussMarkovStep s;
  const double T = time_constant_s, s2 = sigma * sigma;
  s.phi = std::exp(-dt_s / T);
  const double a = -std::expm1(-dt_s / T);      // 1 - phi
  const double b = -std::expm1(-2 * dt_s / T);  // 1 - phi^2
  s.gain = T * a;
  s.q(1, 1) = s2 * T / 2 * b;
  s.q(0, 1) = s.q(1, 0) = s2 * T * T / 2 * a * a;
  // dt - 2 T a + T b / 2 cancels for dt << T: its series then.
  const double x = dt_s / T;
  const double integral = x < 1e-3 ? T * (x * x * x / 3 - x * x * x * x / 4)
                                   : dt_s - 2 * T * a + T / 2 * b;
  s.q(0, 0) = s2 * T * T * integral;
  return s;
}

void SampleYawStep(const GaussMarkovStep& step, Rng& rng, IceYawState* s) {
  const Eigen::Vector2d n = GaussianVector<2>(rng);
  Eigen::Matrix2d L = Eigen::Matrix2d::Zero();
  Eigen::LLT<Eigen::Matrix2d> llt(step.q);
  if (llt.info() == Eigen::Success) L = llt.matrixL();
  const Eigen::Vector2d noise = L * n;
  s->yaw_rad = WrapAngle(s->yaw_rad + step.gain * s->rate_radps + noise(0));
  s->rate_radps = step.phi * s->rate_radps + noise(1);
}

void IceTranslationFilter::Predict(const GaussMarkovStep& step,
                                   double yaw_rad) {
  const Eigen::Matrix2d R = SE2(0, 0, yaw_rad).rotation();
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F.topRightCorner<2, 2>() = step.gain * R;
  F.bottomRightCorner<2, 2>() = step.phi * Eigen::Matrix2d::Identity();
  // The noise is isotropic in the ice axes: only the cross terms rotate.
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q.topLeftCorner<2, 2>() = step.q(0, 0) * Eigen::Matrix2d::Identity();
  Q.bottomRightCorner<2, 2>() = step.q(1, 1) * Eigen::Matrix2d::Identity();
  Q.topRightCorner<2, 2>() = step.q(0, 1) * R;
  Q.bottomLeftCorner<2, 2>() = step.q(0, 1) * R.transpose();
  mean = F * mean;
  cov = F * cov * F.transpose() + Q;
}

bool IceTranslationFilter::Update(const Eigen::Vector2d& z,
                                  const Eigen::Matrix2d& r) {
  const Eigen::Matrix2d S = cov.topLeftCorner<2, 2>() + r;
  Eigen::LLT<Eigen::Matrix2d> llt(S);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::Matrix<double, 4, 2> K =
      cov.leftCols<2>() * llt.solve(Eigen::Matrix2d::Identity());
  mean += K * (z - mean.head<2>());
  // Joseph form keeps the covariance symmetric and positive.
  Eigen::Matrix4d IKH = Eigen::Matrix4d::Identity();
  IKH.leftCols<2>() -= K;
  cov = IKH * cov * IKH.transpose() + K * r * K.transpose();
  return true;
}

}  // namespace auvslam
