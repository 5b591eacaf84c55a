#include "backend/ekf/delayed_state_model.h"

#include <cmath>

#include "datasets/pose_layout.h"
#include "datasets/se2.h"

namespace auvslam {
namespace {
constexpr double kDeg = M_PI / 180;

// A Kalman update of the delayed state (filters/kalman.h), the yaws of the
// current pose and the keyframes wrapped after it.
KalmanUpdateResult UpdateAndWrap(const DelayedStateLayout& L,
                                 const Eigen::VectorXd& y,
                                 const Eigen::MatrixXd& H,
                                 const Eigen::MatrixXd& R, double gate,
                                 Eigen::VectorXd* x, Eigen::MatrixXd* P) {
  const KalmanUpdateResult r = KalmanUpdate(y, H, R, x, P, gate);
  for (int k = L.poses + 2; k < x->size(); k += 3)
    (*x)(k) = WrapAngle((*x)(k));
  return r;
}
}  // namespace

DelayedStateLayout DelayedStateLayout::Make(
    double gyro_std_radps, double gyro_tau_s,
    const NavigationErrorOptions& errors, const DelayedStateRanges& ranges) {
  DelayedStateLayout l;
  int n = 0;
  if (gyro_std_radps > 0) {
    l.gyro = n++;
    l.gyro_std_radps = gyro_std_radps;
    l.gyro_tau_s = gyro_tau_s;
    l.prior_std_.push_back(gyro_std_radps);
  }
  auto add_heading = [&](int term, double std_rad) {
    if (l.heading < 0) l.heading = n;
    l.heading_terms.push_back(term);
    l.prior_std_.push_back(std_rad);
    return n++;
  };
  if (errors.heading_bias_std_deg > 0)
    add_heading(0, errors.heading_bias_std_deg * kDeg);
  if (errors.compass_deviation_std_deg > 0)
    for (int k = 1; k <= 4; ++k)
      add_heading(k, errors.compass_deviation_std_deg * kDeg);
  if (errors.heading_gm_std_deg > 0) {
    l.slow_std_rad = errors.heading_gm_std_deg * kDeg;
    l.slow_tau_s = errors.heading_gm_tau_s;
    l.slow = add_heading(5, l.slow_std_rad);
  }
  if (errors.dvl_scale_std > 0) {
    l.scale = n++;
    l.prior_std_.push_back(errors.dvl_scale_std);
  }
  if (errors.dvl_gm_std_mps > 0) {
    l.velocity = n;
    n += 2;
    l.velocity_std_mps = errors.dvl_gm_std_mps;
    l.velocity_tau_s = errors.dvl_gm_tau_s;
    l.prior_std_.push_back(errors.dvl_gm_std_mps);
    l.prior_std_.push_back(errors.dvl_gm_std_mps);
  }
  if (ranges.scale_std > 0) {
    l.range_scale = n++;
    l.prior_std_.push_back(ranges.scale_std);
  }
  if (ranges.bias_std_m > 0) {
    l.range_bias = n++;
    l.prior_std_.push_back(ranges.bias_std_m);
  }
  l.num_beacons = ranges.num_beacons;
  const BeaconErrorOptions& b = ranges.beacons;
  if (l.num_beacons > 0 && b.beacon_position_std_m > 0) {
    l.beacon_position = n;
    n += 2 * l.num_beacons;
    l.prior_std_.insert(l.prior_std_.end(), 2 * l.num_beacons,
                        b.beacon_position_std_m);
  }
  if (l.num_beacons > 0 && b.beacon_range_gm_std_m > 0) {
    l.beacon_range = n;
    n += l.num_beacons;
    l.beacon_gm_std_m = b.beacon_range_gm_std_m;
    l.beacon_gm_tau_s = b.beacon_range_gm_tau_s;
    l.prior_std_.insert(l.prior_std_.end(), l.num_beacons,
                        b.beacon_range_gm_std_m);
  }
  l.poses = n;
  return l;
}

Eigen::VectorXd DelayedStateLayout::PriorVariances() const {
  Eigen::VectorXd v(poses);
  for (int i = 0; i < poses; ++i) v(i) = prior_std_[i] * prior_std_[i];
  return v;
}

Eigen::RowVectorXd DelayedStateLayout::HeadingBasis(double psi) const {
  const std::array<double, 5> basis = NavigationErrorDraw::Basis(psi);
  Eigen::RowVectorXd h(heading_terms.size());
  for (size_t k = 0; k < heading_terms.size(); ++k)
    h(k) = heading_terms[k] == 5 ? 1.0 : basis[heading_terms[k]];
  return h;
}

void PredictDelayedState(const DelayedStateLayout& L,
                         const DelayedStateStep& step, Eigen::VectorXd* x_ptr,
                         Eigen::MatrixXd* P_ptr) {
  Eigen::VectorXd& x = *x_ptr;
  Eigen::MatrixXd& P = *P_ptr;
  const PlanarIncrement& d = step.increment;
  const int n = static_cast<int>(x.size()), c = n - 3;
  const double dt = (d.t_to - d.t_from).seconds();
  const double bias = L.gyro >= 0 ? x(L.gyro) : 0.0;
  // The displacement in the true vehicle frame: the measured one / (1 + s).
  const double k = L.scale >= 0 ? 1 / (1 + x(L.scale)) : 1.0;
  // The measured displacement less the DVL velocity error's dt v.
  Eigen::Vector2d dm(d.delta.x(), d.delta.y());
  if (L.velocity >= 0) dm -= dt * x.segment<2>(L.velocity);
  const Eigen::Vector4d pose(x(c), x(c + 1), 0, x(c + 2)),
      u(k * dm.x(), k * dm.y(), d.dz_m, d.delta.yaw() - bias * dt);
  Eigen::Vector4d out;
  Eigen::Matrix4d Jp, Ju;
  ComposePlanarPose(pose, u, &out, &Jp, &Ju);
  const auto& sel = kPlanarXyYaw;
  Eigen::Matrix3d F, G;
  // d(current pose) / d(gyro bias) = -dt times the yaw-increment column;
  // d / ds = -(the displacement columns) ([dx, dy] - dt v) / (1 + s)^2;
  // d / dv = -(the displacement columns) dt / (1 + s).
  Eigen::Vector3d gb, fs;
  Eigen::Matrix<double, 3, 2> fv;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      F(i, j) = Jp(sel[i], sel[j]);
      G(i, j) = Ju(sel[i], kIncrementDxDyDyaw[j]) * (j < 2 ? k : 1.0);
    }
    gb(i) = -dt * Ju(sel[i], IncrementLayout::kDyaw);
    fs(i) = -k * k *
            (Ju(sel[i], IncrementLayout::kDx) * dm.x() +
             Ju(sel[i], IncrementLayout::kDy) * dm.y());
    fv(i, 0) = -k * dt * Ju(sel[i], IncrementLayout::kDx);
    fv(i, 1) = -k * dt * Ju(sel[i], IncrementLayout::kDy);
  }
  // P <- A P A^T + noise, A the identity but for the current block's rows
  // [gb (gyro column), fs (scale column), F (current block)] and the
  // Gauss-Markov factors: rows first (from the old rows), then columns.
  const double phi = L.gyro >= 0 ? std::exp(-dt / L.gyro_tau_s) : 1.0;
  const double phi_g = L.slow >= 0 ? std::exp(-dt / L.slow_tau_s) : 1.0;
  const double phi_v =
      L.velocity >= 0 ? std::exp(-dt / L.velocity_tau_s) : 1.0;
  Eigen::MatrixXd rows = F * P.block(c, 0, 3, n);
  if (L.gyro >= 0) rows += gb * P.row(L.gyro);
  if (L.scale >= 0) rows += fs * P.row(L.scale);
  if (L.velocity >= 0) rows += fv * P.middleRows(L.velocity, 2);
  P.block(c, 0, 3, n) = rows;
  if (L.gyro >= 0) P.row(L.gyro) *= phi;
  if (L.slow >= 0) P.row(L.slow) *= phi_g;
  if (L.velocity >= 0) P.middleRows(L.velocity, 2) *= phi_v;
  const double phi_r =
      L.beacon_range >= 0 ? std::exp(-dt / L.beacon_gm_tau_s) : 1.0;
  if (L.beacon_range >= 0) P.middleRows(L.beacon_range, L.num_beacons) *= phi_r;
  Eigen::MatrixXd cols = P.block(0, c, n, 3) * F.transpose();
  if (L.gyro >= 0) cols += P.col(L.gyro) * gb.transpose();
  if (L.scale >= 0) cols += P.col(L.scale) * fs.transpose();
  if (L.velocity >= 0) cols += P.middleCols(L.velocity, 2) * fv.transpose();
  P.block(0, c, n, 3) = cols;
  if (L.gyro >= 0) {
    P.col(L.gyro) *= phi;
    P(L.gyro, L.gyro) += L.gyro_std_radps * L.gyro_std_radps * (1 - phi * phi);
    x(L.gyro) *= phi;
  }
  if (L.slow >= 0) {  // g <- phi g + w (the exact discretisation)
    P.col(L.slow) *= phi_g;
    P(L.slow, L.slow) += L.slow_std_rad * L.slow_std_rad * (1 - phi_g * phi_g);
    x(L.slow) *= phi_g;
  }
  if (L.velocity >= 0) {  // v <- phi v + w per axis, likewise
    P.middleCols(L.velocity, 2) *= phi_v;
    const double q =
        L.velocity_std_mps * L.velocity_std_mps * (1 - phi_v * phi_v);
    P(L.velocity, L.velocity) += q;
    P(L.velocity + 1, L.velocity + 1) += q;
    x.segment<2>(L.velocity) *= phi_v;
  }
  if (L.beacon_range >= 0) {  // e_k <- phi e_k + w, likewise
    P.middleCols(L.beacon_range, L.num_beacons) *= phi_r;
    const double q = L.beacon_gm_std_m * L.beacon_gm_std_m * (1 - phi_r * phi_r);
    for (int k = 0; k < L.num_beacons; ++k)
      P(L.beacon_range + k, L.beacon_range + k) += q;
    x.segment(L.beacon_range, L.num_beacons) *= phi_r;
  }
  P.block<3, 3>(c, c) += G * d.Se2Covariance() * G.transpose();
  // Only the current block changed; the row and column updates are
  // transposes of each other term by term, so only its own 3x3 needs it.
  const Eigen::Matrix3d Pcc = P.block<3, 3>(c, c);
  P.block<3, 3>(c, c) = 0.5 * (Pcc + Pcc.transpose());
  x(c) = out(0);
  x(c + 1) = out(1);
  x(c + 2) = out(3);
  if (step.yaw_std_rad > 0)
    ObserveAbsoluteHeading(L, c, step.yaw_obs_rad, step.yaw_std_rad, x_ptr,
                           P_ptr);
}

