// A 4-DOF pose EKF over [x, y, z, yaw] driven by the frontend's DR
// increments (prediction: pose (+) increment, P = Jp P Jp^T + Ju C Ju^T, the
// form of Mu et al. 2022 eq. 12) and corrected by absolute fixes and LBL
// ranges. Used by the `dr` backend (prediction, with SetHeading where the
// attitude sensor observes the heading), the `fused-dr` backend (Barkby et al.
// 2012's "USBL/LBL fused DR" baseline) and `ekf`.
#ifndef AUVSLAM_FRONTEND_POSE_FILTER_H_
#define AUVSLAM_FRONTEND_POSE_FILTER_H_

#include <Eigen/Core>
#include <vector>

#include "datasets/planar_pose.h"
#include "datasets/sensors.h"
#include "filters/kalman.h"
#include "frontend/nav_filter.h"

namespace auvslam {

class PlanarPoseEkf {
 public:
  // Starts at `pose` with `covariance` over [x, y, z, yaw] (PlanarState
  // order). Optional range-model states: `range_scale_std` > 0 adds the
  // acoustic range scale factor s (sound-speed error) and `range_bias_std`
  // > 0 a range offset c (transponder delay), so that h = s |p - b| + c.
  void Initialize(Time t, const PlanarPose& pose,
                  const Eigen::Matrix4d& covariance,
                  double range_scale_std = 0.0, double range_bias_std = 0.0);
  double range_scale() const {
    return scale_index_ >= 0 ? x_(scale_index_) : 1.0;
  }
  double range_bias() const { return bias_index_ >= 0 ? x_(bias_index_) : 0.0; }
  // Appends a yaw-rate (gyro) bias state b, rad/s, for a heading chained
  // from gyro increments, which diverges with time (Mu et al. 2022 §2, the
  // IMU): each prediction's yaw increment becomes dyaw - b dt, and b is a
  // first-order Gauss-Markov process with stationary std `std_radps` and
  // correlation time `tau_s` (prior b = 0). Updates that observe the heading
  // (scan matches) then estimate b. Call after Initialize, once.
  void AddYawRateBias(double std_radps, double tau_s);
  double yaw_rate_bias() const {
    return gyro_index_ >= 0 ? x_(gyro_index_) : 0.0;
  }
  // Appends the navigation-error states of a DVL and an absolute heading
  // sensor, constant over the mission (prior 0): the heading error
  // b(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi (a bias A
  // with prior std `bias_std_rad`, the compass-deviation coefficients B..E
  // with `deviation_std_rad` each; Bowditch 2002) and the DVL scale factor
  // s (measured displacement = (1 + s) x true; prior std `scale_std`); a
  // std of 0 leaves its states out. `slow_std_rad` > 0 adds a slowly
  // varying heading error g to b(psi), a first-order Gauss-Markov process
  // with that stationary std and correlation time `slow_tau_s` (the
  // simulator's heading_gm_*). Each prediction then moves the position
  // along the heading less b(psi) by the increment over (1 + s): the
  // position covariance grows as the errors make dead reckoning drift, and
  // fixes and ranges estimate them. Predict only (not PredictUnscented).
  // Call after Initialize, once.
  void AddNavigationErrors(double bias_std_rad, double deviation_std_rad,
                           double scale_std, double slow_std_rad = 0,
                           double slow_tau_s = 0);
  // The heading error b(psi) at `psi` (rad) and the DVL scale factor, as
  // estimated (0 without the states).
  double heading_error(double psi) const;
  // The state index of a navigation error: `term` 0..4 the heading terms
  // A..E, 5 the slow heading error g, 6 the DVL scale factor; -1 when it is
  // not a state.
  int navigation_error_index(int term) const;
  double dvl_scale_error() const {
    return dvl_scale_index_ >= 0 ? x_(dvl_scale_index_) : 0.0;
  }
  // Appends the DVL's slowly varying velocity error v (body frame, x and y;
  // m/s), a first-order Gauss-Markov process per axis with stationary std
  // `std_mps` and correlation time `tau_s` (prior 0): the measured
  // displacement of an increment over dt is (1 + s) x true + dt v, so each
  // prediction subtracts dt v before the scale, and fixes and ranges
  // estimate v. Predict only (not PredictUnscented). Call after Initialize
  // and AddNavigationErrors, before any clone, once.
  void AddDvlVelocityError(double std_mps, double tau_s);
  Eigen::Vector2d dvl_velocity_error() const {
    return dvl_velocity_index_ >= 0 ? Eigen::Vector2d(x_.segment<2>(dvl_velocity_index_))
                                    : Eigen::Vector2d::Zero();
  }
  int dvl_velocity_index() const { return dvl_velocity_index_; }
  // Appends the errors of `num_beacons` LBL beacons (slots 0 .. num_beacons
  // - 1, numbered by the caller): each beacon's horizontal survey error d_k
  // (the beacon stands at its surveyed position + d_k; constant, prior
  // N(0, position_std_m^2) on each axis) and its slowly varying range error
  // e_k (a first-order Gauss-Markov process with stationary std `gm_std_m`
  // and correlation time `gm_tau_s`, decayed by Predict). A std of 0 leaves
  // those states out. A range to slot k then reads h = s |p - (b + d_k)| +
  // c + e_k (UpdateRange's `beacon_slot`): the errors a beacon's ranges
  // share, which white range noise cannot represent, so that the fixes'
  // pull on the pose is weighed against them. Predict only (not
  // PredictUnscented). Call after Initialize, before any clone, once.
  void AddBeaconErrors(int num_beacons, double position_std_m,
                       double gm_std_m, double gm_tau_s);
  // Beacon slot k's estimated survey error [dx, dy], m, and slowly varying
  // range error, m (0 without the states).
  Eigen::Vector2d beacon_position_error(int k) const;
  double beacon_range_error(int k) const;
  int num_beacon_slots() const { return num_beacons_; }
  // The state indices of slot k's survey error (its x; y follows) and of
  // its range error; -1 when not states.
  int beacon_position_index(int k) const {
    return beacon_position_index_ >= 0 && k >= 0 && k < num_beacons_
               ? beacon_position_index_ + 2 * k
               : -1;
  }
  int beacon_range_index(int k) const {
    return beacon_range_index_ >= 0 && k >= 0 && k < num_beacons_
               ? beacon_range_index_ + k
               : -1;
  }
  // The full state's covariance (pose, then the optional states, then the
  // clones).
  const Eigen::MatrixXd& full_covariance() const { return P_; }
  // Stochastic cloning (Roman & Singh 2005, the delayed-state EKF): appends
  // a copy of the current [x, y, yaw] to the state, fully correlated with
  // it, and returns its id (0, 1, ...). Predictions leave clones unchanged
  // (only their cross-covariances with the moving states evolve, in
  // O(k n) for k moving states and n states), and every update corrects
  // them through those correlations, so that a later relative-pose
  // measurement to the clone (UpdateRelativePose) is consistent. Call after
  // the optional states are added (Add*).
  int ClonePose();
  // Clone `k`'s [x, y, yaw] (its covariance: full_covariance()'s block
  // at clone_index(k)).
  Eigen::Vector3d clone(int k) const { return x_.segment<3>(clone_index(k)); }
  int clone_index(int k) const { return clones_begin_ + 3 * k; }
  int num_clones() const {
    return clones_begin_ < 0 ? 0 : (static_cast<int>(x_.size()) - clones_begin_) / 3;
  }
  // The current pose seen from clone `clone`: z = [dx, dy, dyaw] in the
  // clone's frame, covariance R (h as in Roman & Singh 2005, the relative
  // pose), gated at NIS `gate` (0: none).
  KalmanUpdateResult UpdateRelativePose(int clone, const Eigen::Vector3d& z,
                                        const Eigen::Matrix3d& R, double gate);
  // The same from a fixed, exactly known pose `from` = [x, y, yaw] (no
  // clone: e.g. the start pose of a filter initialised with zero
  // covariance).
  KalmanUpdateResult UpdateRelativeToFixedPose(const Eigen::Vector3d& from,
                                               const Eigen::Vector3d& z,
                                               const Eigen::Matrix3d& R,
                                               double gate);
  void Predict(const PlanarIncrement& inc);
  // The same motion model through the unscented transform (the UKF variant
  // of Mu et al. 2022 §4.2): sigma points of [state, increment] composed
  // exactly. False (state unchanged) if the covariance has no Cholesky factor.
  bool PredictUnscented(const PlanarIncrement& inc);
  // Mu et al. 2022 eq. (9)-(10): the heading state becomes the attitude
  // sensor's absolute heading (F_X has a zero heading row), so its variance is
  // std_rad^2 and its correlations with the other states vanish.
  void SetHeading(double yaw_rad, double std_rad);
  // The same for the depth, observed directly by the depth sensor (Barkby et
  // al. 2012 §3.1): z becomes the navigation filter's depth, with its variance.
  void SetDepth(double depth_m, double std_m);
  // GPS: x, y; USBL: x, y, z. `gate` = NIS threshold (0: none).
  KalmanUpdateResult UpdateFix(const PositionFixRecord& fix, double gate);
  // Range to a beacon; `planar` uses the horizontal distance only (2D logs).
  // `huber_nis` > 0: a range whose NIS exceeds it is down-weighted (its
  // variance inflated by NIS / huber_nis, the Huber influence) instead of
  // trusted; `gate` > 0 rejects beyond it. The result's log_likelihood is
  // then Huber's: -(rho(NIS) + log 2 pi S) / 2 under the uninflated S, with
  // rho(u) = u up to huber_nis and 2 sqrt(huber_nis u) - huber_nis beyond.
  // `beacon_slot` >= 0 (with AddBeaconErrors) adds that beacon's survey and
  // range errors to h.
  KalmanUpdateResult UpdateRange(const LblRangeRecord& r,
                                 const Eigen::Vector3d& beacon, bool planar,
                                 double gate, double huber_nis = 0.0,
                                 int beacon_slot = -1);
  // A generic update y = z - h(x) with Jacobian H over the pose [x, y, z,
  // yaw]; angles in y must be wrapped by the caller.
  KalmanUpdateResult UpdatePose(const Eigen::VectorXd& y,
                                const Eigen::MatrixXd& H4,
                                const Eigen::MatrixXd& R, double gate);
  PlanarPose pose() const { return PlanarPose::FromVector(x_.head<4>()); }
  Eigen::Matrix4d covariance() const { return P_.topLeftCorner<4, 4>(); }
  Time time() const { return t_; }

