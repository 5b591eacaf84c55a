// The `auvslam` program as a user runs it: exit codes, messages, --help, and
// the bad-input table of tests/data/bad/ (one case per rule of format v1).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "tests/cli_runner.h"
#include "tools/batch.h"
#include "tools/sweep.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

using RunResult = CliRun;
RunResult RunCli(const std::string& args) { return RunAuvslam(args); }

std::string Src(const std::string& rel) {
  return std::string(AUVSLAM_SOURCE_DIR) + "/" + rel;
}

TEST(Cli, Version) {
  const RunResult r = RunCli("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out.rfind("auvslam ", 0), 0u) << r.out;
  // X.Y.Z
  int x, y, z;
  EXPECT_EQ(std::sscanf(r.out.c_str(), "auvslam %d.%d.%d", &x, &y, &z), 3);
}

TEST(Cli, UsageErrorsExitWithTwo) {
  EXPECT_EQ(RunCli("").code, 2);
  EXPECT_EQ(RunCli("no-such-command").code, 2);
  EXPECT_EQ(RunCli("validate").code, 2);  // DIR is required
  EXPECT_EQ(RunCli("validate a b").code, 2);
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* sub : {"validate", "simulate", "run", "eval", "import",
                          "posegraph", "constraints", "compare", "sweep"}) {
    const RunResult r = RunCli(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << r.out;
  }
  const RunResult top = RunCli("--help");
  EXPECT_EQ(top.code, 0);
  EXPECT_NE(top.out.find("validate"), std::string::npos);
}

TEST(Cli, ValidateAcceptsTheSample) {
  const RunResult r = RunCli("validate " + Src("datasets/samples/mini-survey"));
  EXPECT_EQ(r.code, 0) << r.out;
  // One line per stream, plus the final line.
  for (const char* stream :
       {"groundtruth", "attitude", "depth", "dvl", "odometry2d", "gps", "usbl",
        "lbl", "landmarks", "multibeam", "fls", "scan2d"}) {
    EXPECT_NE(r.out.find(std::string(stream) + " ("), std::string::npos)
        << stream << "\n"
        << r.out;
  }
  EXPECT_NE(r.out.find("valid auvslam dataset"), std::string::npos);
}

TEST(Cli, ValidateAcceptsTheGoodBaseOfTheBadTable) {
  const RunResult r = RunCli("validate " + Src("tests/data/bad/good"));
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(Cli, SimulateWritesAValidDatasetAndRejectsBadInput) {
  const fs::path out = fs::temp_directory_path() /
                       ("auvslam_cli_sim_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string cfg = out.string() + ".yaml";
  std::ofstream(cfg) << "duration_s: 10\n";
  RunResult r = RunCli("simulate --scenario harbor-fls --seed 2 --config " +
                       cfg + " --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(RunCli("validate " + out.string()).code, 0);
  // Bad scenario, bad config key: exit 2, nothing written.
  const fs::path never = out.string() + "_never";
  EXPECT_EQ(RunCli("simulate --scenario moon --out " + never.string()).code, 2);
  std::ofstream(cfg) << "duration_s: 10\nsped_mps: 2\n";
  r = RunCli("simulate --scenario harbor-fls --config " + cfg + " --out " +
             never.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find(cfg + ":2: field 'sped_mps': unknown key"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(never));
  // A bad terrain file names its line.
  r = RunCli("simulate --scenario bathy-survey --terrain " +
             Src("tests/data/terrain/bad.csv") + " --out " + never.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("bad.csv:2:"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(never));
  fs::remove_all(out);
  fs::remove(cfg);
}

// Progress on stderr: without a terminal only the final line, with --quiet
// none; stdout (the run's metrics JSON, the import summary) unchanged.
TEST(Cli, ProgressIsOneFinalLineWithoutATerminalAndNoneWithQuiet) {
  const fs::path dir =
      fs::temp_directory_path() / ("auvslam_quiet_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string run = "run --dataset " +
                          Src("datasets/samples/mini-survey") +
                          " --backend dr --out " + (dir / "dr").string();
  RunResult r = RunCli(run);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("run dr: 100% done ("), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("streaming"), std::string::npos) << r.out;
  r = RunCli(run + " --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("run dr:"), std::string::npos) << r.out;
  EXPECT_NO_THROW(nlohmann::json::parse(r.out)) << r.out;
  const std::string log = (dir / "same-time.log").string();
  {
    std::ofstream out(log);
    for (int k = 0; k < 20; ++k)
      out << "FLASER 2 1.0 2.0 " << k << " 0 0 " << k << " 0 0 7 host 7\n";
  }
  const std::string import = "import --format carmen --in " + log +
                             " --time-base index:5 --out " +
                             (dir / "imported").string();
  r = RunCli(import);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("import carmen: 100% FLASER scans ("), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("synthetic clock (--time-base index:5)"),
            std::string::npos)
      << r.out;
  r = RunCli(import + " --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("import carmen:"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

TEST(Cli, ValidateMissingDirectory) {
  const RunResult r = RunCli("validate /nonexistent/dataset");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("/nonexistent/dataset/dataset.yaml"), std::string::npos)
      << r.out;
}

struct BadCase {
  std::string name, file, where, field;
};

std::vector<BadCase> LoadCases() {
  std::ifstream in(Src("tests/data/bad/cases.tsv"));
  std::vector<BadCase> cases;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, '\t')) f.push_back(item);
    while (f.size() < 4) f.push_back("");
    cases.push_back({f[0], f[1], f[2], f[3]});
  }
  return cases;
}

TEST(Cli, ValidateRejectsEveryBadCaseNamingFileLineAndField) {
  const std::vector<BadCase> cases = LoadCases();
  ASSERT_GE(cases.size(), 15u);
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string dir = Src("tests/data/bad/" + c.name);
    // Library.
    std::vector<StreamSummary> sums;
    const Status s = ValidateDataset(dir, &sums);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.ExitCode(), 2);
    const std::string loc = c.where.rfind("record", 0) == 0
                                ? c.file + ": " + c.where + ":"
                                : c.file + ":" + c.where + ":";
    EXPECT_NE(s.message().find(loc), std::string::npos)
        << "want '" << loc << "' in: " << s.message();
    if (!c.field.empty()) {
      EXPECT_NE(s.message().find("field '" + c.field + "'"), std::string::npos)
          << s.message();
    }
    // Program: exit code 2 and the same message on stderr.
    const RunResult r = RunCli("validate " + dir);
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(s.message()), std::string::npos) << r.out;
  }
}

TEST(SampleDataset, CommittedSampleEqualsItsGenerator) {
  const fs::path out = fs::temp_directory_path() /
                       ("auvslam_sample_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string cmd =
      std::string(AUVSLAM_BINARY_DIR) + "/auvslam_make_sample " + out.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const fs::path committed = Src("datasets/samples/mini-survey");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(committed)) {
    std::ifstream a(entry.path(), std::ios::binary),
        b(out / entry.path().filename(), std::ios::binary);
    ASSERT_TRUE(b) << entry.path().filename();
    std::stringstream sa, sb;
    sa << a.rdbuf();
    sb << b.rdbuf();
    EXPECT_TRUE(sa.str() == sb.str())
        << entry.path().filename() << " differs from the generator";
    ++files;
  }
  EXPECT_EQ(files, 13);
  fs::remove_all(out);
}

// A bad sweep plan is refused before anything runs, naming file, line and
// field; nothing is written.
// Monte Carlo over data: one realisation per dataset seed, runs in
// runs/BACKEND/dataset-D/seed-K, summary statistics paired on realisations,
// the overlay and the run config told apart, bad input refused with nothing
// written.
TEST(Cli, CompareOverDatasetSeeds) {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_cli_mc_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string overlay = (dir / "short.yaml").string();
  std::ofstream(overlay) << "mission: {duration_s: 60}\nterrain: {cell_m: 2}\n"
                            "sensors: {multibeam: {enabled: false}}\n";
  const std::string run = (dir / "run.yaml").string();
  std::ofstream(run) << "seed: 5\n";
  const std::string common = " --dataset-cache " + (dir / "cache").string() +
                             " --config " + overlay + " --config " + run;
  const fs::path out = dir / "mc";
  RunResult r =
      RunCli("compare --scenario bathy-survey --dataset-seeds 2-4" + common +
             " --backends dr,fused-dr --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* b : {"dr", "fused-dr"})
    for (int d = 2; d <= 4; ++d)
      EXPECT_TRUE(fs::exists(out / "runs" / b /
                             ("dataset-" + std::to_string(d)) / "seed-5" /
                             "metrics.json"))
          << b << " " << d;
  std::ifstream in(out / "summary.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string summary = ss.str();
  for (const char* key :
       {"\"median\"", "\"ci95\"", "\"paired\"", "\"wilcoxon_p\"",
        "\"win_fraction\"", "\"median_difference\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  EXPECT_NE(r.out.find("3 realisations"), std::string::npos) << r.out;
  // A single realisation is a scenario comparison too (with multibeam:
  // its constraints go to constraints/dataset-3.csv).
  std::ofstream(dir / "mb.yaml") << "mission: {duration_s: 60}\n";
  r = RunCli("compare --scenario bathy-survey --dataset-seeds 3 --config " +
             (dir / "mb.yaml").string() + " --config " + run +
             " --dataset-cache " + (dir / "cache").string() +
             " --backends dr --out " + (dir / "one").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(dir / "one" / "runs" / "dr" / "dataset-3" / "seed-5" /
                         "metrics.json"));
  // Bad input: nothing written, exit 2, the option named.
  const fs::path bad = dir / "bad";
  for (const std::string& args :
       {"--scenario bathy-survey --dataset-seeds 4-2" + common,
        "--scenario bathy-survey" + common,
        "--dataset " + out.string() + " --dataset-seeds 1-3",
        "--scenario bathy-survey --dataset-seeds 1 --config " + run +
            " --config " + run}) {
    r = RunCli("compare " + args + " --out " + bad.string());
    EXPECT_EQ(r.code, 2) << args << ": " << r.out;
    EXPECT_FALSE(fs::exists(bad)) << args;
  }
  // Overlays apply in order, as for simulate: the second one's keys win.
  const std::string later = (dir / "later.yaml").string();
  std::ofstream(later) << "mission: {duration_s: 40}\n";
  r = RunCli("simulate --scenario bathy-survey --config " + overlay +
             " --config " + later + " --print-config");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("duration_s: 40"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cell_m: 2"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

// Starts `auvslam ARGS` in its own process group, waits until `partial`
// holds `runs` complete runs (metrics.json files) and kills the group with
// SIGTERM, as Ctrl-C or a batch scheduler would. False if it never got
// there.
bool InterruptAfterRuns(const std::string& args, const fs::path& partial,
                        int runs) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    const std::string cmd = "exec " + std::string(AUVSLAM_BINARY_DIR) +
                            "/auvslam " + args + " > /dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), nullptr);
    _exit(127);
  }
  if (pid < 0) return false;
  auto complete = [&] {
    int n = 0;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(partial, ec);
         it != fs::recursive_directory_iterator(); it.increment(ec))
      n += it->path().filename() == "metrics.json";
    return n;
  };
  for (int i = 0; i < 600 && complete() < runs; ++i) usleep(100000);
  const bool reached = complete() >= runs;
  kill(-pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  return reached;
}

// A JSON value less wall times and memory (keys ending _s or _mb, at any
// depth).
nlohmann::json WithoutTimes(const nlohmann::json& j) {
  if (j.is_array()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& v : j) a.push_back(WithoutTimes(v));
    return a;
  }
  if (!j.is_object()) return j;
  nlohmann::json kept = nlohmann::json::object();
  for (const auto& [k, v] : j.items())
    if (!(k.size() > 3 && (k.compare(k.size() - 2, 2, "_s") == 0 ||
                           k.compare(k.size() - 3, 3, "_mb") == 0)))
      kept[k] = WithoutTimes(v);
  return kept;
}

std::string SummaryWithoutTimes(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return WithoutTimes(nlohmann::json::parse(in)).dump();
}

// A compare or a sweep killed mid-way writes nothing under OUT; the same
// command again resumes from .OUT.partial, reruns only the unfinished runs
// and ends with the summary of an uninterrupted one (less wall times and
// memory); another output directory starts afresh.
TEST(Cli, CompareAndSweepResumeAfterAnInterruption) {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_cli_resume_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string sample = Src("datasets/samples/mini-survey");
  std::ofstream(dir / "plan.yaml")
      << "dataset: " << sample
      << "\nbackends: [rbpf-occ]\nseeds: [1, 2]\n"
         "parameters:\n  backends.rbpf-occ.particles: [5, 10]\n";
  std::ofstream(dir / "few.yaml") << "backends: {rbpf-occ: {particles: 10}}\n";
  const std::string commands[] = {
      "compare --dataset " + sample + " --config " +
          (dir / "few.yaml").string() +
          " --backends dr,rbpf-occ --runs 4 --jobs 1 --out ",
      "sweep --plan " + (dir / "plan.yaml").string() + " --jobs 1 --out "};
  for (const std::string& args : commands) {
    const fs::path out = dir / "out", partial = dir / ".out.partial";
    fs::remove_all(out);
    ASSERT_TRUE(InterruptAfterRuns(args + out.string(), partial, 2)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
    ASSERT_TRUE(fs::exists(partial)) << args;
    RunResult r = RunCli(args + out.string());
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("runs already complete"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(partial));
    fs::remove_all(dir / "whole");
    r = RunCli(args + (dir / "whole").string());
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(r.out.find("resuming"), std::string::npos) << r.out;
    EXPECT_EQ(SummaryWithoutTimes(out), SummaryWithoutTimes(dir / "whole"))
        << args;
  }
  fs::remove_all(dir);
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream b;
  b << in.rdbuf();
  return b.str();
}

// The files of a run directory (metrics.json less wall times and memory).
std::map<std::string, std::string> RunFiles(const fs::path& dir) {
  std::map<std::string, std::string> files;
  std::error_code ec;
  for (const auto& f : fs::recursive_directory_iterator(dir, ec)) {
    if (!f.is_regular_file()) continue;
    std::string text = ReadText(f.path());
    if (f.path().filename() == "metrics.json")
      text = MetricsWithoutTimesAndMemory(text);
    files[fs::relative(f.path(), dir).string()] = text;
  }
  return files;
}

// The file without its last line.
void DropLastLine(const fs::path& p) {
  std::string text = ReadText(p);
  text.pop_back();
  text.erase(text.rfind('\n') + 1);
  std::ofstream(p, std::ios::binary) << text;
}

// A sweep records each dataset's frontend once per distinct frontend
// options, and its runs replay the recordings: locally, through the Slurm
// path (emit, array tasks, merge) and resumed, every run directory holds
// the bytes of `run` dead reckoning on its own (less wall times and
// memory), and no recording is left in OUT. A stale recording is not
// trusted: an array task dead reckons itself, a re-emitted or resumed
// sweep makes it again. A task does replay its recording: one altered
// increment changes its trajectory.
TEST(Cli, SweepRunsReplayOneFrontendPerDatasetAndOptions) {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_sweep_fe_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string sample = Src("datasets/samples/mini-survey");
  const std::string plan_path = (dir / "plan.yaml").string();
  std::ofstream(plan_path)
      << "dataset: " << sample
      << "\nbackends: [dr, posegraph]\nseeds: [1, 2]\n"
         "parameters:\n  frontend.navigation.accel_std_mps2: [0.05, 0.5]\n";
  const std::string sweep = "sweep --plan " + plan_path + " --out ";

  // Locally, against each run on its own.
  const fs::path local = dir / "local";
  RunResult r = RunCli(sweep + local.string() + " --jobs 2");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(local / "frontend"));
  SweepPlan plan;
  ASSERT_TRUE(LoadSweepPlan(plan_path, &plan).ok());
  std::vector<PlannedRun> runs;
  ASSERT_TRUE(PrepareSweep(plan, local.string(), &runs).ok());
  ASSERT_EQ(runs.size(), 8u);
  std::vector<std::map<std::string, std::string>> expected;
  for (size_t k = 0; k < runs.size(); ++k) {
    const PlannedRun& run = runs[k];
    const fs::path own = dir / ("own-" + std::to_string(k));
    r = RunCli("run --dataset " + sample + " --backend " + run.request.backend +
               " --config " + run.request.config_path + " --seed " +
               std::to_string(run.request.seed) + " --quiet --out " +
               own.string());
    ASSERT_EQ(r.code, 0) << r.out;
    expected.push_back(RunFiles(own));
    ASSERT_TRUE(expected.back().count("trajectory.tum")) << run.label;
    EXPECT_TRUE(RunFiles(run.out_dir) == expected.back()) << run.label;
  }
  // The two points' frontends differ (else one recording could serve both).
  EXPECT_TRUE(expected[0].at("trajectory.tum") !=
              expected[4].at("trajectory.tum"));

  // Slurm: the submitting process makes one recording per frontend
  // options; p001's replaced by p000's is stale for p001's tasks.
  const fs::path shared = dir / "shared";
  r = RunCli(sweep + shared.string() + " --emit-slurm " +
             (dir / "slurm").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 frontend recording(s) in " +
                       (shared / "frontend").string()),
            std::string::npos)
      << r.out;
  std::vector<SweepRecording> recordings;
  ASSERT_TRUE(PrepareSweep(plan, shared.string(), &runs).ok());
  ASSERT_TRUE(
      PlanSweepRecordings(plan, shared.string(), &runs, &recordings).ok());
  ASSERT_EQ(recordings.size(), 2u);
  for (const SweepRecording& rec : recordings)
    EXPECT_TRUE(fs::exists(rec.path)) << rec.path;
  EXPECT_EQ(runs[0].request.frontend_path, recordings[0].path);
  EXPECT_EQ(runs[7].request.frontend_path, recordings[1].path);
  fs::copy_file(recordings[0].path, recordings[1].path,
                fs::copy_options::overwrite_existing);
  for (size_t k = 0; k < runs.size(); ++k) {
    r = RunCli(sweep + shared.string() + " --task " + std::to_string(k));
    ASSERT_EQ(r.code, 0) << r.out;
    const bool stale = runs[k].request.frontend_path == recordings[1].path;
    EXPECT_EQ(r.out.find("no current frontend recording") != std::string::npos,
              stale)
        << runs[k].label << ": " << r.out;
    if (stale) {
      EXPECT_NE(r.out.find(":4: field 'frontend'"), std::string::npos) << r.out;
    }
  }
  r = RunCli(sweep + shared.string() + " --merge");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(shared / "frontend"));
  EXPECT_EQ(SummaryWithoutTimes(shared), SummaryWithoutTimes(local));
  for (size_t k = 0; k < runs.size(); ++k)
    EXPECT_TRUE(RunFiles(runs[k].out_dir) == expected[k]) << runs[k].label;

  // Emitted again over a stale recording: made again.
  r = RunCli(sweep + shared.string() + " --emit-slurm " +
             (dir / "slurm").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("making the frontend recording again"),
            std::string::npos)
      << r.out;  // the merge removed them: made afresh, nothing stale
  fs::copy_file(recordings[0].path, recordings[1].path,
                fs::copy_options::overwrite_existing);
  r = RunCli(sweep + shared.string() + " --emit-slurm " +
             (dir / "slurm").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("making the frontend recording again"),
            std::string::npos)
      << r.out;
  EXPECT_TRUE(ReadText(recordings[0].path) != ReadText(recordings[1].path));

  // A task replays: dx of one increment altered (line 20, field 3), a
  // different trajectory.
  {
    const fs::path rec = recordings[0].path;
    std::istringstream in(ReadText(rec));
    std::string text, line;
    for (int ln = 1; std::getline(in, line); ++ln) {
      if (ln == 20) {
        const size_t a = line.find(',', line.find(',') + 1) + 1;
        line = line.substr(0, a) + "0.5" + line.substr(line.find(',', a));
      }
      text += line + "\n";
    }
    std::ofstream(rec, std::ios::binary) << text;
  }
  r = RunCli(sweep + shared.string() + " --task 0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("no current frontend recording"), std::string::npos);
  EXPECT_TRUE(RunFiles(runs[0].out_dir).at("trajectory.tum") !=
              expected[0].at("trajectory.tum"));

  // Resumed with a truncated recording: made again, the same runs.
  const fs::path out = dir / "out", partial = dir / ".out.partial";
  ASSERT_TRUE(InterruptAfterRuns(sweep + out.string() + " --jobs 1", partial, 2));
  int truncated = 0;
  for (const auto& f : fs::directory_iterator(partial / "frontend"))
    DropLastLine(f.path()), ++truncated;
  EXPECT_EQ(truncated, 2);
  r = RunCli(sweep + out.string() + " --jobs 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("making the frontend recording again"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out / "frontend"));
  ASSERT_TRUE(PrepareSweep(plan, out.string(), &runs).ok());
  for (size_t k = 0; k < runs.size(); ++k)
    EXPECT_TRUE(RunFiles(runs[k].out_dir) == expected[k]) << runs[k].label;
  fs::remove_all(dir);
}

TEST(Cli, SweepRejectsBadPlans) {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_sweep_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto plan = [&](const std::string& text) {
    std::ofstream(dir / "plan.yaml") << text;
    return RunCli("sweep --plan " + (dir / "plan.yaml").string() + " --out " +
                  (dir / "out").string());
  };
  const std::string ds =
      "dataset: " + Src("datasets/samples/mini-survey") + "\n";
  RunResult r = plan(ds + "backends: [dr]\nseeds: [1]\nbogus: 3\n");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("plan.yaml:4: field 'bogus': unknown key"),
            std::string::npos)
      << r.out;
  r = plan(ds + "backends: [no-such]\n");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("unknown backend 'no-such'"), std::string::npos)
      << r.out;
  r = plan(ds +
           "backends: [rbpf-grid]\nparameters:\n  backends.rbpf-grid.particle: "
           "[5, 10]\n");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("backends.rbpf-grid.particle (line 4)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("particle"), std::string::npos) << r.out;
  r = plan(ds +
           "backends: [rbpf-grid]\nparameters:\n  "
           "backends.rbpf-grid.particles: [5, -1]\n");
  EXPECT_EQ(r.code, 2) << r.out;
  // A scenario plan: dataset or scenario, not both; seeds as for compare.
  r = plan(ds + "scenario: bathy-survey\ndataset_seeds: 1-2\nbackends: [dr]\n");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("give either dataset or scenario"), std::string::npos)
      << r.out;
  r = plan("scenario: bathy-survey\ndataset_seeds: 2-1\nbackends: [dr]\n");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("plan.yaml:2: field 'dataset_seeds'"), std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(dir / "out"));
  // And one that runs: every point over every realisation, paired on them.
  std::ofstream(dir / "short.yaml")
      << "mission: {duration_s: 30}\nterrain: {cell_m: 4}\n"
         "sensors: {multibeam: {enabled: false}}\n";
  r = plan(
      "scenario: bathy-survey\ndataset_seeds: 3,5\nscenario_config: "
      "short.yaml\ndataset_cache: cache\nbackends: [dr]\nseeds: [1]\n"
      "parameters:\n  registration.cell_m: [1, 2]\n");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* p : {"p000", "p001"})
    for (const char* d : {"dataset-3", "dataset-5"})
      EXPECT_TRUE(fs::exists(dir / "out" / "points" / p / "runs" / "dr" / d /
                             "seed-1" / "metrics.json"))
          << p << " " << d;
  fs::remove_all(dir);
}

