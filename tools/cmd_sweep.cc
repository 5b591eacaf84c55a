// auvslam sweep --plan FILE --out DIR [--emit-slurm DIR] [--jobs N]
//   (and, for the Slurm scripts: --task K, --merge)
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "tools/batch.h"
#include "tools/cli_common.h"
#include "tools/dataset_cache.h"
#include "tools/staged_output.h"
#include "tools/sweep.h"

namespace auvslam {
namespace fs = std::filesystem;

namespace {

struct SweepRequest {
  std::string plan, out, slurm_dir;
  int jobs = 0;
  int task = -1;
  bool merge = false;
  double max_memory_mb = 0;  // per run; 0: none
};

// Every planned run gets the request's memory budget.
void SetMemoryBudget(const SweepRequest& req, std::vector<PlannedRun>* runs) {
  for (PlannedRun& r : *runs) r.request.max_memory_mb = req.max_memory_mb;
}

std::string SelfPath() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("auvslam") : p.string();
}

// Everything a sweep's runs depend on (not --jobs): the program, the plan
// and the files it names.
std::string PlanFingerprint(const SweepPlan& plan) {
  uint64_t h = kFingerprintStart;
  FoldProgramFingerprint(&h);
  std::vector<std::string> files = plan.scenario_configs;
  files.push_back(plan.plan_path);
  files.push_back(plan.base_config);
  std::string bytes;
  for (const std::string& f : files)
    if (!f.empty() && ReadFileBytes(f, &bytes).ok())
      FoldFingerprint(f + '\n' + bytes, &h);
  for (const auto& d : plan.datasets) FoldFingerprint(d.dir + '\n', &h);
  return FingerprintHex(h) + "\n";
}

int RunSweep(const SweepRequest& req) {
  SweepPlan plan;
  Status s = LoadSweepPlan(req.plan, &plan);
  if (!s.ok()) return ReportStatus("sweep", s);
  std::vector<PlannedRun> runs;
  if (req.task >= 0) {  // one array task, into the shared output directory
    if (static_cast<size_t>(req.task) >= plan.tasks())
      return ReportStatus(
          "sweep",
          Status::InvalidInput("--task " + std::to_string(req.task) +
                               ": the plan has " +
                               std::to_string(plan.tasks()) + " tasks"));
    if (s = PrepareSweep(plan, req.out, &runs); !s.ok())
      return ReportStatus("sweep", s);
    std::vector<PlannedRun> task = {runs[req.task]};
    std::vector<SweepRecording> recordings;
    if (s = PlanSweepRecordings(plan, req.out, &task, &recordings); !s.ok())
      return ReportStatus("sweep", s);
    SetMemoryBudget(req, &task);
    std::cerr << "sweep task " << req.task << ": " << task[0].label << "\n";
    // The recording the submitting process made; a missing or stale one
    // is not trusted (the run then dead reckons itself).
    CheckSweepRunRecording(&task[0], &std::cerr);
    return ExecuteRun(task[0]);
  }
  if (req.merge) {
    if (s = MergeSweep(plan, req.out); !s.ok()) return ReportStatus("sweep", s);
    RemoveSweepRecordings(req.out);
    std::cout << "summary: " << fs::absolute(req.out).string()
              << "/summary.csv\nreport: " << fs::absolute(req.out).string()
              << "/report.html\n";
    return 0;
  }
  const int jobs = req.jobs > 0
                       ? req.jobs
                       : std::max(1u, std::thread::hardware_concurrency());
  // A scenario's realisations are simulated here, before any run (array
  // tasks find them in the cache, which must then be on a shared disk).
  if (s = SimulateSweepData(plan, jobs); !s.ok())
    return ReportStatus("sweep", s);
  if (!req.slurm_dir.empty()) {
    // The frontend recordings, made here before any array task starts
    // (in --out, which the tasks share).
    std::vector<SweepRecording> recordings;
    if (s = PrepareSweep(plan, req.out, &runs); !s.ok())
      return ReportStatus("sweep", s);
    if (s = PlanSweepRecordings(plan, req.out, &runs, &recordings); !s.ok())
      return ReportStatus("sweep", s);
    if (s = MakeSweepRecordings(recordings, jobs, &std::cerr); !s.ok())
      return ReportStatus("sweep", s);
    if (s = EmitSlurm(plan, req.out, req.slurm_dir, SelfPath(),
                      req.max_memory_mb);
        !s.ok())
      return ReportStatus("sweep", s);
    std::cout << plan.tasks() << " array tasks (" << plan.points()
              << " points x " << plan.backends.size() << " backends x "
              << plan.datasets.size() << " datasets x " << plan.seeds.size()
              << " seeds) and a merge job; " << recordings.size()
              << " frontend recording(s) in "
              << (fs::absolute(req.out) / "frontend").string()
              << " (the tasks replay them, the merge removes them).\n"
              << "submit: bash " << fs::absolute(req.slurm_dir).string()
              << "/submit.sh\n";
    return 0;
  }
  // Local: a staging directory, moved into place when everything worked;
  // a failure or an interruption leaves it for the same sweep to resume.
  std::unique_ptr<StagedOutput> output;
  if (s = StagedOutput::BeginResumable(req.out, "summary.json",
                                       "a sweep output", &output);
      !s.ok())
    return ReportStatus("sweep", s);
  const fs::path staging = output->staging();
  auto fail = [&](const Status& st) { return ReportStatus("sweep", st); };
  const bool resuming = ResumeStaging(staging, PlanFingerprint(plan));
  if (s = PrepareSweep(plan, staging.string(), &runs); !s.ok()) return fail(s);
  // Each dataset's frontend once per distinct frontend options, for the
  // runs still to do (a resumed sweep re-makes a stale recording).
  std::vector<SweepRecording> recordings, needed;
  if (s = PlanSweepRecordings(plan, staging.string(), &runs, &recordings);
      !s.ok())
    return fail(s);
  for (const SweepRecording& r : recordings)
    for (const PlannedRun& run : runs) {
      std::error_code ec;
      if (run.request.frontend_path == r.path &&
          !fs::exists(fs::path(run.out_dir) / "metrics.json", ec)) {
        needed.push_back(r);
        break;
      }
    }
  if (s = MakeSweepRecordings(needed, jobs, &std::cerr); !s.ok())
    return fail(s);
  SetMemoryBudget(req, &runs);
  const std::vector<int> codes =
      ExecuteUnfinishedRuns(runs, jobs, "sweep", resuming ? req.out : "");
  for (size_t k = 0; k < runs.size(); ++k)
    if (codes[k] != 0)
      return fail(Status::RunFailed("run " + runs[k].label + " failed (exit " +
                                    std::to_string(codes[k]) + ")"));
  if (s = MergeSweep(plan, staging.string()); !s.ok()) return fail(s);
  // The recordings served the runs; the output is what it was without them.
  RemoveSweepRecordings(staging.string());
  FinishResumableStaging(staging);
  if (s = output->Commit(); !s.ok()) return fail(s);
  const fs::path target = output->target();
  std::cout << "summary: " << (target / "summary.csv").string()
            << "\nreport: " << (target / "report.html").string() << "\n";
  return 0;
}

}  // namespace

