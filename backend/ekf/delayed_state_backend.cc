// `ekf-delayed`: pose-augmented (delayed-state) EKF in the style of Roman &
// Singh (2005): the state stacks keyframe poses [x, y, yaw] cloned from the
// current pose every `keyframe_interval_s` and at every constraint's t_from
// (the frontend's anchor increments), plus the current pose; DR
// increments predict the current pose, and each loop-closure constraint
// (the same file every backend reads) updates the joint state with
// h = relative pose of the current pose in the keyframe at t_from;
// GPS/USBL position fixes update the current pose's [x, y] (use_fixes) and
// LBL ranges its distance to a beacon (use_lbl), with the range model's
// and the beacons' error states (DelayedStateRanges) in front of the
// keyframes.
// Optionally a yaw-rate (gyro) bias state in front of the poses, for a
// gyro-integrated heading, and the navigation-error states of the heading
// sensor and the DVL, the DVL's slowly varying velocity error included
// (frontend/navigation_errors.h; the model in
// backend/ekf/delayed_state_model.h): the constraints and fixes then
// estimate what they observe of them.
#include <algorithm>
#include <cmath>

#include "backend/backend.h"
#include "backend/ekf/delayed_state_model.h"
#include "backend/ekf/heading_options.h"
#include "datasets/config_binder.h"
#include "datasets/pose_layout.h"
#include "filters/kalman.h"
#include "frontend/backend_common.h"
#include "frontend/nav_filter.h"
#include "frontend/navigation_errors.h"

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
  // Chi-square gate probability of each update (a loop closure: 3 dof, a
  // fix: 2); 0: none.
  double gate_prob = 0.999;
  // GPS/USBL fixes as updates of the current pose's [x, y] with the fix's
  // own horizontal covariance (a USBL fix's depth is left to the depth
  // sensor), as posegraph's position priors (its default too).
  bool use_fixes = true;
  // LBL ranges as updates of the current pose (as posegraph's range
  // factors, its default too), the depth the depth sensor's: h = (1 + s_r)
  // |p - (b + d_k)| + c + e_k (backend/ekf/delayed_state_model.h), gated at
  // gate_prob (1 dof) and down-weighted (Huber) beyond huber_prob as
  // fused-dr's. The range scale error s_r and offset c are states with
  // these prior stds (as posegraph's keys; 0: not a state), and so, with
  // `beacons`, each beacon's survey error d_k and slowly varying range
  // error e_k (0: not modelled).
  bool use_lbl = true;
  double huber_prob = 0.95;  // 0: plain Kalman update
  double range_scale_std = 0.02;
  double range_bias_std_m = 2.0;
  BeaconErrorOptions beacons;
  // The navigation errors as states (keys as in dr; all 0: none). The
  // heading errors are those of the absolute heading sensor, so they need
  // heading: absolute; the DVL scale factor and velocity error apply with
  // either heading.
  NavigationErrorOptions errors;
  template <class B>
  void Bind(B& b) {
    BindHeadingAndGyroBias(b, &heading, &gyro_bias_std_degph, &gyro_bias_tau_s);
    errors.Bind(b);
    errors.BindDvlVelocity(b);
    b.Check(heading == "absolute" || (!(errors.heading_bias_std_deg > 0) &&
                                      !(errors.compass_deviation_std_deg > 0) &&
                                      !(errors.heading_gm_std_deg > 0)),
            "heading_bias_std_deg",
            "heading-error states (heading_bias_std_deg, "
            "compass_deviation_std_deg, heading_gm_std_deg) need heading: "
            "absolute");
    b.Field("keyframe_interval_s", &keyframe_interval_s);
    b.Check(keyframe_interval_s > 0, "keyframe_interval_s", "must be > 0");
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Field("gate_prob", &gate_prob);
    b.Field("use_fixes", &use_fixes);
    b.Field("use_lbl", &use_lbl);
    b.Field("huber_prob", &huber_prob);
    b.Check(huber_prob >= 0 && huber_prob < 1, "huber_prob",
            "must be in [0, 1)");
    b.Field("range_scale_std", &range_scale_std);
    b.Check(range_scale_std >= 0 && range_scale_std < 0.5, "range_scale_std",
            "must be in [0, 0.5)");
    b.Field("range_bias_std_m", &range_bias_std_m);
    b.Check(range_bias_std_m >= 0, "range_bias_std_m", "must be >= 0");
    beacons.Bind(b);
  }
};

class DelayedStateBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    manifest_ = &c.manifest();
    planar_ = c.manifest().world_frame == "planar";
    // The range model's states only where ranges will be used (runs
    // without LBL keep their state).
    DelayedStateRanges ranges;
    if (o_.use_lbl && c.manifest().Has(StreamKind::kLbl)) {
      ranges.num_beacons = static_cast<int>(c.manifest().beacons.size());
      ranges.scale_std = o_.range_scale_std;
      ranges.bias_std_m = o_.range_bias_std_m;
      ranges.beacons = o_.beacons;
    }
    layout_ = DelayedStateLayout::Make(
        o_.gyro_bias_std_degph * M_PI / 180 / 3600, o_.gyro_bias_tau_s,
        o_.errors, ranges);
    const int n = layout_.poses + 3;
    x_ = Eigen::VectorXd::Zero(n);
    x_.tail<3>() << c.start.position_m.x(), c.start.position_m.y(),
        c.start.rpy_rad(2);
    P_ = Eigen::MatrixXd::Zero(n, n);
    P_.topLeftCorner(layout_.poses, layout_.poses) =
        layout_.PriorVariances().asDiagonal();
    // The start heading is one reading of the heading sensor: with its
    // error states, the start yaw is psi - b(psi), correlated with them.
    if (layout_.has_heading_errors())
      ObserveAbsoluteHeading(layout_, layout_.poses, c.start.rpy_rad(2), 0.0,
                             &x_, &P_);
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
    if (fixes_used_ + fixes_rejected_ > 0) {  // runs without fixes unchanged
      result->summary.counters["fixes_used"] = fixes_used_;
      result->summary.counters["fixes_rejected"] = fixes_rejected_;
    }
    if (ranges_used_ + ranges_rejected_ > 0) {
      result->summary.counters["ranges_used"] = ranges_used_;
      result->summary.counters["ranges_rejected"] = ranges_rejected_;
    }
    result->summary.counters["state_dimension"] =
        static_cast<double>(x_.size());
    if (layout_.gyro >= 0)
      result->summary.counters["gyro_bias_final_degph"] =
          x_(layout_.gyro) * 180 / M_PI * 3600;
    ReportNavigationErrors(&result->summary.counters);
    return Status::Ok();
  }

 private:
  int Cur() const { return static_cast<int>(x_.size()) - 3; }

  // The estimated navigation errors and their stds (deg; the scale factor
  // as a fraction), final values.
  void ReportNavigationErrors(std::map<std::string, double>* counters) const {
    auto report = [&](const char* name, int i, double unit) {
      (*counters)[name] = x_(i) * unit;
      (*counters)[std::string(name) + "_std"] = std::sqrt(P_(i, i)) * unit;
    };
    static const char* kHeadingNames[] = {
        "heading_bias_deg",           "compass_deviation_sin_deg",
        "compass_deviation_cos_deg",  "compass_deviation_sin2_deg",
        "compass_deviation_cos2_deg", "heading_gm_final_deg"};
    for (size_t k = 0; k < layout_.heading_terms.size(); ++k)
      report(kHeadingNames[layout_.heading_terms[k]],
             layout_.heading + static_cast<int>(k), 180 / M_PI);
    if (layout_.scale >= 0) report("dvl_scale_error", layout_.scale, 1.0);
    if (layout_.range_scale >= 0)
      (*counters)["range_scale"] = 1 + x_(layout_.range_scale);
    if (layout_.range_bias >= 0)
      (*counters)["range_bias_m"] = x_(layout_.range_bias);
    if (layout_.beacon_position >= 0) {  // the largest, m
      double worst = 0;
      for (int k = 0; k < layout_.num_beacons; ++k)
        worst = std::max(
            worst, x_.segment<2>(layout_.beacon_position + 2 * k).norm());
      (*counters)["beacon_position_error_max_m"] = worst;
    }
    if (layout_.velocity >= 0) {  // m/s, body frame
      report("dvl_velocity_error_x_mps", layout_.velocity, 1.0);
      report("dvl_velocity_error_y_mps", layout_.velocity + 1, 1.0);
    }
  }

  void Handle(const OdometryIncrement& inc) {
    const PlanarIncrement& d = inc.increment;
    DelayedStateStep step;
    step.increment = d;
    if (o_.heading == "absolute" && inc.yaw_std_rad > 0) {
      // The heading is observed directly: its row of the transition is zero.
      step.yaw_obs_rad = inc.rpy_rad(2);
      step.yaw_std_rad = inc.yaw_std_rad;
    }
    PredictDelayedState(layout_, step, &x_, &P_);
    z_ = inc.depth_std_m > 0
             ? inc.depth_m
             : z_ + d.dz_m;  // the depth sensor's depth where there is one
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
    const Eigen::Vector3d z = lc.XyYaw();
    const Eigen::Matrix3d R = lc.XyYawCovariance();
    const double gate = ChiSquareGate(3, o_.gate_prob);
    const KalmanUpdateResult r = UpdateWithRelativePose(
        layout_, layout_.poses + 3 * best, z, R, gate, &x_, &P_);
    nis_.Add(r, t_);
    (r.applied ? used_ : rejected_)++;
    if (r.applied) Record();
  }
  // A fix's [x, y] as the current pose's (the frontend's increment ends
  // just before it), gated as a loop closure is.
  void Handle(const PositionFixRecord& f) {
    if (!o_.use_fixes) return;
    const double gate = ChiSquareGate(2, o_.gate_prob);
    const KalmanUpdateResult r = UpdateWithPositionFix(
        layout_, f.position_m.head<2>(), f.covariance_m2.topLeftCorner<2, 2>(),
        gate, &x_, &P_);
    nis_.Add(r, t_);
    (r.applied ? fixes_used_ : fixes_rejected_)++;
    if (r.applied) Record();
  }
  // A range from the current pose (the depth sensor's depth), to a beacon
  // of the manifest.
  void Handle(const LblRangeRecord& rec) {
    if (!o_.use_lbl) return;
    const Beacon* b = manifest_->FindBeacon(rec.beacon_id);
    if (!b) return;
    const int slot = static_cast<int>(b - manifest_->beacons.data());
    const double gate = ChiSquareGate(1, o_.gate_prob);
    const double huber = ChiSquareGate(1, o_.huber_prob);
    const KalmanUpdateResult r =
        UpdateWithRange(layout_, slot, b->position_m, z_, rec.range_m,
                        rec.std_m, planar_, gate, huber, &x_, &P_);
    nis_.Add(r, t_);
    (r.applied ? ranges_used_ : ranges_rejected_)++;
    if (r.applied) Record();
  }
  // Map-building evidence other than the constraints is not used.
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}

  void AddKeyframe() {
    CloneCurrentPose(&x_, &P_);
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
  // [gyro bias, navigation errors (both optional), keyframe poses...,
  // current pose], each pose [x, y, yaw].
  Eigen::VectorXd x_;
  DelayedStateLayout layout_;
  Eigen::MatrixXd P_;
  std::vector<Time> keyframe_t_;
  double z_ = 0;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  Time t_;
  std::vector<StampedPose> trajectory_;
  NisStats nis_;
  long used_ = 0, rejected_ = 0, unplaced_ = 0;
  long fixes_used_ = 0, fixes_rejected_ = 0, ranges_used_ = 0,
       ranges_rejected_ = 0;
  const Manifest* manifest_ = nullptr;
  bool planar_ = false;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF("ekf-delayed",
                            "delayed-state EKF: keyframe poses in the state, "
                            "updated by loop-closure constraints, "
                            "position fixes and LBL ranges",
                            DelayedStateBackend, [](const Manifest& m) {
                              return m.Has(StreamKind::kFls) ||
                                     m.Has(StreamKind::kScan2d) ||
                                     m.Has(StreamKind::kMultibeam);
                            });

}  // namespace auvslam