void ObserveAbsoluteHeading(const DelayedStateLayout& L, int pose, double psi,
                            double std_rad, Eigen::VectorXd* x,
                            Eigen::MatrixXd* P) {
  const int yaw = pose + 2;
  if (!L.has_heading_errors()) {
    (*x)(yaw) = WrapAngle(psi);
    P->row(yaw).setZero();
    P->col(yaw).setZero();
    (*P)(yaw, yaw) = std_rad * std_rad;
    return;
  }
  // yaw = psi - h(psi) e + v: Cov(yaw, .) = -h P(e, .), Var = h P_ee h^T +
  // std^2 (the other states' covariances with e are unchanged).
  const int nh = static_cast<int>(L.heading_terms.size());
  const Eigen::RowVectorXd h = L.HeadingBasis(psi);
  const Eigen::RowVectorXd row = -h * P->middleRows(L.heading, nh);
  const double var =
      (h * P->block(L.heading, L.heading, nh, nh) * h.transpose())(0, 0) +
      std_rad * std_rad;
  (*x)(yaw) = WrapAngle(psi - h.dot(x->segment(L.heading, nh)));
  P->row(yaw) = row;
  P->col(yaw) = row.transpose();
  (*P)(yaw, yaw) = var;
}

void CloneCurrentPose(Eigen::VectorXd* x_ptr, Eigen::MatrixXd* P_ptr) {
  Eigen::VectorXd& x = *x_ptr;
  Eigen::MatrixXd& P = *P_ptr;
  const int n = static_cast<int>(x.size()), c = n - 3;
  x.conservativeResize(n + 3);
  x.tail<3>() = x.segment<3>(c);
  P.conservativeResize(n + 3, n + 3);
  P.block(n, 0, 3, n) = P.block(c, 0, 3, n);
  P.block(0, n, n, 3) = P.block(0, c, n, 3);
  P.block<3, 3>(n, n) = P.block<3, 3>(c, c);
}

