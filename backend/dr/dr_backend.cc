// `dr`: dead reckoning, the frontend's increments chained from the start
// pose with the heading from the attitude sensor where it observes heading
// absolutely (Barkby et al. 2012 §3.1: heading is a directly observed state,
// only x, y drift; Mu et al. 2022 eq. 9: psi = psi_I); and `fused-dr`: the same
// corrected by GPS/USBL fixes and LBL ranges in one EKF (Barkby et al. 2012 §4,
// "USBL/LBL fused DR"), run as a bank of such filters over noise levels
// that identifies the odometry and measurement noise from the innovations.
#include <algorithm>
#include <cmath>
#include <vector>

#include "backend/backend.h"
#include "datasets/config_binder.h"
#include "frontend/backend_common.h"
#include "frontend/navigation_errors.h"
#include "frontend/pose_filter.h"

namespace auvslam {
namespace {

struct DrOptions {
  // absolute: after each increment the heading is the DR attitude's absolute
  // heading (where the log has one; odometry-only logs chain it); increments:
  // the heading is chained from the relative increments as well, so it drifts
  // like integrated gyros even with a compass (the weaker baseline).
  std::string heading = "absolute";
  NavigationErrorOptions errors;
  template <class B>
  void Bind(B& b) {
    b.OneOf("heading", &heading, {"absolute", "increments"});
    errors.Bind(b);
    errors.BindDvlVelocity(b);
  }
};

// The powers of 4 in [lo, hi] (one model axis of the fused-DR bank).
std::vector<double> PowersOfFour(double lo, double hi) {
  std::vector<double> out;
  for (int k = static_cast<int>(std::ceil(std::log(lo) / std::log(4.0) - 1e-9));
       std::pow(4.0, k) <= hi * (1 + 1e-9); ++k)
    out.push_back(std::pow(4.0, k));
  return out;
}

// Checks one model axis [key_min, key_max] of the bank: ordered, at most
// 16 powers of 4 wide, and holding at least one.
template <class B>
void CheckPowersOfFour(B& b, const std::string& key, double lo, double hi) {
  const std::string max_key = key + "_max", min_key = key + "_min";
  const bool ordered = lo > 0 && hi >= lo && hi <= lo * std::pow(4.0, 15);
  b.Check(
      ordered, max_key.c_str(),
      "needs 0 < " + min_key + " <= " + max_key + " <= " + min_key + " x 4^15");
  b.Check(!ordered || !PowersOfFour(lo, hi).empty(), min_key.c_str(),
          "no power of 4 lies in [" + min_key + ", " + max_key + "]");
}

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
  // The LBL beacons' own errors as states, one set per beacon of the
  // manifest (PlanarPoseEkf::AddBeaconErrors; 0: not modelled).
  BeaconErrorOptions beacons;
  // Multiplies the frontend's increment covariance (1: trust it as given).
  double odometry_cov_scale = 1.0;
  // Noise identification by multiple-model adaptive estimation (Magill
  // 1965; each model weighted by its prediction-error likelihood, Mehra
  // 1970). A bank of filters, one per pair (a, b) of powers of 4: a
  // multiplies the increment covariance (on top of odometry_cov_scale), b
  // the fixes' and ranges' stated covariance. Each model's log weight is a
  // prior that favours the stated noise (log4 a, log4 b ~ N(0,
  // adapt_prior_std^2)) plus the log-likelihood of its own innovations
  // (Huber's beyond huber_prob). The output is the leading model's
  // estimate: the stated noise until the measurements say otherwise (one
  // GPS fix at the start changes nothing); another model takes the lead
  // when its weight beats the leader's by adapt_switch_bayes_factor. Causal:
  // the weights use past measurements only. Real logs state placeholder noise:
  // GOATS's converter gives 0.02 m per odometry step whatever the motion.
  // false: one filter with the stated noise.
  bool adapt_noise = true;
  double adapt_odometry_min = 0.25;  // range of a
  double adapt_odometry_max = 4096;
  double adapt_measurement_min = 0.25;  // range of b
  double adapt_measurement_max = 64;
  double adapt_prior_std =
      0.5;  // in powers of 4: 0.5 = a factor 2 in std at one sigma
  // The Bayes factor over the leader a model needs to take the lead (10:
  // Jeffreys' "strong" evidence), so that near-ties do not flip the output.
  double adapt_switch_bayes_factor = 10;
  NavigationErrorOptions errors;
  template <class B>
  void Bind(B& b) {
    b.OneOf("heading", &heading, {"absolute", "increments"});
    errors.Bind(b);
    errors.BindDvlVelocity(b);
    b.Field("odometry_cov_scale", &odometry_cov_scale);
    b.Field("adapt_noise", &adapt_noise);
    b.Field("adapt_odometry_min", &adapt_odometry_min);
    b.Field("adapt_odometry_max", &adapt_odometry_max);
    b.Field("adapt_measurement_min", &adapt_measurement_min);
    b.Field("adapt_measurement_max", &adapt_measurement_max);
    b.Field("adapt_prior_std", &adapt_prior_std);
    b.Field("adapt_switch_bayes_factor", &adapt_switch_bayes_factor);
    b.Field("range_scale_std", &range_scale_std);
    b.Field("range_bias_std", &range_bias_std);
    beacons.Bind(b);
    b.Field("huber_prob", &huber_prob);
    b.Field("use_gps", &use_gps);
    b.Field("use_usbl", &use_usbl);
    b.Field("use_lbl", &use_lbl);
    b.Field("gate_prob", &gate_prob);
    b.Check(gate_prob == 0 || (gate_prob >= 0.9 && gate_prob < 1), "gate_prob",
            "must be 0 or in [0.9, 1)");
    b.Check(odometry_cov_scale > 0, "odometry_cov_scale", "must be > 0");
    if (!adapt_noise) return;
    b.Check(adapt_prior_std > 0, "adapt_prior_std",
            "must be > 0 (powers of 4)");
    b.Check(adapt_switch_bayes_factor >= 1, "adapt_switch_bayes_factor",
            "must be >= 1");
    CheckPowersOfFour(b, "adapt_odometry", adapt_odometry_min,
                      adapt_odometry_max);
    CheckPowersOfFour(b, "adapt_measurement", adapt_measurement_min,
                      adapt_measurement_max);
  }
};

// The start of both: the start pose [x, y, z, yaw], known exactly.
void StartDeadReckoning(const StartPose& start, double range_scale_std,
                        double range_bias_std, PlanarPoseEkf* filter) {
  filter->Initialize(start.t, start.Planar(), Eigen::Matrix4d::Zero(),
                     range_scale_std, range_bias_std);
}

// The fix and range counters both report (zero for dr, which uses none),
// so that dr and fused-dr runs carry the same columns.
void ReportFixCounters(long fixes_used, long fixes_rejected, long ranges_used,
                       long ranges_rejected, BackendSummary* summary) {
  summary->counters["fixes_used"] = fixes_used;
  summary->counters["fixes_rejected"] = fixes_rejected;
  summary->counters["ranges_used"] = ranges_used;
  summary->counters["ranges_rejected"] = ranges_rejected;
}

// `dr`: the frontend's increments chained from the start pose.
class DrBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<DrOptions>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    DrOptions o;
    if (Status s = LoadOptions(c.config, &o); !s.ok()) return s;
    absolute_heading_ = o.heading == "absolute";
    StartDeadReckoning(c.start, 0.0, 0.0, &filter_);
    o.errors.AddTo(&filter_);
    rp_ = c.start.rpy_rad.head<2>();
    Record(c.start.t);
    return Status::Ok();
  }
  // Dead reckoning ignores fixes, ranges and all map-building evidence.
  void Process(const FrontendEvent& e) override {
    const auto* inc = std::get_if<OdometryIncrement>(&e);
    if (!inc) return;
    filter_.Predict(inc->increment);
    ApplyObservedStates(*inc, absolute_heading_, &filter_);
    rp_ = inc->rpy_rad.head<2>();
    Record(inc->increment.t_to);
  }
  Status Finish(BackendResult* result) override {
    result->trajectory = std::move(trajectory_);
    ReportFixCounters(0, 0, 0, 0, &result->summary);
    return Status::Ok();
  }

 private:
  void Record(Time t) {
    AppendOrReplace(&trajectory_, PlanarTrajectoryPose(t, filter_, rp_));
  }

  bool absolute_heading_ = true;
  PlanarPoseEkf filter_;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  std::vector<StampedPose> trajectory_;
};

