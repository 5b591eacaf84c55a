#include "frontend/pose_filter.h"

#include <Eigen/QR>
#include <cmath>

#include "datasets/check.h"
#include "datasets/pose_layout.h"
#include "datasets/se2.h"
#include "filters/unscented.h"

namespace auvslam {

void PlanarPoseEkf::Initialize(Time t, const PlanarPose& pose,
                               const Eigen::Matrix4d& cov,
                               double range_scale_std, double range_bias_std) {
  t_ = t;
  int n = 4;
  scale_index_ = range_scale_std > 0 ? n++ : -1;
  bias_index_ = range_bias_std > 0 ? n++ : -1;
  x_ = Eigen::VectorXd::Zero(n);
  x_.head<4>() = pose.ToVector();
  x_(3) = WrapAngle(x_(3));
  P_ = Eigen::MatrixXd::Zero(n, n);
  P_.topLeftCorner<4, 4>() = cov;
  if (scale_index_ >= 0) {
    x_(scale_index_) = 1.0;
    P_(scale_index_, scale_index_) = range_scale_std * range_scale_std;
  }
  if (bias_index_ >= 0)
    P_(bias_index_, bias_index_) = range_bias_std * range_bias_std;
  gyro_index_ = -1;
  num_beacons_ = 0;
  beacon_position_index_ = beacon_range_index_ = -1;
  dvl_velocity_index_ = -1;
}

void PlanarPoseEkf::AddDvlVelocityError(double std_mps, double tau_s) {
  AUVSLAM_CHECK(clones_begin_ < 0);  // clones stay the last states
  if (dvl_velocity_index_ >= 0 || !(std_mps > 0) || !(tau_s > 0)) return;
  const int n0 = static_cast<int>(x_.size());
  dvl_velocity_index_ = n0;
  dvl_gm_std_mps_ = std_mps;
  dvl_gm_tau_s_ = tau_s;
  x_.conservativeResize(n0 + 2);
  x_.tail<2>().setZero();
  P_.conservativeResize(n0 + 2, n0 + 2);
  P_.rightCols<2>().setZero();
  P_.bottomRows<2>().setZero();
  P_.bottomRightCorner<2, 2>() = Eigen::Matrix2d::Identity() * std_mps * std_mps;
}

void PlanarPoseEkf::AddYawRateBias(double std_radps, double tau_s) {
  AUVSLAM_CHECK(clones_begin_ < 0);  // clones stay the last states
  if (gyro_index_ >= 0 || !(std_radps > 0) || !(tau_s > 0)) return;
  gyro_index_ = static_cast<int>(x_.size());
  gyro_std_radps_ = std_radps;
  gyro_tau_s_ = tau_s;
  x_.conservativeResize(gyro_index_ + 1);
  x_(gyro_index_) = 0;
  P_.conservativeResize(gyro_index_ + 1, gyro_index_ + 1);
  P_.row(gyro_index_).setZero();
  P_.col(gyro_index_).setZero();
  P_(gyro_index_, gyro_index_) = std_radps * std_radps;
}

void PlanarPoseEkf::AddNavigationErrors(double bias_std_rad,
                                        double deviation_std_rad,
                                        double scale_std, double slow_std_rad,
                                        double slow_tau_s) {
  AUVSLAM_CHECK(clones_begin_ < 0);  // clones stay the last states
  if (heading_index_ >= 0 || dvl_scale_index_ >= 0) return;
  std::vector<std::pair<int, double>> terms;  // (basis id, prior std)
  if (bias_std_rad > 0) terms.emplace_back(0, bias_std_rad);
  if (deviation_std_rad > 0)
    for (int k = 1; k <= 4; ++k) terms.emplace_back(k, deviation_std_rad);
  if (slow_std_rad > 0 && slow_tau_s > 0) {
    terms.emplace_back(5, slow_std_rad);
    slow_std_rad_ = slow_std_rad;
    slow_tau_s_ = slow_tau_s;
  }
  const int n0 = static_cast<int>(x_.size());
  const int n = n0 + static_cast<int>(terms.size()) + (scale_std > 0 ? 1 : 0);
  if (n == n0) return;
  x_.conservativeResize(n);
  x_.tail(n - n0).setZero();
  P_.conservativeResize(n, n);
  P_.rightCols(n - n0).setZero();
  P_.bottomRows(n - n0).setZero();
  if (!terms.empty()) heading_index_ = n0;
  for (size_t k = 0; k < terms.size(); ++k) {
    if (terms[k].first == 5) slow_index_ = n0 + static_cast<int>(k);
    heading_terms_.push_back(terms[k].first);
    P_(n0 + k, n0 + k) = terms[k].second * terms[k].second;
  }
  if (scale_std > 0) {
    dvl_scale_index_ = n - 1;
    P_(n - 1, n - 1) = scale_std * scale_std;
  }
}

void PlanarPoseEkf::AddBeaconErrors(int num_beacons, double position_std_m,
                                    double gm_std_m, double gm_tau_s) {
  AUVSLAM_CHECK(clones_begin_ < 0);  // clones stay the last states
  if (num_beacons_ > 0 || num_beacons <= 0) return;
  const bool position = position_std_m > 0, range = gm_std_m > 0 && gm_tau_s > 0;
  if (!position && !range) return;
  num_beacons_ = num_beacons;
  const int n0 = static_cast<int>(x_.size());
  int n = n0;
  if (position) {
    beacon_position_index_ = n;
    n += 2 * num_beacons;
  }
  if (range) {
    beacon_range_index_ = n;
    n += num_beacons;
    beacon_gm_std_m_ = gm_std_m;
    beacon_gm_tau_s_ = gm_tau_s;
  }
  x_.conservativeResize(n);
  x_.tail(n - n0).setZero();
  P_.conservativeResize(n, n);
  P_.rightCols(n - n0).setZero();
  P_.bottomRows(n - n0).setZero();
  for (int i = 0; position && i < 2 * num_beacons; ++i)
    P_(beacon_position_index_ + i, beacon_position_index_ + i) =
        position_std_m * position_std_m;
  for (int k = 0; range && k < num_beacons; ++k)
    P_(beacon_range_index_ + k, beacon_range_index_ + k) = gm_std_m * gm_std_m;
}

Eigen::Vector2d PlanarPoseEkf::beacon_position_error(int k) const {
  if (beacon_position_index_ < 0 || k < 0 || k >= num_beacons_)
    return Eigen::Vector2d::Zero();
  return x_.segment<2>(beacon_position_index_ + 2 * k);
}

double PlanarPoseEkf::beacon_range_error(int k) const {
  if (beacon_range_index_ < 0 || k < 0 || k >= num_beacons_) return 0.0;
  return x_(beacon_range_index_ + k);
}

double PlanarPoseEkf::HeadingBasis(int state, double psi,
                                   double* derivative) const {
  switch (heading_terms_[state]) {
    case 0:
    case 5:
      *derivative = 0;
      return 1;
    case 1:
      *derivative = std::cos(psi);
      return std::sin(psi);
    case 2:
      *derivative = -std::sin(psi);
      return std::cos(psi);
    case 3:
      *derivative = 2 * std::cos(2 * psi);
      return std::sin(2 * psi);
    default:  // 4
      *derivative = -2 * std::sin(2 * psi);
      return std::cos(2 * psi);
  }
}

int PlanarPoseEkf::navigation_error_index(int term) const {
  if (term == 6) return dvl_scale_index_;
  for (size_t k = 0; k < heading_terms_.size(); ++k)
    if (heading_terms_[k] == term) return heading_index_ + static_cast<int>(k);
  return -1;
}

double PlanarPoseEkf::heading_error(double psi) const {
  double b = 0, d;
  for (size_t k = 0; k < heading_terms_.size(); ++k)
    b += x_(heading_index_ + k) * HeadingBasis(k, psi, &d);
  return b;
}

double PlanarPoseEkf::GyroBiasDecay(double dt) const {
  return gyro_index_ >= 0 ? std::exp(-std::max(dt, 0.0) / gyro_tau_s_) : 1.0;
}

void PlanarPoseEkf::Predict(const PlanarIncrement& inc) {
  const double dt = (inc.t_to - inc.t_from).seconds(), phi = GyroBiasDecay(dt);
  const Eigen::Vector4d u(inc.delta.x(), inc.delta.y(), inc.dz_m,
                          inc.delta.yaw() - yaw_rate_bias() * dt);
  Eigen::Vector4d out;
  Eigen::Matrix4d Jp, Ju;
  // The moving states: all but the clones, which the step leaves as they
  // are (identity rows in the transition).
  const int n = static_cast<int>(x_.size());
  const int nb = clones_begin_ >= 0 ? clones_begin_ : n;
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(nb, nb),
                  G = Eigen::MatrixXd::Zero(nb, 4);
  if (heading_index_ < 0 && dvl_scale_index_ < 0 && dvl_velocity_index_ < 0) {
    ComposePlanarPose(x_.head<4>(), u, &out, &Jp, &Ju);
    F.topLeftCorner<4, 4>() = Jp;
    G.topRows<4>() = Ju;
  } else {
    PredictWithNavigationErrors(u, std::max(dt, 0.0), &out, &F, &G);
    Ju = G.topRows<4>();  // for the gyro-bias column below
  }
  if (gyro_index_ >= 0) {
    // d(yaw increment)/db = -dt; b decays by phi.
    F.block<4, 1>(0, gyro_index_) = -dt * Ju.col(IncrementLayout::kDyaw);
    F(gyro_index_, gyro_index_) = phi;
  }
  // The slow heading error decays over dt (its effect on this step's
  // motion, through b(psi), is in F already).
  const double phi_g =
      slow_index_ >= 0 ? std::exp(-std::max(dt, 0.0) / slow_tau_s_) : 1.0;
  if (slow_index_ >= 0) F(slow_index_, slow_index_) = phi_g;
  // The beacons' slowly varying range errors decay likewise.
  const double phi_r = beacon_range_index_ >= 0
                           ? std::exp(-std::max(dt, 0.0) / beacon_gm_tau_s_)
                           : 1.0;
  for (int k = 0; beacon_range_index_ >= 0 && k < num_beacons_; ++k)
    F(beacon_range_index_ + k, beacon_range_index_ + k) = phi_r;
  // And the DVL's slow velocity error.
  const double phi_v = dvl_velocity_index_ >= 0
                           ? std::exp(-std::max(dt, 0.0) / dvl_gm_tau_s_)
                           : 1.0;
  for (int i = 0; dvl_velocity_index_ >= 0 && i < 2; ++i)
    F(dvl_velocity_index_ + i, dvl_velocity_index_ + i) = phi_v;
  Eigen::MatrixXd Pn = F * P_.topLeftCorner(nb, nb) * F.transpose() +
                       G * inc.covariance * G.transpose();
  if (gyro_index_ >= 0) {
    Pn(gyro_index_, gyro_index_) += gyro_std_radps_ * gyro_std_radps_ *
                                    (1 - phi * phi);  // the GM driving noise
    x_(gyro_index_) *= phi;
  }
  if (slow_index_ >= 0) {
    Pn(slow_index_, slow_index_) +=
        slow_std_rad_ * slow_std_rad_ * (1 - phi_g * phi_g);
    x_(slow_index_) *= phi_g;
  }
  for (int k = 0; dvl_velocity_index_ >= 0 && k < 2; ++k) {
    const int i = dvl_velocity_index_ + k;
    Pn(i, i) += dvl_gm_std_mps_ * dvl_gm_std_mps_ * (1 - phi_v * phi_v);
    x_(i) *= phi_v;
  }
  for (int k = 0; beacon_range_index_ >= 0 && k < num_beacons_; ++k) {
    const int i = beacon_range_index_ + k;
    Pn(i, i) += beacon_gm_std_m_ * beacon_gm_std_m_ * (1 - phi_r * phi_r);
    x_(i) *= phi_r;
  }
  if (nb < n) {
    // Cov(moving, clones) <- F Cov(moving, clones).
    P_.topRightCorner(nb, n - nb) = F * P_.topRightCorner(nb, n - nb);
    P_.bottomLeftCorner(n - nb, nb) = P_.topRightCorner(nb, n - nb).transpose();
  }
  P_.topLeftCorner(nb, nb) = 0.5 * (Pn + Pn.transpose());
  x_.head<4>() = out;
  t_ = inc.t_to;
}

// The prediction with the navigation-error states: the increment u
// composed on the pose whose heading is corrected by b(psi), its
// displacement divided by (1 + s); the pose keeps the sensor's heading
// (psi + dyaw); the DVL's slow velocity error v, over the increment's dt
// seconds, is taken off the displacement before the scale. F and G as in
// Predict, with the error states' columns.
void PlanarPoseEkf::PredictWithNavigationErrors(const Eigen::Vector4d& u,
                                                double dt,
                                                Eigen::Vector4d* out,
                                                Eigen::MatrixXd* F,
                                                Eigen::MatrixXd* G) const {
  const double psi = x_(3);
  const int nh = static_cast<int>(heading_terms_.size());
  Eigen::VectorXd h(nh);
  double b = 0, db = 0;
  for (int k = 0; k < nh; ++k) {
    double d;
    h(k) = HeadingBasis(k, psi, &d);
    b += x_(heading_index_ + k) * h(k);
    db += x_(heading_index_ + k) * d;
  }
  const double k = 1 / (1 + dvl_scale_error());
  Eigen::Vector4d ue = u, xe = x_.head<4>();
  ue.head<2>() -= dt * dvl_velocity_error();
  ue.head<2>() *= k;
  xe(3) -= b;
  Eigen::Matrix4d Jp, Ju;
  ComposePlanarPose(xe, ue, out, &Jp, &Ju);
  (*out)(3) = WrapAngle((*out)(3) + b);
  F->topLeftCorner<4, 4>() = Jp;
  F->block<2, 1>(0, 3) *= 1 - db;  // d(psi - b(psi)) / d psi
  for (int j = 0; j < nh; ++j)
    F->block<2, 1>(0, heading_index_ + j) = -Jp.block<2, 1>(0, 3) * h(j);
  if (dvl_scale_index_ >= 0)
    F->block<2, 1>(0, dvl_scale_index_) =
        -Ju.topLeftCorner<2, 2>() * (u.head<2>() - dt * dvl_velocity_error()) *
        (k * k);
  if (dvl_velocity_index_ >= 0)
    F->block<2, 2>(0, dvl_velocity_index_) =
        -Ju.topLeftCorner<2, 2>() * (dt * k);
  G->topRows<4>() = Ju;
  G->block<4, 2>(0, 0) *= k;
}

void PlanarPoseEkf::SetHeading(double yaw_rad, double std_rad) {
  x_(3) = WrapAngle(yaw_rad);
  P_.row(3).setZero();
  P_.col(3).setZero();
  P_(3, 3) = std_rad * std_rad;
}

void PlanarPoseEkf::SetDepth(double depth_m, double std_m) {
  x_(2) = depth_m;
  P_.row(2).setZero();
  P_.col(2).setZero();
  P_(2, 2) = std_m * std_m;
}

bool PlanarPoseEkf::PredictUnscented(const PlanarIncrement& inc) {
  // The sigma points span the moving states (all but the clones) and the
  // increment; the clones' cross-covariances follow by statistical linear
  // regression, Cov(c, f) = Cov(c, b) Cov(b, b)^+ Cov(b, f) (exact for the
  // linear part, and what the unscented filter assumes of f).
  const int n = clones_begin_ >= 0 ? clones_begin_ : static_cast<int>(x_.size());
  // The sigma points are drawn over [x; dx, dy, dyaw, dz] (the yaw
  // increment before the depth change), an order fixed with the UKF's
  // results: over the increment's own order the Cholesky factor and the
  // order of the sums differ, and the output changes in its last digits.
  static constexpr int kAug[4] = {IncrementLayout::kDx, IncrementLayout::kDy,
                                  IncrementLayout::kDyaw, IncrementLayout::kDz};
  Eigen::VectorXd z(n + 4);
  z << x_.head(n), inc.delta.x(), inc.delta.y(), inc.delta.yaw(), inc.dz_m;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n + 4, n + 4);
  C.topLeftCorner(n, n) = P_.topLeftCorner(n, n);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      C(n + i, n + j) = inc.covariance(kAug[i], kAug[j]);
  const int g = gyro_index_;
  const double dt = (inc.t_to - inc.t_from).seconds(), phi = GyroBiasDecay(dt);
  auto f = [n, g, dt, phi](const Eigen::VectorXd& s) {
    Eigen::Vector4d u, out;
    for (int i = 0; i < 4; ++i) u(kAug[i]) = s(n + i);
    if (g >= 0)
      u(IncrementLayout::kDyaw) -= s(g) * dt;  // the gyro bias, as in Predict
    Eigen::Matrix4d Jp, Ju;
    ComposePlanarPose(s.head<4>(), u, &out, &Jp, &Ju);
    Eigen::VectorXd y = s.head(n);
    y.head<4>() = out;
    if (g >= 0) y(g) = phi * s(g);
    return y;
  };
  UnscentedResult r;
  if (!UnscentedTransform(z, C, f, {3}, UnscentedOptions(), &r)) return false;
  const int total = static_cast<int>(x_.size());
  if (n < total) {
    const Eigen::MatrixXd Pbb = P_.topLeftCorner(n, n);
    const Eigen::MatrixXd A =  // Cov(b, b)^+ Cov(b, f)
        Pbb.completeOrthogonalDecomposition().solve(
            Eigen::MatrixXd(r.cross.topRows(n)));
    P_.bottomLeftCorner(total - n, n) = P_.bottomLeftCorner(total - n, n) * A;
    P_.topRightCorner(n, total - n) =
        P_.bottomLeftCorner(total - n, n).transpose();
  }
  x_.head(n) = r.mean;
  x_(3) = WrapAngle(x_(3));
  P_.topLeftCorner(n, n) = r.covariance;
  if (g >= 0) P_(g, g) += gyro_std_radps_ * gyro_std_radps_ * (1 - phi * phi);
  t_ = inc.t_to;
  return true;
}

