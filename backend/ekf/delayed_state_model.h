// The state layout and motion model of `ekf-delayed`, the pose-augmented
// (delayed-state) EKF of Roman & Singh 2005: [gyro bias (optional),
// navigation errors (optional), keyframe poses..., current pose], each pose
// [x, y, yaw] with the vehicle's true heading. The navigation errors are
// those of frontend/navigation_errors.h: the heading sensor reads
// psi = yaw + b(psi), b(psi) = A + B sin psi + C cos psi + D sin 2psi +
// E cos 2psi + g (Bowditch 2002 for the deviation terms; g first-order
// Gauss-Markov), and the DVL measures (1 + s) x the displacement + dt v,
// v its slowly varying velocity error (body frame, first-order
// Gauss-Markov per axis; PlanarPoseEkf::AddDvlVelocityError's model). So an
// increment measured in the sensor-heading frame at its start is
// (delta - dt v) / (1 + s) in the true vehicle frame, and an absolute heading
// reading sets the yaw to psi - b(psi): the heading-error states enter at
// the heading readings, the scale at every prediction, and keyframe clones
// keep their cross-covariances with them, so that loop closures (true
// relative poses) estimate what they observe.
#ifndef AUVSLAM_BACKEND_EKF_DELAYED_STATE_MODEL_H_
#define AUVSLAM_BACKEND_EKF_DELAYED_STATE_MODEL_H_

#include <Eigen/Core>
#include <vector>

#include "filters/kalman.h"
#include "frontend/nav_filter.h"
#include "frontend/navigation_errors.h"

namespace auvslam {

// The LBL range model's states (all 0: none, as without ranges): h = (1 +
// s_r) |p - (b_k + d_k)| + c + e_k for a range to beacon slot k at its
// surveyed position b_k, with the range scale error s_r (prior std
// `scale_std`), the offset c (`bias_std_m`) and the beacon errors of
// BeaconErrorOptions: the survey error d_k (horizontal) and the slowly
// varying range error e_k (Gauss-Markov), as PlanarPoseEkf::UpdateRange's.
struct DelayedStateRanges {
  int num_beacons = 0;
  double scale_std = 0;
  double bias_std_m = 0;
  BeaconErrorOptions beacons;
};

struct DelayedStateLayout {
  // The yaw-rate (gyro) bias, rad/s, Gauss-Markov (-1: none).
  int gyro = -1;
  double gyro_std_radps = 0, gyro_tau_s = 3600;
  // The heading-error states from `heading` on, one per entry of
  // heading_terms (basis ids: 0..4 = A..E, 5 = g); g at `slow`, the DVL
  // scale factor at `scale`, the DVL velocity error [vx, vy] (m/s, body
  // frame) at `velocity` (-1: none).
  int heading = -1, slow = -1, scale = -1, velocity = -1;
  std::vector<int> heading_terms;
  double slow_std_rad = 0, slow_tau_s = 600;
  double velocity_std_mps = 0, velocity_tau_s = 300;
  // The range model (DelayedStateRanges; -1: none): s_r at `range_scale`,
  // c at `range_bias`, d_k at `beacon_position` + 2k, e_k at
  // `beacon_range` + k, k < num_beacons.
  int range_scale = -1, range_bias = -1, beacon_position = -1,
      beacon_range = -1, num_beacons = 0;
  double beacon_gm_std_m = 0, beacon_gm_tau_s = 600;
  int poses = 0;  // the first keyframe pose's index

  // The states of a gyro bias of std `gyro_std_radps` (0: none), of
  // `errors` and of `ranges` (a std of 0 leaves its states out), in that
  // order.
  static DelayedStateLayout Make(double gyro_std_radps, double gyro_tau_s,
                                 const NavigationErrorOptions& errors,
                                 const DelayedStateRanges& ranges = {});
  bool has_heading_errors() const { return heading >= 0; }
  // The prior variances of the leading states (the error states' stds
  // squared), size `poses`.
  Eigen::VectorXd PriorVariances() const;
  // h(psi) = d b(psi) / d(heading-error states).
  Eigen::RowVectorXd HeadingBasis(double psi) const;