// `fused-dr`: a bank of DR filters corrected by fixes and ranges, one per
// noise model (see FusedDrOptions::adapt_noise); the output is the leading
// model's estimate.
class FusedDrBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<FusedDrOptions>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    manifest_ = &c.manifest();
    planar_ = c.manifest().world_frame == "planar";
    if (Status s = LoadOptions(c.config, &options_); !s.ok()) return s;
    absolute_heading_ = options_.heading == "absolute";
    std::vector<double> odometry, measurement;
    NoiseModels(&odometry, &measurement);
    const bool scale = options_.use_lbl && c.manifest().Has(StreamKind::kLbl);
    bank_.clear();
    for (double a : odometry)
      for (double b : measurement) {
        Model m;
        m.odometry_cov_scale = a;
        m.measurement_cov_scale = b;
        const double ea = std::log(a / options_.odometry_cov_scale) /
                          std::log(4.0),
                     eb = std::log(b) / std::log(4.0);
        m.log_weight = -0.5 * (ea * ea + eb * eb) /
                       (options_.adapt_prior_std * options_.adapt_prior_std);
        StartDeadReckoning(c.start, scale ? options_.range_scale_std : 0.0,
                           scale ? options_.range_bias_std : 0.0, &m.filter);
        options_.errors.AddTo(&m.filter);
        if (scale)
          m.filter.AddBeaconErrors(
              static_cast<int>(c.manifest().beacons.size()),
              options_.beacons.beacon_position_std_m,
              options_.beacons.beacon_range_gm_std_m,
              options_.beacons.beacon_range_gm_tau_s);
        bank_.push_back(std::move(m));
      }
    leader_ = BestModel();
    switch_margin_ = std::log(options_.adapt_switch_bayes_factor);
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
    result->nis_over_time = nis_.series;
    ReportFixCounters(fixes_used_, fixes_rejected_, ranges_used_,
                      ranges_rejected_, &result->summary);
    const Model& lead = bank_[leader_];
    if (ranges_used_ > 0) {
      result->summary.counters["range_scale"] = lead.filter.range_scale();
      result->summary.counters["range_bias_m"] = lead.filter.range_bias();
      // The largest estimated beacon survey error, m (with the states).
      double worst = 0;
      for (int k = 0; k < lead.filter.num_beacon_slots(); ++k)
        worst = std::max(worst, lead.filter.beacon_position_error(k).norm());
      if (options_.beacons.beacon_position_std_m > 0)
        result->summary.counters["beacon_position_error_max_m"] = worst;
    }
    if (bank_.size() > 1) {
      // The leading model's multipliers: the noise levels the data support.
      result->summary.counters["noise_models"] =
          static_cast<double>(bank_.size());
      result->summary.counters["odometry_cov_scale_estimate"] =
          lead.odometry_cov_scale;
      result->summary.counters["measurement_cov_scale_estimate"] =
          lead.measurement_cov_scale;
      result->summary.counters["noise_leader_changes"] =
          static_cast<double>(leader_changes_);
    }
    return Status::Ok();
  }

 private:
  struct Model {
    double odometry_cov_scale =
        1;  // multiplier of the frontend's increment covariance
    double measurement_cov_scale =
        1;  // multiplier of the fixes' and ranges' stated covariance
    PlanarPoseEkf filter;
    double log_weight = 0;  // log posterior weight, up to a common constant
  };

  // The bank's axes: the increment covariance multipliers a and the
  // measurement covariance multipliers b (one model each with
  // adapt_noise: false).
  // The bank's axes: the increment covariance multipliers (times
  // odometry_cov_scale) and the measurement ones; one model each without
  // adapt_noise.
  void NoiseModels(std::vector<double>* odometry,
                   std::vector<double>* measurement) const {
    *odometry = {options_.odometry_cov_scale};
    *measurement = {1.0};
    if (!options_.adapt_noise) return;
    *odometry =
        PowersOfFour(options_.adapt_odometry_min, options_.adapt_odometry_max);
    *measurement = PowersOfFour(options_.adapt_measurement_min,
                                options_.adapt_measurement_max);
    for (double& a : *odometry) a *= options_.odometry_cov_scale;
  }

  void Handle(const OdometryIncrement& inc) {
    for (Model& m : bank_) {
      PlanarIncrement scaled = inc.increment;
      scaled.covariance *= m.odometry_cov_scale;
      m.filter.Predict(scaled);
      ApplyObservedStates(inc, absolute_heading_, &m.filter);
    }
    rp_ = inc.rpy_rad.head<2>();
    Record(inc.increment.t_to);
  }
  void Handle(const PositionFixRecord& f) {
    const bool gps = f.source == PositionFixRecord::Source::kGps;
    if ((gps && !options_.use_gps) || (!gps && !options_.use_usbl)) return;
    const double gate = ChiSquareGate(gps ? 2 : 3, options_.gate_prob);
    Update(
        [&](Model& m) {
          PositionFixRecord g = f;
          g.covariance_m2 *= m.measurement_cov_scale;
          return m.filter.UpdateFix(g, gate);
        },
        &fixes_used_, &fixes_rejected_, f.t);
  }
  void Handle(const LblRangeRecord& rec) {
    if (!options_.use_lbl) return;
    const Beacon* b = manifest_->FindBeacon(rec.beacon_id);
    if (!b) return;
    const int slot = static_cast<int>(b - manifest_->beacons.data());
    const double gate = ChiSquareGate(1, options_.gate_prob);
    const double huber = ChiSquareGate(1, options_.huber_prob);
    Update(
        [&](Model& m) {
          LblRangeRecord r = rec;
          r.std_m *= std::sqrt(m.measurement_cov_scale);
          return m.filter.UpdateRange(r, b->position_m, planar_, gate, huber,
                                      slot);
        },
        &ranges_used_, &ranges_rejected_, rec.t);
  }
  // One measurement into every model of the bank; each model's weight
  // takes its innovation's likelihood. NIS and the counts are the leading
  // model's (the leader before the update).
  template <class F>
  void Update(F&& update, long* used, long* rejected, Time t) {
    const size_t lead = leader_;
    bool applied = false;
    for (size_t k = 0; k < bank_.size(); ++k) {
      const KalmanUpdateResult r = update(bank_[k]);
      bank_[k].log_weight += r.log_likelihood;
      if (k == lead) {
        nis_.Add(r, t);
        (r.applied ? *used : *rejected)++;
        applied = r.applied;
      }
    }
    double top = bank_[0].log_weight;
    for (const Model& m : bank_) top = std::max(top, m.log_weight);
    for (Model& m : bank_) m.log_weight -= top;
    // The leader changes only when another model's weight beats it by the
    // margin (a Bayes factor), so near-ties do not flip the output.
    const size_t best = BestModel();
    const bool change =
        best != lead &&
        bank_[best].log_weight > bank_[lead].log_weight + switch_margin_;
    if (change) {
      leader_ = best;
      ++leader_changes_;
    }
    if (applied || change) Record(t);
  }
  // Dead reckoning ignores all map-building evidence.
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}
  void Handle(const LoopConstraint&) {}

  size_t BestModel() const {
    size_t best = 0;
    for (size_t k = 1; k < bank_.size(); ++k)
      if (bank_[k].log_weight > bank_[best].log_weight) best = k;
    return best;
  }
  // The leading model's pose: its estimate and its own covariance.
  void Record(Time t) {
    AppendOrReplace(&trajectory_,
                    PlanarTrajectoryPose(t, bank_[leader_].filter, rp_));
  }

  bool absolute_heading_ = true;
  bool planar_ = false;
  const Manifest* manifest_ = nullptr;
  FusedDrOptions options_;
  std::vector<Model> bank_;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  std::vector<StampedPose> trajectory_;
  NisStats nis_;
  size_t leader_ = 0;         // the model whose estimate is the output
  double switch_margin_ = 0;  // log Bayes factor a model needs to take the lead
  long leader_changes_ = 0;   // times the bank's leading model changed
  long fixes_used_ = 0, fixes_rejected_ = 0, ranges_used_ = 0,
       ranges_rejected_ = 0;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND(
    "dr",
    "dead reckoning: the frontend's DVL/attitude/depth EKF (or odometry) alone",
    DrBackend);
AUVSLAM_REGISTER_BACKEND_IF(
    "fused-dr",
    "dead reckoning fused with GPS/USBL fixes and LBL ranges (one EKF)",
    FusedDrBackend, [](const Manifest& m) {
      return m.Has(StreamKind::kGps) || m.Has(StreamKind::kUsbl) ||
             m.Has(StreamKind::kLbl);
    });

}  // namespace auvslam
