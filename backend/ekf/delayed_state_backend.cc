// `ekf-delayed`: pose-augmented (delayed-state) EKF in the style of Roman &
// Singh (2005): the state stacks keyframe poses [x, y, yaw] cloned from the
// current pose every `keyframe_interval_s` and at every constraint's t_from
// (the frontend's anchor increments), plus the current pose; DR
// increments predict the current pose, and each loop-closure constraint
// (the same file every backend reads) updates the joint state with
// h = relative pose of the current pose in the keyframe at t_from.
// Optionally a yaw-rate (gyro) bias state in front of the poses, for a
// gyro-integrated heading: the constraints then estimate it.
#include <cmath>

#include "backend/backend.h"
#include "backend/ekf/heading_options.h"
#include "datasets/config_binder.h"
#include "datasets/pose_layout.h"
#include "filters/kalman.h"
#include "frontend/backend_common.h"
#include "frontend/nav_filter.h"

namespace auvslam {
namespace {

struct DelayedStateOptions {
  // absolute: after each prediction the current heading is the attitude
  // sensor's absolute heading (as in `dr`, Mu et al. 2022 eq. 9); increments:
  // chained from the DR increments.
  std::string heading = "absolute";
  // > 0 (with heading: increments): a yaw-rate bias b, this prior and
  // stationary std (deg/h), Gauss-Markov with correlation time
  // gyro_bias_tau_s; each increment's yaw becomes dyaw - b dt, as in `ekf`.
  // The DR covariance then grows with the gyro's drift, so loop closures
  // on a gyro-integrated heading (datasets/sim/configs/drifting-imu.yaml)
  // pass the gate. 0: no bias state.
  double gyro_bias_std_degph = 0;
  double gyro_bias_tau_s = 3600;
  double keyframe_interval_s = 5.0;
  // A constraint's t_from must be this close to a keyframe (anchors make
  // it exact; the tolerance only matters for constraints without one).
  double constraint_time_tolerance_s = 2.5;
  double gate_prob = 0.999;  // chi-square gate (3 dof); 0: none
  template <class B>
  void Bind(B& b) {
    BindHeadingAndGyroBias(b, &heading, &gyro_bias_std_degph, &gyro_bias_tau_s);
    b.Field("keyframe_interval_s", &keyframe_interval_s);
    b.Check(keyframe_interval_s > 0, "keyframe_interval_s", "must be > 0");
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Field("gate_prob", &gate_prob);
  }
};

class DelayedStateBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    gyro_std_radps_ = o_.gyro_bias_std_degph * M_PI / 180 / 3600;
    b0_ = gyro_std_radps_ > 0 ? 1 : 0;
    x_ = Eigen::VectorXd::Zero(b0_ + 3);
    x_.tail<3>() << c.start.position_m.x(), c.start.position_m.y(),
        c.start.rpy_rad(2);
    P_ = Eigen::MatrixXd::Zero(b0_ + 3, b0_ + 3);
    if (b0_) P_(0, 0) = gyro_std_radps_ * gyro_std_radps_;
    z_ = c.start.position_m.z();
    rp_ = c.start.rpy_rad.head<2>();
    t_ = c.start.t;
    AddKeyframe();
    Record();
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    nis_.Report(&result->summary.counters);
    result->nis_over_time = nis_.series;
    result->trajectory = std::move(trajectory_);
    result->summary.counters["keyframes"] =
        static_cast<double>(keyframe_t_.size());
    result->summary.counters["loop_closures_used"] = used_;
    result->summary.counters["loop_closures_rejected"] = rejected_;
    // Of those, constraints whose times matched no keyframe / current pose
    // (the rest failed the Mahalanobis gate).
    result->summary.counters["loop_closures_unplaced"] = unplaced_;
    result->summary.counters["state_dimension"] =
        static_cast<double>(x_.size());
    if (b0_)
      result->summary.counters["gyro_bias_final_degph"] =
          x_(0) * 180 / M_PI * 3600;
    return Status::Ok();
  }

 private:
  int Cur() const { return static_cast<int>(x_.size()) - 3; }

