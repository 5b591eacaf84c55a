#include "tools/cli_common.h"

#include <iostream>
#include <map>

namespace auvslam {

std::shared_ptr<bool> AddQuietFlag(CLI::App* sub) {
  auto quiet = std::make_shared<bool>(false);
  sub->add_flag("--quiet", *quiet,
                "No progress on stderr (without a terminal only a final line "
                "is printed)");
  return quiet;
}

int ReportStatus(const std::string& command, const Status& status) {
  if (!status.ok())
    std::cerr << "auvslam " << command << ": " << status.message() << "\n";
  return status.ExitCode();
}

int RunAuvslam(int argc, const char* const* argv) {
  CLI::App app{
      "auvslam: one pipeline to compare AUV navigation and SLAM algorithms on "
      "the same data.\n"
      "Exit codes: 0 success, 1 the run failed, 2 bad usage or bad input.",
      "auvslam"};
  app.set_version_flag("--version", std::string("auvslam ") + AUVSLAM_VERSION);
  app.require_subcommand(0, 1);
  app.fallthrough(false);

  struct Entry {
    CLI::App* app;
    RunFunction run;
  };
  std::vector<Entry> commands;
  auto add = [&](const char* name, const char* help,
                 RunFunction (*factory)(CLI::App*)) {
    CLI::App* sub = app.add_subcommand(name, help);
    commands.push_back({sub, factory(sub)});
  };
  add("validate",
      "Check a dataset directory against format v1; one summary line per "
      "stream.",
      &AddValidateCommand);
  add("simulate",
      "Simulate an AUV mission (bathy-survey, harbor-fls, iceberg) with ground "
      "truth.",
      &AddSimulateCommand);
  add("import",
      "Convert a real log (stpere, goats, plaza, victoria, carmen, xtf, gsf) "
      "to a dataset.",
      &AddImportCommand);
  add("constraints",
      "Loop-closure constraints from map matching (FLS / 2D scans), as CSV.",
      &AddConstraintsCommand);
  add("run",
      "Run one backend on a dataset; writes trajectory.tum and metrics.json.",
      &AddRunCommand);
  add("posegraph",
      "Optimise a g2o/TORO pose graph (Ceres; geodesic or chordal cost); "
      "prints a JSON summary.",
      &AddPoseGraphCommand);
  add("eval", "Trajectory metrics of an estimate against a reference, as JSON.",
      &AddEvalCommand);
  add("compare",
      "Run several backends on the same data and constraints over seeds; "
      "writes a report.",
      &AddCompareCommand);
  add("sweep",
      "Parameter sweeps over seeds, locally or as a Slurm job array; merged "
      "summary and report.",
      &AddSweepCommand);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  for (const Entry& c : commands) {
    if (c.app->parsed()) return c.run();
  }
  std::cerr << app.help() << "\nauvslam: a subcommand is required\n";
  return 2;
}

}  // namespace auvslam
