#include "tools/ice_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/number_format.h"
#include "datasets/se2.h"
#include "tools/metrics.h"

namespace auvslam {
namespace {
constexpr double kRadPerSToDegPerH = 180 / M_PI * 3600;
// A keel area counts as revisited when the vehicle passes within this of a
// place it left at least revisit_min_s before (m).
constexpr double kRevisitRadiusM = 20;
}  // namespace

Status ReadIceTruth(const Dataset& dataset, IceTruthSeries* truth) {
  truth->records.clear();
  Status s;
  const std::unique_ptr<DatasetReader> r =
      dataset.Read(&s, {StreamKind::kIceTruth});
  if (!r) return s;
  Event e;
  while (r->Next(&e))
    if (const auto* x = std::get_if<IceTruthRecord>(&e.record))
      truth->records.push_back(*x);
  return r->status();
}

double IceTruthSeries::FirstRevisit(double radius_m, double min_gap_s) const {
  // At most one place per second is enough at AUV speeds.
  std::vector<const IceTruthRecord*> kept;
  for (const IceTruthRecord& r : records)
    if (kept.empty() || r.t.seconds() >= kept.back()->t.seconds() + 1.0)
      kept.push_back(&r);
  for (size_t i = 0; i < kept.size(); ++i)
    for (size_t j = 0; j < i; ++j) {
      if (kept[j]->t.seconds() > kept[i]->t.seconds() - min_gap_s) break;
      const Eigen::Vector2d d =
          (kept[i]->auv_position_ice_m - kept[j]->auv_position_ice_m).head<2>();
      if (d.norm() < radius_m) return kept[i]->t.seconds();
    }
  return std::numeric_limits<double>::quiet_NaN();
}

IceTruthRecord IceTruthSeries::At(Time t) const {
  const auto it =
      std::lower_bound(records.begin(), records.end(), t,
                       [](const IceTruthRecord& a, Time x) { return a.t < x; });
  if (it == records.begin()) return records.front();
  if (it == records.end()) return records.back();
  const IceTruthRecord& a = *(it - 1);
  const IceTruthRecord& b = *it;
  const double span = (b.t - a.t).seconds();
  const double u = span > 0 ? (t - a.t).seconds() / span : 0;
  IceTruthRecord r = a;
  r.t = t;
  r.auv_position_ice_m =
      (1 - u) * a.auv_position_ice_m + u * b.auv_position_ice_m;
  r.ice_velocity = (1 - u) * a.ice_velocity + u * b.ice_velocity;
  r.ice_pose.head<2>() =
      (1 - u) * a.ice_pose.head<2>() + u * b.ice_pose.head<2>();
  r.ice_pose(2) = a.ice_pose(2) + u * WrapAngle(b.ice_pose(2) - a.ice_pose(2));
  return r;
}

namespace {

// The ice's velocity and yaw rate against truth over the samples from
// `from_s` on, and the ice-frame trajectory's horizontal error.
void ScoreAgainstIceTruth(const IceTruthSeries& truth, const IceEstimate& ice,
                          double from_s, nlohmann::json* metrics) {
  nlohmann::json& j = *metrics;
  double sv = 0, sr = 0, speed = 0, rate = 0;
  long n = 0, covered = 0;
  for (const IceEstimateSample& s : ice.samples) {
    if (s.t.seconds() < from_s) continue;
    const IceTruthRecord r = truth.At(s.t);
    sv += (s.velocity.head<2>() - r.ice_velocity.head<2>()).squaredNorm();
    const double dr = s.velocity(2) - r.ice_velocity(2);
    sr += dr * dr;
    speed += r.ice_velocity.head<2>().norm();
    rate += std::fabs(r.ice_velocity(2));
    // Zero inside the 95 % interval of both velocity components.
    covered += std::fabs(s.velocity(0)) <= 1.96 * s.velocity_std(0) &&
               std::fabs(s.velocity(1)) <= 1.96 * s.velocity_std(1);
    ++n;
  }
  j["ice_scored_from_s"] = from_s;
  if (n == 0) return;
  j["ice_velocity_rmse_mps"] = std::sqrt(sv / n);
  j["ice_drift_speed_mean_mps"] = speed / n;
  j["ice_yaw_rate_rmse_degph"] = std::sqrt(sr / n) * kRadPerSToDegPerH;
  j["ice_yaw_rate_mean_abs_degph"] = rate / n * kRadPerSToDegPerH;
  j["ice_velocity_zero_covered_fraction"] = static_cast<double>(covered) / n;
  double se = 0;
  for (const StampedPose& p : ice.trajectory_ice) {
    const IceTruthRecord r = truth.At(p.t);
    se += (p.pose.translation() - r.auv_position_ice_m).head<2>().squaredNorm();
  }
  if (!ice.trajectory_ice.empty())
    j["ice_frame_ate_rmse_m"] = std::sqrt(se / ice.trajectory_ice.size());
}

}  // namespace

Status ScoreIceEstimate(const Dataset& dataset,
                        const RegistrationErrorOptions& registration,
                        RunOutcome* out, nlohmann::json* metrics) {
  nlohmann::json& j = *metrics;
  const IceEstimate& ice = *out->result.ice;
  if (dataset.manifest().Has(StreamKind::kMultibeam)) {
    RegistrationErrorResult keel;
    if (Status s = TrajectoryRegistrationError(dataset, ice.trajectory_ice,
                                               registration, &keel);
        !s.ok())
      return s;
    if (keel.cells_with_overlap > 0)
      j["keel_registration_error_m"] = keel.mean_m;
    if (out->registration && out->registration->cells_with_overlap > 0)
      j["keel_registration_error_earth_m"] = out->registration->mean_m;
    out->keel_registration = std::move(keel);
  }
  if (!dataset.manifest().Has(StreamKind::kIceTruth) || ice.samples.empty())
    return Status::Ok();
  IceTruthSeries truth;
  if (Status s = ReadIceTruth(dataset, &truth); !s.ok()) return s;
  if (truth.records.empty()) return Status::Ok();
  double from = truth.FirstRevisit(kRevisitRadiusM, registration.revisit_min_s);
  if (std::isnan(from)) from = ice.samples.front().t.seconds();
  ScoreAgainstIceTruth(truth, ice, from, &j);
  out->ice_truth_at_samples.clear();
  for (const IceEstimateSample& s : ice.samples)
    out->ice_truth_at_samples.push_back(truth.At(s.t));
  return Status::Ok();
}

std::string IceEstimateCsv(const IceEstimate& ice) {
  std::string c =
      "t_s,ice_x_m,ice_y_m,ice_yaw_rad,ice_u_mps,ice_v_mps,ice_r_radps,"
      "ice_u_std_mps,ice_v_std_mps,ice_r_std_radps\n";
  for (const IceEstimateSample& s : ice.samples) {
    AppendDouble(s.t.seconds(), &c);
    for (const Eigen::Vector3d* v : {&s.pose, &s.velocity, &s.velocity_std})
      for (int k = 0; k < 3; ++k) {
        c += ',';
        AppendDouble((*v)(k), &c);
      }
    c += '\n';
  }
  return c;
}

}  // namespace auvslam