  void Handle(const OdometryIncrement& inc) {
    const PlanarIncrement& d = inc.increment;
    // Predict the current pose block: pose (+) increment (planar part).
    const int c = Cur();
    Eigen::Vector4d pose(x_(c), x_(c + 1), z_, x_(c + 2)), out;
    const double dt = (d.t_to - d.t_from).seconds();
    const double bias = b0_ ? x_(0) : 0.0;
    const Eigen::Vector4d u(d.delta.x(), d.delta.y(), d.dz_m,
                            d.delta.yaw() - bias * dt);
    Eigen::Matrix4d Jp, Ju;
    ComposePlanarPose(pose, u, &out, &Jp, &Ju);
    const auto& sel = kPlanarXyYaw;
    Eigen::Matrix3d F, G;
    Eigen::Vector3d
        gb;  // d(current pose) / d(bias) = -dt times the yaw-increment column
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        F(i, j) = Jp(sel[i], sel[j]);
        G(i, j) = Ju(sel[i], kIncrementDxDyDyaw[j]);
      }
      gb(i) = -dt * Ju(sel[i], IncrementLayout::kDyaw);
    }
    const Eigen::Matrix3d Q = d.Se2Covariance();
    // P <- A P A^T + B Q B^T + Q_b. A is the identity but for the current
    // block's rows, [gb (bias column), F (current block)], and the bias's
    // Gauss-Markov factor phi: rows first (from the old bias row), then
    // columns (from the old bias column).
    const int n = static_cast<int>(x_.size());
    const double phi = b0_ ? std::exp(-dt / o_.gyro_bias_tau_s) : 1.0;
    if (b0_) {
      P_.block(c, 0, 3, n) = F * P_.block(c, 0, 3, n) + gb * P_.row(0);
      P_.row(0) *= phi;
      P_.block(0, c, n, 3) =
          P_.block(0, c, n, 3) * F.transpose() + P_.col(0) * gb.transpose();
      P_.col(0) *= phi;
      P_(0, 0) += gyro_std_radps_ * gyro_std_radps_ * (1 - phi * phi);
      x_(0) *= phi;
    } else {
      P_.block(c, 0, 3, n) = F * P_.block(c, 0, 3, n);
      P_.block(0, c, n, 3) = P_.block(0, c, n, 3) * F.transpose();
    }
    P_.block<3, 3>(c, c) += G * Q * G.transpose();
    // Only the current block changed; the row and column updates are
    // transposes of each other term by term, so only its own 3x3 needs it.
    const Eigen::Matrix3d Pcc = P_.block<3, 3>(c, c);
    P_.block<3, 3>(c, c) = 0.5 * (Pcc + Pcc.transpose());
    x_(c) = out(0);
    x_(c + 1) = out(1);
    x_(c + 2) = out(3);
    if (o_.heading == "absolute" && inc.yaw_std_rad > 0) {
      // The heading is observed directly: its row of the transition is zero.
      x_(c + 2) = WrapAngle(inc.rpy_rad(2));
      P_.row(c + 2).setZero();
      P_.col(c + 2).setZero();
      P_(c + 2, c + 2) = inc.yaw_std_rad * inc.yaw_std_rad;
    }
    z_ = inc.depth_std_m > 0
             ? inc.depth_m
             : out(2);  // the depth sensor's depth where there is one
    rp_ = inc.rpy_rad.head<2>();
    t_ = d.t_to;
    // Every keyframe_interval_s, and where a constraint will start (the
    // frontend cuts an anchor increment at each constraint's t_from).
    if ((inc.anchor && t_ > keyframe_t_.back()) ||
        (t_ - keyframe_t_.back()).seconds() >= o_.keyframe_interval_s)
      AddKeyframe();
    Record();
  }

  void Handle(const LoopConstraint& lc) {
    // The frontend emits an increment ending at t_to just before the
    // constraint.
    if (std::abs((lc.t_to - t_).seconds()) >
        1e-6 + o_.constraint_time_tolerance_s) {
      ++rejected_, ++unplaced_;
      return;
    }
    int best = -1;
    double bd = o_.constraint_time_tolerance_s;
    for (size_t k = 0; k < keyframe_t_.size(); ++k) {
      const double dt = std::abs((keyframe_t_[k] - lc.t_from).seconds());
      if (dt <= bd) {
        bd = dt;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) {
      ++rejected_, ++unplaced_;
      return;
    }
    const int kf = b0_ + 3 * best, c = Cur();
    const Eigen::Vector4d a(x_(kf), x_(kf + 1), 0, x_(kf + 2)),
        b(x_(c), x_(c + 1), 0, x_(c + 2));
    Eigen::Vector4d rel;
    Eigen::Matrix4d Ja, Jb;
    RelativePlanarPose(a, b, &rel, &Ja, &Jb);  // rows dx, dy, dz, dyaw
    const auto& sel = kPlanarXyYaw;
    const auto& row = kIncrementDxDyDyaw;
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, x_.size());
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        H(i, kf + j) = Ja(row[i], sel[j]);
        H(i, c + j) = Jb(row[i], sel[j]);
      }
    Eigen::VectorXd y(3);
    y << lc.relative(0) - rel(0), lc.relative(1) - rel(1),
        WrapAngle(lc.relative(5) - rel(IncrementLayout::kDyaw));
    Eigen::Matrix3d R;
    const auto& idx = kPose6XyYaw;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R(i, j) = lc.covariance(idx[i], idx[j]);
    const double gate =
        o_.gate_prob > 0 ? ChiSquareQuantile(3, o_.gate_prob) : 0.0;
    const KalmanUpdateResult r =
        KalmanUpdate(y, H, Eigen::MatrixXd(R), &x_, &P_, gate);
    if (r.applied) P_ = 0.5 * (P_ + P_.transpose());
    nis_.Add(r, t_);
    for (int k = b0_ + 2; k < x_.size(); k += 3) x_(k) = WrapAngle(x_(k));
    (r.applied ? used_ : rejected_)++;
    if (r.applied) Record();
  }
  // The delayed-state EKF consumes DR and constraints only.
  void Handle(const PositionFixRecord&) {}
  void Handle(const LblRangeRecord&) {}
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}

  // Clones the current pose as a new keyframe (state augmentation): the
  // state becomes [keyframes..., clone, current] with the clone and the
  // current pose fully correlated, copied in O(n^2).
  void AddKeyframe() {
    const int n = static_cast<int>(x_.size()), c = Cur();
    x_.conservativeResize(n + 3);
    x_.tail<3>() = x_.segment<3>(c);
    P_.conservativeResize(n + 3, n + 3);
    P_.block(n, 0, 3, n) = P_.block(c, 0, 3, n);
    P_.block(0, n, n, 3) = P_.block(0, c, n, 3);
    P_.block<3, 3>(n, n) = P_.block<3, 3>(c, c);
    keyframe_t_.push_back(t_);
  }

  void Record() {
    const int c = Cur();
    AppendOrReplace(&trajectory_,
                    PlanarTrajectoryPose(
                        t_, Eigen::Vector3d(x_(c), x_(c + 1), z_), rp_(0),
                        rp_(1), x_(c + 2), P_.block(c, c, 3, 3), kPose6XyYaw));
  }

  DelayedStateOptions o_;
  Eigen::VectorXd x_;  // [gyro bias (optional), keyframe poses..., current
                       // pose], each pose [x, y, yaw]
  int b0_ = 0;         // 1 with the gyro bias state (index 0)
  double gyro_std_radps_ = 0;
  Eigen::MatrixXd P_;
  std::vector<Time> keyframe_t_;
  double z_ = 0;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  Time t_;
  std::vector<StampedPose> trajectory_;
  NisStats nis_;
  long used_ = 0, rejected_ = 0, unplaced_ = 0;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF("ekf-delayed",
                            "delayed-state EKF: keyframe poses in the state, "
                            "updated by loop-closure constraints",
                            DelayedStateBackend, [](const Manifest& m) {
                              return m.Has(StreamKind::kFls) ||
                                     m.Has(StreamKind::kScan2d) ||
                                     m.Has(StreamKind::kMultibeam);
                            });

}  // namespace auvslam
