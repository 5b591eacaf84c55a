#include "backend/posegraph/costs.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <array>
#include <cmath>

#include "datasets/se2.h"
#include "filters/kalman.h"

namespace auvslam {
namespace {

using RowMat =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::Matrix3d Generator(int k) {
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  e(k) = 1;
  return Hat(e);
}

Eigen::MatrixXd UpperCholesky(const Eigen::MatrixXd& information) {
  // Omega = U^T U with U upper triangular (Omega = L L^T, U = L^T).
  Eigen::LLT<Eigen::MatrixXd> llt(information);
  return llt.matrixU();
}

}  // namespace

// ------------------------------------------------------------ SO(d) manifold

bool RotationMatrixManifold::Plus(const double* x, const double* delta,
                                  double* out) const {
  if (d_ == 3) {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(x);
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Y(out);
    Y = R * ExpSO3(Eigen::Vector3d(delta[0], delta[1], delta[2]));
    return true;
  }
  Eigen::Map<const RowMat> R(x, d_, d_);
  Eigen::Map<RowMat> Y(out, d_, d_);
  if (d_ == 2) {
    const double c = std::cos(delta[0]), s = std::sin(delta[0]);
    Eigen::Matrix2d E;
    E << c, -s, s, c;
    Y = R * E;
  } else {
    Y = R * ExpSO3(Eigen::Vector3d(delta[0], delta[1], delta[2]));
  }
  return true;
}

bool RotationMatrixManifold::PlusJacobian(const double* x, double* jac) const {
  if (d_ == 3) {
    // d vec(R Exp(delta)) / d delta_k = vec(R G_k): column k holds R G_k.
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(x);
    Eigen::Map<Eigen::Matrix<double, 9, 3, Eigen::RowMajor>> J(jac);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Matrix3d D = R * Generator(k);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) J(a * 3 + b, k) = D(a, b);
    }
    return true;
  }
  Eigen::Map<const RowMat> R(x, d_, d_);
  const int t = TangentSize();
  Eigen::Map<
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      J(jac, d_ * d_, t);
  for (int k = 0; k < t; ++k) {
    RowMat G(d_, d_);
    if (d_ == 2) {
      G << 0, -1, 1, 0;
    } else {
      G = Generator(k);
    }
    const RowMat D = R * G;  // d/d delta_k of R Exp(delta) at 0
    for (int a = 0; a < d_; ++a)
      for (int b = 0; b < d_; ++b) J(a * d_ + b, k) = D(a, b);
  }
  return true;
}

bool RotationMatrixManifold::Minus(const double* y, const double* x,
                                   double* out) const {
  Eigen::Map<const RowMat> Y(y, d_, d_), X(x, d_, d_);
  const RowMat D = X.transpose() * Y;
  if (d_ == 2) {
    out[0] = std::atan2(D(1, 0), D(0, 0));
  } else {
    const Eigen::Vector3d w = LogSO3(Eigen::Matrix3d(D));
    out[0] = w(0);
    out[1] = w(1);
    out[2] = w(2);
  }
  return true;
}

bool RotationMatrixManifold::MinusJacobian(const double* x, double* jac) const {
  // At y = x: d Log(X^T Y) / dY = the transpose of PlusJacobian (orthonormal
  // generators, |G_k|_F^2 = 2 in 3D: scale 1/2).
  const int t = TangentSize();
  std::vector<double> pj(d_ * d_ * t);
  PlusJacobian(x, pj.data());
  Eigen::Map<
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      P(pj.data(), d_ * d_, t);
  Eigen::Map<
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      J(jac, t, d_ * d_);
  J = P.transpose() / 2.0;
  return true;
}

// ------------------------------------------------------------ chordal costs

namespace {

template <int D>
class ChordalRotationCost
    : public ceres::SizedCostFunction<D * D, D * D, D * D> {
 public:
  using Mat = Eigen::Matrix<double, D, D, Eigen::RowMajor>;
  ChordalRotationCost(const Eigen::MatrixXd& Rm, double kappa)
      : Rm_(Rm), w_(std::sqrt(kappa)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Map<const Mat> Ri(p[0]), Rj(p[1]);
    Eigen::Map<Mat> res(r);
    res = w_ * (Rj - Ri * Rm_);
    constexpr int n = D * D;
    using JMat = Eigen::Matrix<double, n, n, Eigen::RowMajor>;
    if (J && J[0]) {  // d r(a,b) / d Ri(a,k) = -w Rm(k, b)
      Eigen::Map<JMat> Ji(J[0]);
      Ji.setZero();
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b)
          for (int k = 0; k < D; ++k)
            Ji(a * D + b, a * D + k) = -w_ * Rm_(k, b);
    }
    if (J && J[1]) {
      Eigen::Map<JMat> Jj(J[1]);
      Jj = w_ * JMat::Identity();
    }
    return true;
  }