KalmanUpdateResult UpdateWithRelativePose(const DelayedStateLayout& L, int kf,
                                          const Eigen::Vector3d& z,
                                          const Eigen::Matrix3d& R, double gate,
                                          Eigen::VectorXd* x_ptr,
                                          Eigen::MatrixXd* P_ptr) {
  Eigen::VectorXd& x = *x_ptr;
  Eigen::MatrixXd& P = *P_ptr;
  const int c = static_cast<int>(x.size()) - 3;
  Eigen::VectorXd y;
  Eigen::MatrixXd H;
  RelativePoseInnovation(x, {kf, kf + 1, kf + 2}, {c, c + 1, c + 2},
                         Eigen::Vector3d::Zero(), z, &y, &H);
  const KalmanUpdateResult r =
      UpdateAndWrap(L, y, H, Eigen::MatrixXd(R), gate, &x, &P);
  if (r.applied) P = 0.5 * (P + P.transpose());
  return r;
}

KalmanUpdateResult UpdateWithPositionFix(const DelayedStateLayout& L,
                                         const Eigen::Vector2d& z,
                                         const Eigen::Matrix2d& R, double gate,
                                         Eigen::VectorXd* x_ptr,
                                         Eigen::MatrixXd* P_ptr) {
  Eigen::VectorXd& x = *x_ptr;
  Eigen::MatrixXd& P = *P_ptr;
  const int c = static_cast<int>(x.size()) - 3;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, x.size());
  H(0, c) = H(1, c + 1) = 1;
  const Eigen::VectorXd y = z - x.segment<2>(c);
  return UpdateAndWrap(L, y, H, Eigen::MatrixXd(R), gate, &x, &P);
}