 private:
  std::vector<double> prior_std_;  // of states 0 .. poses - 1
};

// One DR increment and the heading sensor at its end.
struct DelayedStateStep {
  PlanarIncrement increment;
  double yaw_obs_rad = 0;
  double yaw_std_rad = 0;  // > 0: the heading is read absolutely at t_to
};

// The prediction of the current pose (the last three states) over one
// increment, x and P in place in O(n) (only the current block's rows and
// columns and the Gauss-Markov states change): [x, y] += R(yaw) ([dx, dy] -
// dt v) / (1 + s), yaw += dyaw - b_gyro dt, the
// Gauss-Markov states (the beacons' range errors too) decay by
// exp(-dt / tau) and gain their driving noise,
// then the heading reading if the step has one (ObserveAbsoluteHeading).
void PredictDelayedState(const DelayedStateLayout& layout,
                         const DelayedStateStep& step, Eigen::VectorXd* x,
                         Eigen::MatrixXd* P);

// The heading reading psi (std `std_rad`) as the yaw of the pose at index
// `pose` (Mu et al. 2022 eq. 9: a zero row in the transition): yaw = psi -
// b(psi), so its row becomes -h(psi) over the heading-error states, and its
// variance std^2 + h P h^T.
void ObserveAbsoluteHeading(const DelayedStateLayout& layout, int pose,
                            double psi, double std_rad, Eigen::VectorXd* x,
                            Eigen::MatrixXd* P);

// Clones the current pose as a new keyframe (state augmentation, Roman &
// Singh 2005): the state becomes [..., keyframes..., clone, current]
// with the clone and the current pose fully correlated (and the clone
// correlated with every other state as the current pose is), in O(n^2).
void CloneCurrentPose(Eigen::VectorXd* x, Eigen::MatrixXd* P);

// A loop-closure constraint z = [dx, dy, dyaw], covariance R: the current
// pose seen from the keyframe pose at index `keyframe`, h = relative pose
// (Roman & Singh 2005), a Kalman update of the joint state
// gated at NIS `gate` (0: none); the yaws are wrapped afterwards.
KalmanUpdateResult UpdateWithRelativePose(const DelayedStateLayout& layout,
                                          int keyframe,
                                          const Eigen::Vector3d& z,
                                          const Eigen::Matrix3d& R, double gate,
                                          Eigen::VectorXd* x,
                                          Eigen::MatrixXd* P);

// An absolute horizontal position fix z = [x, y] (GPS, or a USBL fix's
// horizontal part), covariance R, of the current pose: h = its [x, y], a
// Kalman update of the joint state (the keyframes and error states move
// through their correlations) gated at NIS `gate` (0: none).
KalmanUpdateResult UpdateWithPositionFix(const DelayedStateLayout& layout,
                                         const Eigen::Vector2d& z,
                                         const Eigen::Matrix2d& R, double gate,
                                         Eigen::VectorXd* x,
                                         Eigen::MatrixXd* P);

// An LBL range `range_m` (std `std_m`) from the current pose at depth
// `depth_m` (not a state: the depth sensor's) to beacon slot `slot` at
// `beacon` (its surveyed position): h as in DelayedStateRanges, the
// horizontal distance only when `planar`. `huber_nis` > 0 and `gate` as
// PlanarPoseEkf::UpdateRange's (down-weighted beyond huber_nis, rejected
// beyond gate; 0: none), its Huber log-likelihood too.
KalmanUpdateResult UpdateWithRange(const DelayedStateLayout& layout, int slot,
                                   const Eigen::Vector3d& beacon,
                                   double depth_m, double range_m,
                                   double std_m, bool planar, double gate,
                                   double huber_nis, Eigen::VectorXd* x,
                                   Eigen::MatrixXd* P);

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_EKF_DELAYED_STATE_MODEL_H_
