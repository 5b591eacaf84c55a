// `dr`: dead reckoning, the frontend's increments chained from the start
// pose with the heading from the attitude sensor where it observes heading
// absolutely (seed 001 §3.1: heading is a directly observed state, only
// x, y drift; seed 003 eq. 9: psi = psi_I); and `fused-dr`: the same
// corrected by GPS/USBL fixes and LBL ranges in one EKF (seed 001 §4,
// "USBL/LBL fused DR").
#include <cmath>

#include "backend/backend.h"
#include "datasets/config_binder.h"
#include "frontend/pose_filter.h"

namespace auvslam {
namespace {

struct DrOptions {
  // absolute: after each increment the heading is the DR attitude's absolute
  // heading (where the log has one; odometry-only logs chain it); increments:
  // the heading is chained from the relative increments as well, so it drifts
  // like integrated gyros even with a compass (the weaker baseline).
  std::string heading = "absolute";
  template <class B> void Bind(B& b) { b.Field("heading", &heading); }
};

struct FusedDrOptions {
  std::string heading = "absolute";  // as for dr
  bool use_gps = true;
  bool use_usbl = true;
  bool use_lbl = true;
  double gate_prob = 0.999;  // chi-square gate on each fix / range (0: none)
  // Ranges beyond this chi-square probability are down-weighted (Huber)
  // before the gate applies (0: plain Kalman update).
  double huber_prob = 0.95;
  // Prior std of the acoustic range scale factor (sound-speed error),
  // estimated as a state when > 0 and ranges are used.
  double range_scale_std = 0.02;
  // Prior std of a constant range offset (transponder turn-around delay,
  // antenna offsets), m; estimated when > 0.
  double range_bias_std = 2.0;
  // Multiplies the frontend's increment covariance (1: trust it as given).
  double odometry_cov_scale = 1.0;
  template <class B> void Bind(B& b) {
    b.Field("heading", &heading);
    b.Field("odometry_cov_scale", &odometry_cov_scale);
    b.Field("range_scale_std", &range_scale_std);
    b.Field("range_bias_std", &range_bias_std);
    b.Field("huber_prob", &huber_prob);
    b.Field("use_gps", &use_gps);
    b.Field("use_usbl", &use_usbl);
    b.Field("use_lbl", &use_lbl);
    b.Field("gate_prob", &gate_prob);
  }
};

class DrBackend : public Backend {
 public:
  explicit DrBackend(bool fuse) : fuse_(fuse) {}

  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    if (!fuse_) return DescribeOptions<DrOptions>(c, yaml);
    return DescribeOptions<FusedDrOptions>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    manifest_ = c.manifest;
    planar_ = c.manifest->world_frame == "planar";
    if (fuse_) {
      if (Status s = LoadOptions(c.config, &options_); !s.ok()) return s;
      if (options_.gate_prob != 0 && (options_.gate_prob < 0.9 || options_.gate_prob >= 1))
        return Status::InvalidInput(c.config.Where("gate_prob") + "must be 0 or in [0.9, 1)");
      absolute_heading_ = options_.heading == "absolute";
      if (Status s = CheckHeadingOption(c.config, options_.heading); !s.ok()) return s;
    } else {
      DrOptions o;
      if (Status s = LoadOptions(c.config, &o); !s.ok()) return s;
      if (Status s = CheckHeadingOption(c.config, o.heading); !s.ok()) return s;
      absolute_heading_ = o.heading == "absolute";
    }
    Eigen::Matrix4d P0 = Eigen::Matrix4d::Zero();
    const bool scale = fuse_ && options_.use_lbl && c.manifest->Has(StreamKind::kLbl);
    filter_.Initialize(c.start.t, Eigen::Vector4d(c.start.position_m.x(), c.start.position_m.y(),
                                                  c.start.position_m.z(), c.start.rpy_rad(2)),
                       P0, scale ? options_.range_scale_std : 0.0, scale ? options_.range_bias_std : 0.0);
    rp_ = c.start.rpy_rad.head<2>();
    Record(c.start.t);
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    result->trajectory = std::move(trajectory_);
    nis_.Report(&result->summary.counters);
    result->summary.counters["fixes_used"] = fixes_used_;
    result->summary.counters["fixes_rejected"] = fixes_rejected_;
    result->summary.counters["ranges_used"] = ranges_used_;
    result->summary.counters["ranges_rejected"] = ranges_rejected_;
    if (fuse_ && ranges_used_ > 0) {
      result->summary.counters["range_scale"] = filter_.range_scale();
      result->summary.counters["range_bias_m"] = filter_.range_bias();
    }
    return Status::Ok();
  }