 private:
  // The gyro bias's Gauss-Markov factor exp(-dt / tau) over dt seconds (1
  // without the state).
  double GyroBiasDecay(double dt) const;
  void PredictWithNavigationErrors(const Eigen::Vector4d& u, double dt,
                                   Eigen::Vector4d* out, Eigen::MatrixXd* F,
                                   Eigen::MatrixXd* G) const;
  // The heading-error basis h(psi): term k of
  // [1, sin psi, cos psi, sin 2psi, cos 2psi, 1 (the slow error g)] for each
  // heading state, and its derivative.
  double HeadingBasis(int state, double psi, double* derivative) const;
  int scale_index_ = -1, bias_index_ = -1, gyro_index_ = -1;
  // Heading-error states at heading_index_ .. + heading_terms_.size() - 1,
  // term ids into the basis; the DVL scale state.
  int heading_index_ = -1, dvl_scale_index_ = -1;
  std::vector<int> heading_terms_;
  int slow_index_ = -1;  // the slow heading error g (a heading state)
  int dvl_velocity_index_ = -1;  // [vx, vy], the DVL's slow velocity error
  double dvl_gm_std_mps_ = 0, dvl_gm_tau_s_ = 0;
  // Beacon errors: [dx, dy] of slot k at beacon_position_index_ + 2k, e_k
  // at beacon_range_index_ + k; -1: not states.
  int num_beacons_ = 0, beacon_position_index_ = -1, beacon_range_index_ = -1;
  double beacon_gm_std_m_ = 0, beacon_gm_tau_s_ = 0;
  // The first clone's index (clones are the last states, [x, y, yaw]
  // each); -1: none.
  int clones_begin_ = -1;
  // Wraps the current and cloned yaws after an update.
  void WrapYaws();
  // The relative-pose update from `from` = [x, y, yaw], the state's clone
  // starting at index `c` (-1: `from` is fixed).
  KalmanUpdateResult RelativePoseUpdate(int c, const Eigen::Vector3d& from,
                                        const Eigen::Vector3d& z,
                                        const Eigen::Matrix3d& R, double gate);
  double gyro_std_radps_ = 0, gyro_tau_s_ = 0;
  double slow_std_rad_ = 0, slow_tau_s_ = 0;
  Eigen::VectorXd x_ = Eigen::VectorXd::Zero(4);
  Eigen::MatrixXd P_ = Eigen::MatrixXd::Zero(4, 4);
  Time t_;
};

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_POSE_FILTER_H_