 private:
  Mat Rm_;
  double w_;
};

template <int D>
class ChordalTranslationCost : public ceres::SizedCostFunction<D, D, D, D * D> {
 public:
  using Vec = Eigen::Matrix<double, D, 1>;
  using Mat = Eigen::Matrix<double, D, D, Eigen::RowMajor>;
  ChordalTranslationCost(const Eigen::VectorXd& tm, double tau)
      : tm_(tm), w_(std::sqrt(tau)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Map<const Vec> ti(p[0]), tj(p[1]);
    Eigen::Map<const Mat> Ri(p[2]);
    Eigen::Map<Vec> res(r);
    res = w_ * (tj - ti - Ri * tm_);
    if (J && J[0]) {
      Eigen::Map<Mat> j0(J[0]);
      j0 = -w_ * Mat::Identity();
    }
    if (J && J[1]) {
      Eigen::Map<Mat> j1(J[1]);
      j1 = w_ * Mat::Identity();
    }
    if (J && J[2]) {  // d r(a) / d Ri(a, k) = -w tm(k)
      Eigen::Map<Eigen::Matrix<double, D, D * D, Eigen::RowMajor>> Jr(J[2]);
      Jr.setZero();
      for (int a = 0; a < D; ++a)
        for (int k = 0; k < D; ++k) Jr(a, a * D + k) = -w_ * tm_(k);
    }
    return true;
  }

 private:
  Vec tm_;
  double w_;
};

// ------------------------------------------------------------ geodesic costs

class Geodesic2dCost : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  Geodesic2dCost(const Eigen::Vector3d& m, const Eigen::Matrix3d& info)
      : m_(m), U_(UpperCholesky(info)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Vector3d pi(p[0][0], p[0][1], p[0][2]),
        pj(p[1][0], p[1][1], p[1][2]);
    const Eigen::Vector3d e = Geodesic2dError(pi, pj, m_);
    Eigen::Map<Eigen::Vector3d> res(r);
    res = U_ * e;
    if (!J) return true;
    const double ci = std::cos(pi(2)), si = std::sin(pi(2)),
                 cm = std::cos(m_(2)), sm = std::sin(m_(2));
    Eigen::Matrix2d RiT, RmT, dRiT;
    RiT << ci, si, -si, ci;
    RmT << cm, sm, -sm, cm;
    dRiT << -si, ci, -ci, -si;
    const Eigen::Vector2d dt(pj(0) - pi(0), pj(1) - pi(1));
    Eigen::Matrix3d Ji = Eigen::Matrix3d::Zero(), Jj = Eigen::Matrix3d::Zero();
    Ji.topLeftCorner<2, 2>() = -RmT * RiT;
    Ji.block<2, 1>(0, 2) = RmT * dRiT * dt;
    Ji(2, 2) = -1;
    Jj.topLeftCorner<2, 2>() = RmT * RiT;
    Jj(2, 2) = 1;
    using Mat33 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    if (J[0]) {
      Eigen::Map<Mat33> j0(J[0]);
      j0 = U_ * Ji;
    }
    if (J[1]) {
      Eigen::Map<Mat33> j1(J[1]);
      j1 = U_ * Jj;
    }
    return true;
  }

 private:
  Eigen::Vector3d m_;
  Eigen::Matrix3d U_;
};

// Quaternion product matrices (Eigen storage order x, y, z, w):
// a (x) b = Left(a) b = Right(b) a.
Eigen::Matrix4d QuatLeft(const Eigen::Quaterniond& a) {
  const double x = a.x(), y = a.y(), z = a.z(), w = a.w();
  Eigen::Matrix4d L;
  L << w, -z, y, x, z, w, -x, y, -y, x, w, z, -x, -y, -z, w;
  return L;
}
Eigen::Matrix4d QuatRight(const Eigen::Quaterniond& b) {
  const double x = b.x(), y = b.y(), z = b.z(), w = b.w();
  Eigen::Matrix4d R;
  R << w, z, -y, x, -z, w, x, y, y, -x, w, z, -x, -y, -z, w;
  return R;
}

// d (R(q)^T v) / d [qx qy qz qw] with R(q) = (w^2 - |u|^2) I + 2 u u^T + 2 w
// [u]x (exact on unit quaternions, where the manifold keeps q).
Eigen::Matrix<double, 3, 4> DRotTransposeTimes(const Eigen::Quaterniond& q,
                                               const Eigen::Vector3d& v) {
  const Eigen::Vector3d u = q.vec();
  const double w = q.w();
  Eigen::Matrix<double, 3, 4> J;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(k);
    J.col(k) =
        -2 * u(k) * v + 2 * (e * u.dot(v) + u * v(k)) - 2 * w * e.cross(v);
  }
  J.col(3) = 2 * w * v - 2 * u.cross(v);
  return J;
}

