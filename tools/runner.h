// Runs one backend on one dataset, the same way for every backend: frontend
// -> backend -> result, then scores it against the dataset's ground truth
// and writes trajectory.tum, metrics.json (CONTRACTS.md) and the map.
//
// The run config (--config FILE): tools/run_config.h.
#ifndef AUVSLAM_TOOLS_RUNNER_H_
#define AUVSLAM_TOOLS_RUNNER_H_

#include <functional>
#include <string>

#include "datasets/status.h"
#include "tools/run_outcome.h"

namespace auvslam {

struct RunRequest {
  std::string dataset_dir;
  std::string backend;
  std::string config_path;
  bool has_seed = false;
  int64_t seed = 1;
  std::string constraints_path;
  // A recording of this run's frontend (frontend/frontend_recording.h,
  // made by compare once per dataset, by sweep once per dataset and
  // frontend options): replayed instead of dead reckoning
  // again; refused unless made from the same dataset, frontend options and
  // constraints. Empty: the run computes its own frontend.
  std::string frontend_path;
  int threads = 1;
  // > 0: the run stops when the process's resident memory exceeds this
  // (checked between frontend events) and its result is partial.
  double max_memory_mb = 0;
  // Called with the fraction of the mission time streamed (0..1) and the
  // phase; empty: no progress (compare and sweep runs).
  std::function<void(double fraction, const std::string& what)> progress;
};

// The effective run config for `req.backend` (defaults + --config) as
// YAML: seed, frontend, registration and the backend's own section.
Status DescribeRunConfig(const RunRequest& req, std::string* yaml);
Status RunBackend(const RunRequest& request, RunOutcome* outcome);
// RunBackend, then WriteRunOutputs into `out_dir`; a run stopped by the
// memory budget writes its partial outputs (metrics.json "partial": true)
// into OUT_DIR.partial instead and fails (exit 1) saying so.
Status RunToDirectory(const RunRequest& request, const std::string& out_dir,
                      RunOutcome* outcome);
// Checks a run request without running it: the config (strict keys, the
// backend's own section through its Start()) and the dataset's manifest.
Status ValidateRunRequest(const RunRequest& request);
// Writes the run's files into `out_dir` atomically (staging directory, then
// rename; an existing run directory is replaced, anything else refused).
Status WriteRunOutputs(const std::string& out_dir, const RunOutcome& outcome);
double PeakRssMb();
// The process's resident memory now, MB (0 if unknown).
double CurrentRssMb();

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_RUNNER_H_
