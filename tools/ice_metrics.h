// Evaluation of a run that maps in the ice frame (`--backend iceberg`)
// against the dataset's ice truth (the `ice_truth` stream) and its own
// soundings: the ice's velocity and yaw rate against truth from the first
// revisit on, and the keel map's registration error in the ice frame
// against the same soundings placed in the earth frame (docs/METRICS.md,
// "Iceberg runs"). Also the run's two iceberg files.
#ifndef AUVSLAM_TOOLS_ICE_METRICS_H_
#define AUVSLAM_TOOLS_ICE_METRICS_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "datasets/dataset.h"
#include "datasets/status.h"
#include "frontend/registration_error.h"
#include "tools/run_outcome.h"

namespace auvslam {

// The ice truth resampled at the estimate's times.
struct IceTruthSeries {
  std::vector<IceTruthRecord> records;
  // The first time the vehicle (truth, ice frame) comes within
  // `radius_m` of where it was at least `min_gap_s` earlier; NaN: never.
  double FirstRevisit(double radius_m, double min_gap_s) const;
  // Linear between records, held outside them.
  IceTruthRecord At(Time t) const;
};
Status ReadIceTruth(const Dataset& dataset, IceTruthSeries* truth);

// Adds to `metrics` the ice keys of `out->result.ice` (CONTRACTS.md
// "Iceberg runs"; with ice truth: ice_velocity_rmse_mps,
// ice_drift_speed_mean_mps, ice_yaw_rate_rmse_degph,
// ice_yaw_rate_mean_abs_degph, ice_scored_from_s,
// ice_velocity_zero_covered_fraction, ice_frame_ate_rmse_m; with
// multibeam: keel_registration_error_m from the ice-frame trajectory and
// keel_registration_error_earth_m from the world one, out->registration),
// and fills out->keel_registration and out->ice_truth_at_samples.
Status ScoreIceEstimate(const Dataset& dataset,
                        const RegistrationErrorOptions& registration,
                        RunOutcome* out, nlohmann::json* metrics);

// ice_estimate.csv: t_s, the ice pose (x_m, y_m, yaw_rad, world), its
// velocity (u_mps, v_mps, r_radps, ice frame) and their spreads (std).
std::string IceEstimateCsv(const IceEstimate& ice);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_ICE_METRICS_H_