RunFunction AddSweepCommand(CLI::App* sub) {
  auto req = std::make_shared<SweepRequest>();
  sub->add_option(
         "--plan", req->plan,
         "Sweep plan YAML (dataset, backends, seeds|runs, config, parameters)")
      ->required();
  sub->add_option(
         "--out", req->out,
         "Output directory: summary.csv, summary.json, report.html, points/")
      ->required();
  sub->add_option(
      "--emit-slurm", req->slurm_dir,
      "Instead of running: write DIR/array.sbatch (one task per run), "
      "DIR/merge.sbatch and "
      "DIR/submit.sh; --out is then the shared directory the tasks write to");
  sub->add_option("--jobs", req->jobs,
                  "Local runs in parallel (default: all cores)")
      ->check(CLI::Range(1, 256));
  sub->add_option("--max-memory-mb", req->max_memory_mb,
                  "Memory budget of each run, MB of resident memory (as for "
                  "run; default 0: none)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option(
         "--task", req->task,
         "Run only task K of the plan into --out (what an array task does)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag(
      "--merge", req->merge,
      "Only merge the finished runs under --out into the summary and report");
  sub->footer(
      "Plan example:\n"
      "  dataset: bathy-survey          # relative to the plan file\n"
      "  backends: [rbpf-grid]\n"
      "  seeds: [1, 2]                  # or runs: N\n"
      "  config: base.yaml              # optional run config to start from\n"
      "  parameters:\n"
      "    backends.rbpf-grid.particles: [10, 20, 40]\n"
      "Every combination of parameter values is a point; each point runs every "
      "backend over every seed. Each dataset's frontend is recorded once per "
      "distinct frontend options (locally in the staging directory, with "
      "--emit-slurm in OUT/frontend before the scripts are written) and "
      "every run replays it; the merge removes the recordings. A local sweep "
      "that fails or is interrupted "
      "keeps its runs in .OUT.partial beside OUT: the same command again "
      "resumes, rerunning only the runs that did not finish.");
  return [req]() { return RunSweep(*req); };
}

}  // namespace auvslam