// g2o EDGE_SE3:QUAT error e = [t(E); vec(q(E)), w >= 0], E = Z^-1 X_i^-1 X_j,
// whitened by the upper Cholesky factor U; analytic Jacobians with respect
// to t_i, q_i, t_j, q_j (ambient quaternion coordinates; Ceres applies the
// quaternion manifold).
class Geodesic3dCost : public ceres::SizedCostFunction<6, 3, 4, 3, 4> {
 public:
  Geodesic3dCost(const SE3& m, const Eigen::Matrix<double, 6, 6>& info)
      : qm_inv_(m.quaternion().conjugate()),
        tm_(m.translation()),
        U_(UpperCholesky(info)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Map<const Eigen::Vector3d> ti(p[0]), tj(p[2]);
    const Eigen::Map<const Eigen::Quaterniond> qi(p[1]), qj(p[3]);
    const Eigen::Quaterniond qi_inv = qi.conjugate();
    const Eigen::Vector3d dt = tj - ti;
    const Eigen::Matrix3d RmT = qm_inv_.toRotationMatrix();
    const Eigen::Vector3d tE = RmT * (qi_inv * dt - tm_);
    const Eigen::Quaterniond qE = qm_inv_ * (qi_inv * qj);
    const double sign = qE.w() < 0 ? -1.0 : 1.0;
    Eigen::Matrix<double, 6, 1> e;
    e << tE, sign * qE.vec();
    Eigen::Map<Eigen::Matrix<double, 6, 1>> res(r);
    res = U_ * e;
    if (!J) return true;
    const Eigen::Matrix3d RiT = qi_inv.toRotationMatrix();
    // q_E = Left(qm^-1) Right(q_j) conj(q_i) = Left(qm^-1 q_i^-1) q_j.
    const Eigen::Matrix4d conj = Eigen::Vector4d(-1, -1, -1, 1).asDiagonal();
    const Eigen::Matrix4d dq_dqi = QuatLeft(qm_inv_) * QuatRight(qj) * conj;
    const Eigen::Matrix4d dq_dqj = QuatLeft(qm_inv_ * qi_inv);
    using J63 = Eigen::Matrix<double, 6, 3, Eigen::RowMajor>;
    using J64 = Eigen::Matrix<double, 6, 4, Eigen::RowMajor>;
    if (J[0]) {
      Eigen::Matrix<double, 6, 3> A = Eigen::Matrix<double, 6, 3>::Zero();
      A.topRows<3>() = -RmT * RiT;
      Eigen::Map<J63> j(J[0]);
      j = U_ * A;
    }
    if (J[1]) {
      Eigen::Matrix<double, 6, 4> A;
      A.topRows<3>() = RmT * DRotTransposeTimes(qi, dt);
      A.bottomRows<3>() = sign * dq_dqi.topRows<3>();
      Eigen::Map<J64> j(J[1]);
      j = U_ * A;
    }
    if (J[2]) {
      Eigen::Matrix<double, 6, 3> A = Eigen::Matrix<double, 6, 3>::Zero();
      A.topRows<3>() = RmT * RiT;
      Eigen::Map<J63> j(J[2]);
      j = U_ * A;
    }
    if (J[3]) {
      Eigen::Matrix<double, 6, 4> A;
      A.topRows<3>().setZero();
      A.bottomRows<3>() = sign * dq_dqj.topRows<3>();
      Eigen::Map<J64> j(J[3]);
      j = U_ * A;
    }
    return true;
  }

 private:
  Eigen::Quaterniond qm_inv_;
  Eigen::Vector3d tm_;
  Eigen::Matrix<double, 6, 6> U_;
};

class PositionPrior2dCost : public ceres::SizedCostFunction<2, 3> {
 public:
  PositionPrior2dCost(const Eigen::Vector2d& z, const Eigen::Matrix2d& info)
      : z_(z), U_(UpperCholesky(info)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Map<Eigen::Vector2d> res(r);
    res = U_ * (Eigen::Vector2d(p[0][0], p[0][1]) - z_);
    if (J && J[0]) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j(J[0]);
      j.setZero();
      j.leftCols<2>() = U_;
    }
    return true;
  }

 private:
  Eigen::Vector2d z_;
  Eigen::Matrix2d U_;
};