KalmanUpdateResult UpdateWithRange(const DelayedStateLayout& L, int slot,
                                   const Eigen::Vector3d& beacon,
                                   double depth_m, double range_m,
                                   double std_m, bool planar, double gate,
                                   double huber_nis, Eigen::VectorXd* x_ptr,
                                   Eigen::MatrixXd* P_ptr) {
  Eigen::VectorXd& x = *x_ptr;
  Eigen::MatrixXd& P = *P_ptr;
  const int c = static_cast<int>(x.size()) - 3;
  const bool in = slot >= 0 && slot < L.num_beacons;
  // d = p - (b_k + d_k).
  Eigen::Vector3d d(x(c) - beacon.x(), x(c + 1) - beacon.y(),
                    planar ? 0.0 : depth_m - beacon.z());
  if (in && L.beacon_position >= 0)
    d.head<2>() -= x.segment<2>(L.beacon_position + 2 * slot);
  const double range = d.norm();
  if (range < 1e-6) return {};
  const double scale = L.range_scale >= 0 ? 1 + x(L.range_scale) : 1.0;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(1, x.size());
  H.block<1, 2>(0, c) = scale * d.head<2>().transpose() / range;
  double h = scale * range;
  if (L.range_scale >= 0) H(0, L.range_scale) = range;
  if (L.range_bias >= 0) H(0, L.range_bias) = 1, h += x(L.range_bias);
  if (in && L.beacon_position >= 0)
    H.block<1, 2>(0, L.beacon_position + 2 * slot) = -H.block<1, 2>(0, c);
  if (in && L.beacon_range >= 0)
    H(0, L.beacon_range + slot) = 1, h += x(L.beacon_range + slot);
  Eigen::VectorXd y(1);
  y(0) = range_m - h;
  const double s = std::max(std_m, 1e-3);
  double var = s * s;
  const Eigen::VectorXd PHt = P * H.transpose();
  const double S0 = H.row(0).dot(PHt) + var, nis0 = y(0) * y(0) / S0;
  const bool down = huber_nis > 0 && nis0 > huber_nis;
  if (down) var *= nis0 / huber_nis;
  KalmanUpdateResult r = UpdateAndWrap(
      L, y, H, Eigen::MatrixXd::Constant(1, 1, var), gate, &x, &P);
  if (down)  // Huber's likelihood under the uninflated S (as UpdateRange)
    r.log_likelihood = -0.5 * (2 * std::sqrt(huber_nis * nis0) - huber_nis +
                               std::log(2 * M_PI * S0));
  return r;
}

}  // namespace auvslam
