// Runs many `auvslam run`s, each in its own forked process (so every run's
// peak memory is its own and a crash cannot take the batch down), up to
// `jobs` at a time, with a progress bar. Used by compare and sweep.
#ifndef AUVSLAM_TOOLS_BATCH_H_
#define AUVSLAM_TOOLS_BATCH_H_

#include <filesystem>
#include <string>
#include <vector>

#include "tools/runner.h"

namespace auvslam {

struct PlannedRun {
  RunRequest request;
  std::string out_dir;   // the run directory to write
  std::string log_path;  // the run's stderr
  std::string label;     // for progress, e.g. "rbpf-grid seed 2"
};

// Returns one exit code per run (0 ok, 1 failed, 2 bad input), in plan order.
std::vector<int> ExecuteRuns(const std::vector<PlannedRun>& runs, int jobs,
                             const std::string& progress_label);

// Runs one planned run in this process (what a child does); exit code.
int ExecuteRun(const PlannedRun& run);

// Resumable batches (compare, sweep): their staging directory survives a
// failure or an interruption (StagedOutput::BeginResumable). With `id`
// (the fingerprint of everything the runs depend on) equal to the one
// recorded in `staging`, keeps its complete runs and removes the staging
// of runs cut short and the partial outputs of runs stopped by the memory
// budget (they run again), and returns true; otherwise empties it, records `id`
// and returns false.
bool ResumeStaging(const std::filesystem::path& staging, const std::string& id);
// The runs of `runs` without metrics.json yet (a run directory appears only
// complete), `jobs` at a time; exit codes in plan order, 0 for the runs
// already complete. `resumed_out` non-empty: says on stderr how many runs
// of that output were complete.
std::vector<int> ExecuteUnfinishedRuns(const std::vector<PlannedRun>& runs,
                                       int jobs, const std::string& label,
                                       const std::string& resumed_out);
// Removes the resume record before the staging directory is committed.
void FinishResumableStaging(const std::filesystem::path& staging);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_BATCH_H_