KalmanUpdateResult PlanarPoseEkf::UpdateFix(const PositionFixRecord& f,
                                            double gate) {
  const int m = f.source == PositionFixRecord::Source::kGps ? 2 : 3;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, x_.size());
  for (int i = 0; i < m; ++i) H(i, i) = 1;
  const Eigen::VectorXd y = f.position_m.head(m) - x_.head(m);
  const Eigen::MatrixXd R = f.covariance_m2.topLeftCorner(m, m);
  const KalmanUpdateResult r = KalmanUpdate(y, H, R, &x_, &P_, gate);
  WrapYaws();
  return r;
}

KalmanUpdateResult PlanarPoseEkf::UpdateRange(const LblRangeRecord& rec,
                                              const Eigen::Vector3d& b,
                                              bool planar, double gate,
                                              double huber_nis,
                                              int beacon_slot) {
  const int slot = beacon_slot < num_beacons_ ? beacon_slot : -1;
  Eigen::Vector3d d = x_.head<3>() - b;
  d.head<2>() -= beacon_position_error(slot);
  if (planar) d.z() = 0;
  const double range = d.norm();
  if (range < 1e-6) return {};
  // h = s |p - (b + d_k)| + c + e_k (s = 1, c = d_k = e_k = 0 without the
  // range-model and beacon states).
  const double scale = range_scale();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(1, x_.size());
  H.block<1, 3>(0, 0) = scale * d.transpose() / range;
  if (scale_index_ >= 0) H(0, scale_index_) = range;
  if (bias_index_ >= 0) H(0, bias_index_) = 1.0;
  if (slot >= 0 && beacon_position_index_ >= 0)
    H.block<1, 2>(0, beacon_position_index_ + 2 * slot) =
        -H.block<1, 2>(0, 0);
  if (slot >= 0 && beacon_range_index_ >= 0)
    H(0, beacon_range_index_ + slot) = 1.0;
  Eigen::VectorXd y(1);
  y(0) = rec.range_m - scale * range - range_bias() -
         beacon_range_error(slot);
  const double s = std::max(rec.std_m, 1e-3);
  double var = s * s;
  const double S0 = (H * P_ * H.transpose())(0, 0) + var;
  const double nis0 = y(0) * y(0) / S0;
  if (huber_nis > 0 && nis0 > huber_nis) var *= nis0 / huber_nis;
  KalmanUpdateResult r =
      KalmanUpdate(y, H, Eigen::MatrixXd::Constant(1, 1, var), &x_, &P_, gate);
  WrapYaws();
  if (huber_nis > 0 && nis0 > huber_nis) {
    // The likelihood the Huber weight implies: rho(u) = 2 sqrt(k u) - k
    // beyond u = k (Huber's loss on the standardised residual, doubled),
    // under the predicted, uninflated S.
    r.log_likelihood = -0.5 * (2 * std::sqrt(huber_nis * nis0) - huber_nis +
                               std::log(2 * M_PI * S0));
  }
  return r;
}

