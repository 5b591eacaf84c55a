// What one run of one backend produced: the backend's result and its
// evaluation against the dataset's ground truth. Written by the runner
// (tools/runner.h), drawn by the report (tools/report.h).
#ifndef AUVSLAM_TOOLS_RUN_OUTCOME_H_
#define AUVSLAM_TOOLS_RUN_OUTCOME_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "datasets/importers/utm.h"
#include "frontend/registration_error.h"
#include "tools/metrics.h"

namespace auvslam {

struct RunOutcome {
  BackendResult result;
  bool has_reference = false;
  TrajectoryMetrics metrics;  // unaligned (all backends start at the same pose)
  TrajectoryMetrics metrics_se2;  // after SE(2) alignment
  // The dataset's ground truth as the report draws it (it is not held
  // whole): every ReportCurveStep(records)-th pose from the first, and per
  // result.clouds entry the first pose at or after its time (else the
  // last pose).
  std::vector<GroundTruthPose> reference;
  std::vector<GroundTruthPose> reference_at_clouds;
  // Map registration error of the trajectory (datasets with multibeam).
  std::optional<RegistrationErrorResult> registration;
  // Iceberg runs (result.ice): the keel's registration with the ice-frame
  // trajectory, and the ice truth at the estimate's samples (for plots).
  std::optional<RegistrationErrorResult> keel_registration;
  std::vector<IceTruthRecord> ice_truth_at_samples;
  nlohmann::json metrics_json;
  double runtime_s = 0;
  std::string world_frame = "ned";  // the dataset's (report axes)
  // The dataset's UTM local frame (manifest metadata), if it has one: the
  // CRS of map.tif.
  std::optional<UtmLocalFrame> geodetic_origin;
  // Non-empty: the run stopped before the end of the data (the memory
  // budget), why; the result covers the data up to there.
  std::string stopped;
};

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_RUN_OUTCOME_H_
