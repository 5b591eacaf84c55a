// The ice's motion model of NTNU SAMCoT 2016 (slide "Propagate: Iceberg
// model"): eta_dot = R(psi) v, v_dot = -T^-1 v + w, a first-order
// Gauss-Markov velocity (white w of intensity sigma^2 per axis) integrated
// into the ice's planar pose; the yaw rate r follows the same model and
// integrates into the ice's yaw psi. Discretised exactly over a step of dt
// with the velocity frame held at the step's heading.
#ifndef AUVSLAM_BACKEND_RBPF_ICE_MOTION_H_
#define AUVSLAM_BACKEND_RBPF_ICE_MOTION_H_

#include <Eigen/Core>

#include "datasets/random.h"
#include "datasets/se2.h"

namespace auvslam {

// One Gauss-Markov axis over dt, exactly (the integrated Ornstein-Uhlenbeck
// process): with phi = exp(-dt/T),
//   v(dt) = phi v0 + n_v,            x(dt) = x0 + T (1 - phi) v0 + n_x,
//   Var n_v = sigma^2 T / 2 (1 - phi^2),
//   Cov(n_x, n_v) = sigma^2 T^2 / 2 (1 - phi)^2,
//   Var n_x = sigma^2 T^2 (dt - 2 T (1 - phi) + T / 2 (1 - phi^2)).
struct GaussMarkovStep {
  double phi = 1;   // velocity kept over the step
  double gain = 0;  // displacement per unit initial velocity, s
  // Noise covariance over [displacement, velocity].
  Eigen::Matrix2d q = Eigen::Matrix2d::Zero();
};
GaussMarkovStep DiscretizeGaussMarkov(double time_constant_s, double sigma,
                                      double dt_s);

// The per-particle yaw of the ice and its rate, sampled through the exact
// step (joint draw of the displacement and rate noise).
struct IceYawState {
  double yaw_rad = 0;     // psi, world
  double rate_radps = 0;  // r
};
void SampleYawStep(const GaussMarkovStep& step, Rng& rng, IceYawState* s);

// The ice's translation as a Kalman filter over [x, y, u, v]: the ice
// origin in the world (m) and its velocity in the ice axes (m/s). Linear
// given the ice's yaw, so each particle (which samples the yaw) carries
// one exactly (Rao-Blackwellised).
struct IceTranslationFilter {
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();
  Eigen::Matrix4d cov = Eigen::Matrix4d::Zero();
  // Propagates over one step with the ice axes at `yaw_rad` (world).
  void Predict(const GaussMarkovStep& step, double yaw_rad);
  // Updates with a world-frame measurement z of the ice origin, covariance R;
  // returns false when the innovation covariance is not positive definite.
  bool Update(const Eigen::Vector2d& z, const Eigen::Matrix2d& r);
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_ICE_MOTION_H_