TEST(Repository, CiRunsExactlyTheReadmeTestCommand) {
  std::ifstream readme(Src("README.md")), ci(Src(".ci/run"));
  ASSERT_TRUE(readme && ci);
  std::string line, test_cmd, ci_cmd;
  std::vector<std::string> commands;
  bool in_block = false;
  while (std::getline(readme, line)) {
    if (line.rfind("```", 0) == 0) {
      in_block = !in_block;
      continue;
    }
    if (in_block && line.rfind("bash scripts/install-deps.sh", 0) == 0)
      commands.push_back(line);
  }
  ASSERT_EQ(commands.size(), 2u) << "the Quick start has exactly two commands";
  EXPECT_NE(commands[1].find("ctest"), std::string::npos);
  // The suite runs under the sanitizers, then the fuzz targets.
  EXPECT_NE(commands[1].find("-DAUVSLAM_SANITIZE=ON"), std::string::npos);
  EXPECT_NE(commands[1].find("scripts/fuzz.sh"), std::string::npos);
  // The main job is the demo comparison over realisations of a reference
  // scenario.
  EXPECT_NE(commands[0].find("auvslam compare --scenario butts-survey"),
            std::string::npos);
  EXPECT_NE(commands[0].find("--dataset-seeds"), std::string::npos);
  while (std::getline(ci, line))
    if (line.rfind("bash scripts/install-deps.sh", 0) == 0) ci_cmd = line;
  EXPECT_EQ(ci_cmd, commands[1]);
}

}  // namespace
}  // namespace auvslam