// The range residual w (s h + c [+ e] - range), h = sqrt(|p - b [- d]|^2 +
// dz^2), and its Jacobians (any of J_* may be null), shared by the range
// factors with and without the beacon's errors (d, e null: none).
void EvaluateRange(const Eigen::Vector2d& b, double dz2, double range,
                   double w, const double* pose, const double* model,
                   const double* d, const double* e, double* r,
                   double* J_pose, double* J_model, double* J_d,
                   double* J_e) {
  const Eigen::Vector2d v = d ? Eigen::Vector2d(pose[0] - b.x() - d[0],
                                                pose[1] - b.y() - d[1])
                              : Eigen::Vector2d(pose[0] - b.x(), pose[1] - b.y());
  const double h = std::sqrt(v.squaredNorm() + dz2);
  const double s = model[0], c = model[1];
  r[0] = e ? w * (s * h + c + e[0] - range) : w * (s * h + c - range);
  const double inv = h > 1e-9 ? 1.0 / h : 0.0;
  if (J_pose) {
    J_pose[0] = w * s * v.x() * inv;
    J_pose[1] = w * s * v.y() * inv;
    J_pose[2] = 0;
  }
  if (J_model) {
    J_model[0] = w * h;
    J_model[1] = w;
  }
  if (J_d) {
    J_d[0] = -w * s * v.x() * inv;
    J_d[1] = -w * s * v.y() * inv;
  }
  if (J_e) J_e[0] = w;
}

class Range2dCost : public ceres::SizedCostFunction<1, 3, 2> {
 public:
  Range2dCost(const Eigen::Vector2d& b, double dz, double range, double sigma)
      : b_(b), dz2_(dz * dz), range_(range), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    EvaluateRange(b_, dz2_, range_, w_, p[0], p[1], nullptr, nullptr, r,
                  J ? J[0] : nullptr, J ? J[1] : nullptr, nullptr, nullptr);
    return true;
  }

 private:
  Eigen::Vector2d b_;
  double dz2_, range_, w_;
};

}  // namespace

ceres::CostFunction* NewPositionPrior2dCost(const Eigen::Vector2d& z,
                                            const Eigen::Matrix2d& info) {
  return new PositionPrior2dCost(z, info);
}
namespace {
// S e with S^T S = Omega (Omega positive semi-definite), e = Z^-1 X as in
// g2o's EdgeSE2Prior; de/dp = blkdiag(R(theta_m)^T, 1).
class PosePrior2dCost : public ceres::SizedCostFunction<3, 3> {
 public:
  PosePrior2dCost(const Eigen::Vector3d& m, const Eigen::Matrix3d& info)
      : m_(m) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(
        (info + info.transpose()) / 2);
    S_ = es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() *
         es.eigenvectors().transpose();
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Vector3d x(p[0][0], p[0][1], p[0][2]);
    Eigen::Map<Eigen::Vector3d> res(r);
    res = S_ * PosePrior2dError(x, m_);
    if (J && J[0]) {
      const double c = std::cos(m_(2)), s = std::sin(m_(2));
      Eigen::Matrix3d D;
      D << c, s, 0, -s, c, 0, 0, 0, 1;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(J[0]);
      j = S_ * D;
    }
    return true;
  }

 private:
  Eigen::Vector3d m_;
  Eigen::Matrix3d S_;
};
}  // namespace

namespace {
// S e with S^T S = Omega (Omega positive semi-definite), e the error of a
// Geodesic3dCost from the identity to X with measurement Z (g2o's
// EdgeSE3Prior with an identity offset: Z^-1 X); its Jacobians with
// respect to t, q are that cost's with respect to t_j, q_j.
class PosePrior3dCost : public ceres::SizedCostFunction<6, 3, 4> {
 public:
  PosePrior3dCost(const SE3& m, const Eigen::Matrix<double, 6, 6>& info)
      : unit_(m, Eigen::Matrix<double, 6, 6>::Identity()) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(
        (info + info.transpose()) / 2);
    S_ = es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() *
         es.eigenvectors().transpose();
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    static const double kOrigin[3] = {0, 0, 0}, kIdentity[4] = {0, 0, 0, 1};
    const double* params[4] = {kOrigin, kIdentity, p[0], p[1]};
    Eigen::Matrix<double, 6, 1> e;
    Eigen::Matrix<double, 6, 3, Eigen::RowMajor> jt;
    Eigen::Matrix<double, 6, 4, Eigen::RowMajor> jq;
    double* jacobians[4] = {nullptr, nullptr, J && J[0] ? jt.data() : nullptr,
                            J && J[1] ? jq.data() : nullptr};
    if (!unit_.Evaluate(params, e.data(), J ? jacobians : nullptr))
      return false;
    Eigen::Map<Eigen::Matrix<double, 6, 1>> res(r);
    res = S_ * e;
    if (J && J[0]) {
      Eigen::Map<Eigen::Matrix<double, 6, 3, Eigen::RowMajor>> j(J[0]);
      j = S_ * jt;
    }
    if (J && J[1]) {
      Eigen::Map<Eigen::Matrix<double, 6, 4, Eigen::RowMajor>> j(J[1]);
      j = S_ * jq;
    }
    return true;
  }