KalmanUpdateResult PlanarPoseEkf::UpdatePose(const Eigen::VectorXd& y,
                                             const Eigen::MatrixXd& H4,
                                             const Eigen::MatrixXd& R,
                                             double gate) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(H4.rows(), x_.size());
  H.leftCols(4) = H4;
  const KalmanUpdateResult r = KalmanUpdate(y, H, R, &x_, &P_, gate);
  WrapYaws();
  return r;
}

void PlanarPoseEkf::WrapYaws() {
  x_(3) = WrapAngle(x_(3));
  if (clones_begin_ >= 0)
    for (int k = clones_begin_ + 2; k < x_.size(); k += 3)
      x_(k) = WrapAngle(x_(k));
}

int PlanarPoseEkf::ClonePose() {
  const int n = static_cast<int>(x_.size());
  if (clones_begin_ < 0) clones_begin_ = n;
  static constexpr int kSel[3] = {0, 1, 3};  // x, y, yaw of [x, y, z, yaw]
  x_.conservativeResize(n + 3);
  P_.conservativeResize(n + 3, n + 3);
  for (int i = 0; i < 3; ++i) {
    x_(n + i) = x_(kSel[i]);
    P_.block(n + i, 0, 1, n) = P_.block(kSel[i], 0, 1, n);
    P_.block(0, n + i, n, 1) = P_.block(0, kSel[i], n, 1);
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) P_(n + i, n + j) = P_(kSel[i], kSel[j]);
  return (n - clones_begin_) / 3;
}

