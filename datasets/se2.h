// SE(2) rigid transforms on Eigen. A pose T_a_b maps points from frame b to
// frame a: p_a = R(yaw) p_b + t. Tangent vectors are ordered [rho_x, rho_y,
// theta] (translation first), with Exp/Log the exact group exponential.
#ifndef AUVSLAM_DATASETS_SE2_H_
#define AUVSLAM_DATASETS_SE2_H_

#include <Eigen/Core>

namespace auvslam {

// Wraps an angle to (-pi, pi], radians.
double WrapAngle(double angle_rad);

class SE2 {
 public:
  using Tangent = Eigen::Vector3d;

  SE2() = default;
  SE2(double x_m, double y_m, double yaw_rad);
  SE2(const Eigen::Vector2d& translation_m, double yaw_rad);

  static SE2 Identity() { return SE2(); }
  // Exact exponential map: tangent [rho_x, rho_y, theta] -> SE(2).
  static SE2 Exp(const Tangent& xi);

  double x() const { return t_.x(); }
  double y() const { return t_.y(); }
  double yaw() const { return yaw_; }  // always in (-pi, pi]
  const Eigen::Vector2d& translation() const { return t_; }
  Eigen::Matrix2d rotation() const;
  Eigen::Matrix3d matrix() const;  // homogeneous 3x3

  SE2 operator*(const SE2& o) const;
  Eigen::Vector2d operator*(const Eigen::Vector2d& p) const;
  SE2 inverse() const;
  // Log map, the inverse of Exp (theta in (-pi, pi]).
  Tangent Log() const;
  // Adjoint: Exp(Ad * xi) = T * Exp(xi) * T^-1.
  Eigen::Matrix3d Adjoint() const;

 private:
  Eigen::Vector2d t_ = Eigen::Vector2d::Zero();
  double yaw_ = 0.0;
};

// Relative pose of b seen from a: a^-1 * b.
inline SE2 Between(const SE2& a, const SE2& b) { return a.inverse() * b; }

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_SE2_H_