 private:
  Geodesic3dCost unit_;  // information I: its residual is the error e
  Eigen::Matrix<double, 6, 6> S_;
};
}  // namespace

Eigen::Matrix<double, 6, 1> PosePrior3dError(const SE3& p, const SE3& m) {
  return Geodesic3dError(SE3(), p, m);
}
ceres::CostFunction* NewPosePrior3dCost(
    const SE3& m, const Eigen::Matrix<double, 6, 6>& info) {
  return new PosePrior3dCost(m, info);
}

Eigen::Vector3d PosePrior2dError(const Eigen::Vector3d& p,
                                 const Eigen::Vector3d& m) {
  const double c = std::cos(m(2)), s = std::sin(m(2));
  const double dx = p(0) - m(0), dy = p(1) - m(1);
  return Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy,
                         WrapAngle(p(2) - m(2)));
}
ceres::CostFunction* NewPosePrior2dCost(const Eigen::Vector3d& m,
                                        const Eigen::Matrix3d& info) {
  return new PosePrior2dCost(m, info);
}
ceres::CostFunction* NewRange2dCost(const Eigen::Vector2d& b, double dz,
                                    double range, double sigma) {
  return new Range2dCost(b, dz, range, sigma);
}

namespace {
// Absolute heading of a pose: r = wrap(yaw - z) / sigma.
class HeadingPrior2dCost : public ceres::SizedCostFunction<1, 3> {
 public:
  HeadingPrior2dCost(double z, double sigma) : z_(z), w_(1 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = w_ * WrapAngle(p[0][2] - z_);
    if (J && J[0]) {
      J[0][0] = 0;
      J[0][1] = 0;
      J[0][2] = w_;
    }
    return true;
  }

 private:
  double z_, w_;
};
}  // namespace

ceres::CostFunction* NewHeadingPrior2dCost(double yaw_rad, double sigma_rad) {
  return new HeadingPrior2dCost(yaw_rad, sigma_rad);
}

namespace {
class RangeModelPrior : public ceres::SizedCostFunction<2, 2> {
 public:
  RangeModelPrior(double ss, double sc) : ws_(1 / ss), wc_(1 / sc) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = ws_ * (p[0][0] - 1.0);
    r[1] = wc_ * p[0][1];
    if (J && J[0]) {
      J[0][0] = ws_;
      J[0][1] = 0;
      J[0][2] = 0;
      J[0][3] = wc_;
    }
    return true;
  }

 private:
  double ws_, wc_;
};
}  // namespace

namespace {
class Landmark2dCost : public ceres::SizedCostFunction<2, 3, 2> {
 public:
  Landmark2dCost(const Eigen::Vector2d& z, const Eigen::Matrix2d& info)
      : z_(z), U_(UpperCholesky(info)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double c = std::cos(p[0][2]), s = std::sin(p[0][2]);
    const Eigen::Vector2d d(p[1][0] - p[0][0], p[1][1] - p[0][1]);
    Eigen::Matrix2d RT;
    RT << c, s, -s, c;
    Eigen::Map<Eigen::Vector2d> res(r);
    res = U_ * (RT * d - z_);
    if (J && J[0]) {
      Eigen::Matrix<double, 2, 3> Jp;
      Jp.leftCols<2>() = -RT;
      Eigen::Matrix2d dRT;
      dRT << -s, c, -c, -s;
      Jp.col(2) = dRT * d;
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j0(J[0]);
      j0 = U_ * Jp;
    }
    if (J && J[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> j1(J[1]);
      j1 = U_ * RT;
    }
    return true;
  }

 private:
  Eigen::Vector2d z_;
  Eigen::Matrix2d U_;
};
}  // namespace

ceres::CostFunction* NewLandmark2dCost(const Eigen::Vector2d& z,
                                       const Eigen::Matrix2d& info) {
  return new Landmark2dCost(z, info);
}

ceres::CostFunction* NewRangeModelPrior(double sigma_scale, double sigma_bias) {
  return new RangeModelPrior(sigma_scale, sigma_bias);
}

namespace {
class RangeWithBeaconErrors2dCost
    : public ceres::SizedCostFunction<1, 3, 2, 2, 1> {
 public:
  RangeWithBeaconErrors2dCost(const Eigen::Vector2d& b, double dz,
                              double range, double sigma)
      : b_(b), dz2_(dz * dz), range_(range), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    EvaluateRange(b_, dz2_, range_, w_, p[0], p[1], p[2], p[3], r,
                  J ? J[0] : nullptr, J ? J[1] : nullptr, J ? J[2] : nullptr,
                  J ? J[3] : nullptr);
    return true;
  }