KalmanUpdateResult PlanarPoseEkf::UpdateRelativePose(int clone,
                                                     const Eigen::Vector3d& z,
                                                     const Eigen::Matrix3d& R,
                                                     double gate) {
  AUVSLAM_CHECK(clone >= 0 && clone < num_clones());
  const int c = clones_begin_ + 3 * clone;
  return RelativePoseUpdate(c, x_.segment<3>(c), z, R, gate);
}

KalmanUpdateResult PlanarPoseEkf::UpdateRelativeToFixedPose(
    const Eigen::Vector3d& from, const Eigen::Vector3d& z,
    const Eigen::Matrix3d& R, double gate) {
  return RelativePoseUpdate(-1, from, z, R, gate);
}

KalmanUpdateResult PlanarPoseEkf::RelativePoseUpdate(int c,
                                                     const Eigen::Vector3d& from,
                                                     const Eigen::Vector3d& z,
                                                     const Eigen::Matrix3d& R,
                                                     double gate) {
  Eigen::VectorXd y;
  Eigen::MatrixXd H;
  RelativePoseInnovation(x_, {c, c + 1, c + 2}, {0, 1, 3}, from, z, &y, &H);
  const KalmanUpdateResult r =
      KalmanUpdate(y, H, Eigen::MatrixXd(R), &x_, &P_, gate);
  WrapYaws();
  return r;
}

}  // namespace auvslam
