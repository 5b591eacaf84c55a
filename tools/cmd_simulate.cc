// auvslam simulate --scenario NAME --out DIR [--seed N] [--config FILE] [--terrain FILE]
#include <iostream>
#include <memory>

#include "datasets/sim/simulator.h"
#include "tools/cli_common.h"
#include "tools/progress.h"

namespace auvslam {

RunFunction AddSimulateCommand(CLI::App* sub) {
  auto req = std::make_shared<SimulationRequest>();
  auto print_config = std::make_shared<bool>(false);
  sub->add_option("--scenario", req->scenario, "bathy-survey | harbor-fls | iceberg")
      ->required()
      ->check(CLI::IsMember(ScenarioNames()));
  sub->add_option("--out", req->out_dir, "Output dataset directory (written atomically)");
  sub->add_option("--seed", req->seed, "Random seed (overrides the config's `seed`; default 1)")
      ->each([req](const std::string&) { req->has_seed = true; });
  sub->add_option("--config", req->config_path,
                  "YAML overriding any scenario parameter (strict keys); the defaults are in\n"
                  "datasets/sim/configs/<scenario>.yaml");
  sub->add_option("--terrain", req->terrain_path,
                  "Seabed (or ice keel) DEM: ESRI ASCII grid .asc, CSV matrix .csv or XYZ lattice .xyz");
  sub->add_flag("--print-config", *print_config,
                "Print the effective parameters (defaults + --config) as YAML and exit");
  sub->footer(
      "Writes dataset format v1 with ground truth (groundtruth.tum). Default missions are\n"
      "about 10 minutes of vehicle time; the config scales them up (see\n"
      "datasets/sim/configs/bathy-survey-11h.yaml for the TAG-scale 11-hour survey).");
  return [req, print_config]() {
    if (*print_config) {
      std::string yaml;
      const Status s = DescribeScenario(req->scenario, req->config_path, &yaml);
      if (!s.ok()) return ReportStatus("simulate", s);
      std::cout << yaml;
      return 0;
    }
    if (req->out_dir.empty()) {
      return ReportStatus("simulate", Status::InvalidInput("--out DIR is required"));
    }
    Progress progress("simulate " + req->scenario);
    SimulationSummary sum;
    const Status s = Simulate(*req, &sum, [&](double f, const std::string& what) { progress.Update(f, what); });
    progress.Done();
    if (!s.ok()) return ReportStatus("simulate", s);
    std::cout << "simulated " << sum.scenario << " (seed " << sum.seed << "): " << sum.duration_s
              << " s, " << sum.path_length_m << " m of track -> " << req->out_dir << "\n";
    for (const auto& [stream, n] : sum.records) std::cout << "  " << stream << ": " << n << " records\n";
    return 0;
  };
}

}  // namespace auvslam