 private:
  Eigen::Vector2d b_;
  double dz2_, range_, w_;
};
}  // namespace

ceres::CostFunction* NewZeroMeanPrior2Cost(double sigma) {
  class Prior : public ceres::SizedCostFunction<2, 2> {
   public:
    explicit Prior(double w) : w_(w) {}
    bool Evaluate(double const* const* p, double* r,
                  double** J) const override {
      r[0] = w_ * p[0][0];
      r[1] = w_ * p[0][1];
      if (J && J[0]) {
        J[0][0] = w_;
        J[0][1] = 0;
        J[0][2] = 0;
        J[0][3] = w_;
      }
      return true;
    }

   private:
    double w_;
  };
  return new Prior(1 / sigma);
}

ceres::CostFunction* NewRangeWithBeaconErrors2dCost(const Eigen::Vector2d& b,
                                                    double dz, double range,
                                                    double sigma) {
  return new RangeWithBeaconErrors2dCost(b, dz, range, sigma);
}

Eigen::Vector3d Geodesic2dError(const Eigen::Vector3d& pi,
                                const Eigen::Vector3d& pj,
                                const Eigen::Vector3d& m) {
  const double ci = std::cos(pi(2)), si = std::sin(pi(2)), cm = std::cos(m(2)),
               sm = std::sin(m(2));
  const double dx = pj(0) - pi(0), dy = pj(1) - pi(1);
  const double lx = ci * dx + si * dy - m(0), ly = -si * dx + ci * dy - m(1);
  return Eigen::Vector3d(cm * lx + sm * ly, -sm * lx + cm * ly,
                         WrapAngle(pj(2) - pi(2) - m(2)));
}

Eigen::Matrix<double, 6, 1> Geodesic3dError(const SE3& pi, const SE3& pj,
                                            const SE3& m) {
  const SE3 E = m.inverse() * (pi.inverse() * pj);
  Eigen::Quaterniond q = E.quaternion();
  if (q.w() < 0) q.coeffs() *= -1;
  Eigen::Matrix<double, 6, 1> e;
  e << E.translation(), q.vec();
  return e;
}

ceres::CostFunction* NewChordalRotationCost(int d, const Eigen::MatrixXd& Rm,
                                            double kappa) {
  if (d == 2) return new ChordalRotationCost<2>(Rm, kappa);
  return new ChordalRotationCost<3>(Rm, kappa);
}
ceres::CostFunction* NewChordalTranslationCost(int d, const Eigen::VectorXd& tm,
                                               double tau) {
  if (d == 2) return new ChordalTranslationCost<2>(tm, tau);
  return new ChordalTranslationCost<3>(tm, tau);
}
ceres::CostFunction* NewGeodesic2dCost(const Eigen::Vector3d& m,
                                       const Eigen::Matrix3d& info) {
  return new Geodesic2dCost(m, info);
}
ceres::CostFunction* NewGeodesic3dCost(
    const SE3& m, const Eigen::Matrix<double, 6, 6>& info) {
  return new Geodesic3dCost(m, info);
}

void DcsLoss::Evaluate(double s, double rho[3]) const {
  if (s <= phi_) {
    rho[0] = s;
    rho[1] = 1;
    rho[2] = 0;
    return;
  }
  const double d = s + phi_;
  rho[0] = phi_ * (3 * s - phi_) / d;
  rho[1] = 4 * phi_ * phi_ / (d * d);
  rho[2] = -8 * phi_ * phi_ / (d * d * d);
}

// ------------------------------------------------------------ navigation
// errors