 private:
  void Handle(const OdometryIncrement& inc) {
    PlanarIncrement scaled = inc.increment;
    if (fuse_) scaled.covariance *= options_.odometry_cov_scale;
    filter_.Predict(scaled);
    ApplyObservedStates(inc, absolute_heading_, &filter_);
    rp_ = inc.rpy_rad.head<2>();
    Record(inc.increment.t_to);
  }
  void Handle(const PositionFixRecord& f) {
    if (!fuse_) return;  // dr ignores fixes
    const bool gps = f.source == PositionFixRecord::Source::kGps;
    if ((gps && !options_.use_gps) || (!gps && !options_.use_usbl)) return;
    const double gate = options_.gate_prob > 0 ? ChiSquareQuantile(gps ? 2 : 3, options_.gate_prob) : 0.0;
    const auto r = filter_.UpdateFix(f, gate);
    nis_.Add(r);
    (r.applied ? fixes_used_ : fixes_rejected_)++;
    if (r.applied) Record(f.t);
  }
  void Handle(const LblRangeRecord& rec) {
    if (!fuse_ || !options_.use_lbl) return;
    const Beacon* b = manifest_->FindBeacon(rec.beacon_id);
    if (!b) return;
    const double gate = options_.gate_prob > 0 ? ChiSquareQuantile(1, options_.gate_prob) : 0.0;
    const double huber = options_.huber_prob > 0 ? ChiSquareQuantile(1, options_.huber_prob) : 0.0;
    const auto r = filter_.UpdateRange(rec, b->position_m, planar_, gate, huber);
    nis_.Add(r);
    (r.applied ? ranges_used_ : ranges_rejected_)++;
    if (r.applied) Record(rec.t);
  }
  // Dead reckoning ignores all map-building evidence.
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}
  void Handle(const LoopConstraint&) {}

  void Record(Time t) { AppendOrReplace(&trajectory_, PlanarTrajectoryPose(t, filter_, rp_)); }

  bool fuse_;
  bool absolute_heading_ = true;
  bool planar_ = false;
  const Manifest* manifest_ = nullptr;
  FusedDrOptions options_;
  PlanarPoseEkf filter_;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  std::vector<TrajectoryPose> trajectory_;
  NisStats nis_;
  long fixes_used_ = 0, fixes_rejected_ = 0, ranges_used_ = 0, ranges_rejected_ = 0;
};

class PlainDr : public DrBackend {
 public:
  PlainDr() : DrBackend(false) {}
};
class FusedDr : public DrBackend {
 public:
  FusedDr() : DrBackend(true) {}
};

}  // namespace

AUVSLAM_REGISTER_BACKEND("dr", "dead reckoning: the frontend's DVL/attitude/depth EKF (or odometry) alone", PlainDr);
AUVSLAM_REGISTER_BACKEND_IF("fused-dr", "dead reckoning fused with GPS/USBL fixes and LBL ranges (one EKF)", FusedDr,
                            [](const Manifest& m) {
                              return m.Has(StreamKind::kGps) || m.Has(StreamKind::kUsbl) || m.Has(StreamKind::kLbl);
                            });

}  // namespace auvslam
