// Parameter sweeps: a plan names a dataset, backends, seeds and parameters
// with lists of values; every combination of values is a point, and every
// point runs every backend over every seed. Points run locally (forked, all
// cores) or as a Slurm job array (one task per run plus a merge job); both
// write the same run directories and merge into the same summary. The
// runs replay one frontend recording per dataset and distinct frontend
// options (PlanSweepRecordings) instead of dead reckoning each.
//
// Plan (YAML, strict; paths relative to the plan file):
//   dataset: ../data/bathy-survey   # dataset directory, or instead:
//   scenario: tag-survey            #   simulated realisations of a scenario,
//   dataset_seeds: 1-10             #   one per seed (A-B or a comma list),
//   scenario_config: nav.yaml       #   optional overlay(s): [a.yaml, b.yaml],
//   dataset_cache: cache            #   optional (default as for compare)
//   backends: [rbpf-grid]           # or one name
//   seeds: [1, 2, 3]                # or `runs: 3` for seeds 1..3
//   config: base.yaml               # optional run config the points start from
//   parameters:                     # dotted keys into the run config
//     backends.rbpf-grid.particles: [10, 20, 40]
#ifndef AUVSLAM_TOOLS_SWEEP_H_
#define AUVSLAM_TOOLS_SWEEP_H_

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "datasets/status.h"
#include "tools/batch.h"

namespace auvslam {

struct SweepPlan {
  std::string plan_path;  // absolute
  std::string dataset;    // absolute (empty with a scenario)
  // With a scenario: its overlays, the dataset seeds
  // and the cache; `datasets` then holds one directory per seed, with the
  // seed as label (runs in runs/BACKEND/dataset-D/seed-K); with a dataset,
  // the dataset alone with an empty label.
  std::string scenario, dataset_cache;
  std::vector<std::string> scenario_configs;  // overlays, absolute, in order
  std::vector<int64_t> dataset_seeds;
  struct Data {
    std::string label, dir;
  };
  std::vector<Data> datasets;
  std::vector<std::string> backends;
  std::vector<int64_t> seeds;
  std::string base_config;  // absolute, or empty
  struct Parameter {
    std::string key;                  // dotted path in the run config
    std::vector<std::string> values;  // YAML scalars as written
    int line = 0;
  };
  std::vector<Parameter> parameters;
  size_t points() const;
  size_t tasks() const {
    return points() * backends.size() * datasets.size() * seeds.size();
  }
  // The value index of each parameter at point p (first parameter slowest).
  std::vector<size_t> PointValues(size_t p) const;
};

// Reads and checks the plan. With a scenario, `datasets` names the
// realisations' cache directories; SimulateSweepData makes them.
Status LoadSweepPlan(const std::string& path, SweepPlan* plan);

// Simulates the realisations a scenario plan lacks (`jobs` at a time);
// nothing to do for a dataset plan.
Status SimulateSweepData(const SweepPlan& plan, int jobs);

// The run config of point p (the base config with the point's values).
Status PointConfigYaml(const SweepPlan& plan, size_t point, std::string* yaml);

// Writes OUT/points/pNNN/config.yaml for every point, checks each against
// every backend (strict keys), and returns the runs (task order).
Status PrepareSweep(const SweepPlan& plan, const std::string& out_dir,
                    std::vector<PlannedRun>* runs);

// The frontend recordings a sweep's runs replay instead of dead reckoning
// each (frontend/frontend_recording.h): one per dataset and distinct
// frontend options among the points (the parameters may set frontend.*),
// in DIR/frontend/KEY.csv or, for a scenario's realisations,
// DIR/frontend/dataset-D-KEY.csv (KEY: the recording's frontend
// fingerprint). A local sweep makes them in its staging directory, the
// Slurm path in the shared output directory from the submitting process,
// before any run; the merge removes them, so OUT is what it was.
struct SweepRecording {
  std::string dataset_dir;  // the dataset recorded
  std::string config_path;  // a point config with these frontend options
  std::string path;         // the recording
};

// Sets every run's frontend_path to its recording under `dir` and returns
// the recordings, each once, in the order the runs first use them.
Status PlanSweepRecordings(const SweepPlan& plan, const std::string& dir,
                           std::vector<PlannedRun>* runs,
                           std::vector<SweepRecording>* recordings);

// Makes the recordings that are missing or stale (CheckFrontendRecording:
// made from another dataset, other frontend options or start pose, or
// truncated), `jobs` at a time, and says on `log` why each stale one is
// made again; a whole and current recording is kept as it is.
Status MakeSweepRecordings(const std::vector<SweepRecording>& recordings,
                           int jobs, std::ostream* log);

// One run before it starts (a Slurm array task): keeps its frontend_path
// when that recording is whole and current, otherwise clears it (the run
// dead reckons itself, the same outputs) and says why on `log`.
void CheckSweepRunRecording(PlannedRun* run, std::ostream* log);

// Removes DIR/frontend (the recordings, once every run has finished).
void RemoveSweepRecordings(const std::string& dir);

// Reads every point's runs under OUT and writes OUT/summary.json,
// OUT/summary.csv and OUT/report.html.
Status MergeSweep(const SweepPlan& plan, const std::string& out_dir);

// Writes DIR/array.sbatch (one array task per run, each with the memory
// budget `max_memory_mb` when > 0), DIR/merge.sbatch and DIR/submit.sh
// (submits both, the merge depending on the array).
Status EmitSlurm(const SweepPlan& plan, const std::string& out_dir,
                 const std::string& slurm_dir,
                 const std::string& auvslam_binary, double max_memory_mb = 0);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_SWEEP_H_