namespace {

template <typename T>
T WrapT(const T& a) {
  using std::atan2, std::cos, std::sin;
  return atan2(sin(a), cos(a));
}

// b(psi) - g = h(psi) [A..E] from the shared error block.
template <typename T>
T ConstantHeadingError(const std::array<double, 5>& h, const T* e) {
  T b = T(0);
  for (int k = 0; k < 5; ++k) b += h[k] * e[k];
  return b;
}

// The odometry edge of the error model (see NewNavigationOdometry2dCost);
// kSlow: with the per-node slow errors g_i, g_j as two more blocks; kVel:
// with the DVL's slow velocity error v_i (2) as the last block, over dt.
template <bool kSlow, bool kVel>
struct NavigationOdometry2d {
  Eigen::Vector3d delta;
  Eigen::Matrix3d U;
  std::array<double, 5> hi, hj;
  double dt = 0;
  template <typename T>
  bool Residual(const T* pi, const T* pj, const T* e, const T& dg,
                const T* v, T* r) const {
    using std::cos, std::sin;
    const T k = T(1) / (T(1) + e[5]);
    T mx = T(delta(0)), my = T(delta(1));
    if (v) {
      mx -= dt * v[0];
      my -= dt * v[1];
    }
    mx *= k;
    my *= k;
    const T mth = delta(2) - (ConstantHeadingError(hj, e) -
                              ConstantHeadingError(hi, e) + dg);
    // g2o's SE(2) error, as Geodesic2dError.
    const T ci = cos(pi[2]), si = sin(pi[2]), cm = cos(mth), sm = sin(mth);
    const T dx = pj[0] - pi[0], dy = pj[1] - pi[1];
    const T lx = ci * dx + si * dy - mx, ly = -si * dx + ci * dy - my;
    const T err[3] = {cm * lx + sm * ly, -sm * lx + cm * ly,
                      WrapT(T(pj[2] - pi[2] - mth))};
    for (int a = 0; a < 3; ++a) {
      r[a] = T(0);
      for (int b = a; b < 3; ++b) r[a] += U(a, b) * err[b];
    }
    return true;
  }
  template <typename T>
  bool operator()(const T* pi, const T* pj, const T* e, T* r) const {
    return Residual(pi, pj, e, T(0), static_cast<const T*>(nullptr), r);
  }
  template <typename T>
  bool operator()(const T* pi, const T* pj, const T* e, const T* gi,
                  const T* gj, T* r) const {
    return Residual(pi, pj, e, T(gj[0] - gi[0]),
                    static_cast<const T*>(nullptr), r);
  }
  template <typename T>
  bool operator()(const T* pi, const T* pj, const T* e, const T* v,
                  T* r) const {
    return Residual(pi, pj, e, T(0), v, r);
  }
  template <typename T>
  bool operator()(const T* pi, const T* pj, const T* e, const T* gi,
                  const T* gj, const T* v, T* r) const {
    return Residual(pi, pj, e, T(gj[0] - gi[0]), v, r);
  }
};

// The heading reading of the error model (see NewNavigationHeading2dCost).
struct NavigationHeading2d {
  double psi, w;
  std::array<double, 5> h;
  template <typename T>
  bool operator()(const T* p, const T* e, T* r) const {
    r[0] = w * WrapT(T(p[2] + ConstantHeadingError(h, e) - psi));
    return true;
  }
  template <typename T>
  bool operator()(const T* p, const T* e, const T* g, T* r) const {
    r[0] = w * WrapT(T(p[2] + ConstantHeadingError(h, e) + g[0] - psi));
    return true;
  }
};

class NavigationErrorPrior : public ceres::SizedCostFunction<6, 6> {
 public:
  explicit NavigationErrorPrior(const std::array<double, 6>& sigma) {
    for (int i = 0; i < 6; ++i) w_[i] = sigma[i] > 0 ? 1 / sigma[i] : 0.0;
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int i = 0; i < 6; ++i) r[i] = w_[i] * p[0][i];
    if (J && J[0]) {
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> j(J[0]);
      j.setZero();
      for (int i = 0; i < 6; ++i) j(i, i) = w_[i];
    }
    return true;
  }

 private:
  std::array<double, 6> w_;
};

class GaussMarkovCost : public ceres::SizedCostFunction<1, 1, 1> {
 public:
  GaussMarkovCost(double phi, double sigma)
      : phi_(phi), w_(1 / (sigma * std::sqrt(1 - phi * phi))) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = w_ * (p[1][0] - phi_ * p[0][0]);
    if (J && J[0]) J[0][0] = -w_ * phi_;
    if (J && J[1]) J[1][0] = w_;
    return true;
  }

 private:
  double phi_, w_;
};

class ScalarPrior : public ceres::SizedCostFunction<1, 1> {
 public:
  explicit ScalarPrior(double sigma) : w_(1 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = w_ * p[0][0];
    if (J && J[0]) J[0][0] = w_;
    return true;
  }

 private:
  double w_;
};

}  // namespace

ceres::CostFunction* NewNavigationOdometry2dCost(
    const Eigen::Vector3d& delta, const Eigen::Matrix3d& information,
    const std::array<double, 5>& basis_i, const std::array<double, 5>& basis_j,
    bool slow, double velocity_dt_s) {
  const Eigen::Matrix3d U = UpperCholesky(information);
  const bool vel = velocity_dt_s >= 0;
  const double dt = vel ? velocity_dt_s : 0.0;
  if (slow && vel)
    return new ceres::AutoDiffCostFunction<NavigationOdometry2d<true, true>, 3,
                                           3, 3, 6, 1, 1, 2>(
        new NavigationOdometry2d<true, true>{delta, U, basis_i, basis_j, dt});
  if (vel)
    return new ceres::AutoDiffCostFunction<NavigationOdometry2d<false, true>,
                                           3, 3, 3, 6, 2>(
        new NavigationOdometry2d<false, true>{delta, U, basis_i, basis_j, dt});
  if (slow)
    return new ceres::AutoDiffCostFunction<NavigationOdometry2d<true, false>, 3,
                                           3, 3, 6, 1, 1>(
        new NavigationOdometry2d<true, false>{delta, U, basis_i, basis_j});
  return new ceres::AutoDiffCostFunction<NavigationOdometry2d<false, false>, 3,
                                         3, 3, 6>(
      new NavigationOdometry2d<false, false>{delta, U, basis_i, basis_j});
}

ceres::CostFunction* NewGaussMarkov2Cost(double phi, double sigma) {
  class Step : public ceres::SizedCostFunction<2, 2, 2> {
   public:
    Step(double phi, double sigma)
        : phi_(phi), w_(1 / (sigma * std::sqrt(1 - phi * phi))) {}
    bool Evaluate(double const* const* p, double* r,
                  double** J) const override {
      for (int i = 0; i < 2; ++i) r[i] = w_ * (p[1][i] - phi_ * p[0][i]);
      if (J && J[0]) {
        J[0][0] = J[0][3] = -w_ * phi_;
        J[0][1] = J[0][2] = 0;
      }
      if (J && J[1]) {
        J[1][0] = J[1][3] = w_;
        J[1][1] = J[1][2] = 0;
      }
      return true;
    }

   private:
    double phi_, w_;
  };
  return new Step(phi, sigma);
}

ceres::CostFunction* NewNavigationHeading2dCost(
    double psi, double sigma, const std::array<double, 5>& basis, bool slow) {
  auto* f = new NavigationHeading2d{psi, 1 / sigma, basis};
  if (slow)
    return new ceres::AutoDiffCostFunction<NavigationHeading2d, 1, 3, 6, 1>(f);
  return new ceres::AutoDiffCostFunction<NavigationHeading2d, 1, 3, 6>(f);
}

ceres::CostFunction* NewNavigationErrorPrior(
    const std::array<double, 6>& sigma) {
  return new NavigationErrorPrior(sigma);
}

ceres::CostFunction* NewGaussMarkovCost(double phi, double sigma) {
  return new GaussMarkovCost(phi, sigma);
}

ceres::CostFunction* NewScalarPrior(double sigma) {
  return new ScalarPrior(sigma);
}

// ------------------------------------------------------------ kernels

std::unique_ptr<ceres::LossFunction> NewRobustLoss(const std::string& kernel,
                                                   double scale, int dof) {
  if (kernel == "none") return nullptr;
  const double s =
      scale > 0
          ? scale
          : (kernel == "dcs" ? 1.0 : std::sqrt(ChiSquareQuantile(dof, 0.95)));
  if (kernel == "huber") return std::make_unique<ceres::HuberLoss>(s);
  if (kernel == "cauchy") return std::make_unique<ceres::CauchyLoss>(s);
  return std::make_unique<DcsLoss>(s);
}

// ------------------------------------------------------------ factor list

namespace {
ceres::Problem::Options FactorGraphProblemOptions() {
  ceres::Problem::Options o;
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // in losses_
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;       // in manifolds_
  return o;
}
}  // namespace

FactorGraph::FactorGraph() : problem_(FactorGraphProblemOptions()) {}

ceres::ResidualBlockId FactorGraph::Add(ceres::CostFunction* cost,
                                        ceres::LossFunction* loss,
                                        const std::vector<double*>& blocks) {
  return problem_.AddResidualBlock(cost, loss, blocks);
}

ceres::LossFunction* FactorGraph::Kernel(const std::string& kernel,
                                         double scale, int dof) {
  std::unique_ptr<ceres::LossFunction> loss = NewRobustLoss(kernel, scale, dof);
  if (!loss) return nullptr;
  losses_.push_back(std::move(loss));
  return losses_.back().get();
}

ceres::Manifold* FactorGraph::Own(std::unique_ptr<ceres::Manifold> manifold) {
  manifolds_.push_back(std::move(manifold));
  return manifolds_.back().get();
}

void FactorGraph::SetManifold(double* block, ceres::Manifold* manifold) {
  problem_.SetManifold(block, manifold);
}

void FactorGraph::SetConstant(double* block) {
  problem_.SetParameterBlockConstant(block);
}

bool FactorGraph::HasBlock(const double* block) const {
  return problem_.HasParameterBlock(block);
}

int FactorGraph::num_factors() const { return problem_.NumResidualBlocks(); }

}  // namespace auvslam
