// auvslam simulate --scenario NAME --out DIR [--seed N] [--config FILE]
// [--terrain FILE]
#include <iostream>
#include <memory>

#include "datasets/dataset.h"
#include "datasets/sim/simulator.h"
#include "tools/cli_common.h"
#include "tools/progress.h"
#include "tools/svg.h"

namespace auvslam {

namespace {

// Top view (east right, north up) of the terrain or harbour with the
// ground-truth track; for iceberg, the track in the ice frame over the keel.
Status WritePreview(const std::string& dataset, const SimulationSummary& sum,
                    const std::string& path) {
  std::vector<Eigen::Vector2d> track;
  Status s;
  const bool ice = sum.scenario == "iceberg";
  auto reader = DatasetReader::Open(
      dataset, &s, {ice ? StreamKind::kIceTruth : StreamKind::kGroundTruth});
  if (!reader) return s;
  Event e;
  while (reader->Next(&e)) {
    if (auto* g = std::get_if<GroundTruthPose>(&e.record))
      track.emplace_back(g->position_m.y(), g->position_m.x());
    if (auto* r = std::get_if<IceTruthRecord>(&e.record))
      track.emplace_back(r->auv_position_ice_m.y(), r->auv_position_ice_m.x());
  }
  SvgPlot plot(760, 560,
               sum.scenario + " (seed " + std::to_string(sum.seed) +
                   "): ground truth" +
                   (ice ? " in the ice frame over the keel" : ""));
  plot.SetLabels(ice ? "ice-frame y (m)" : "east y (m)",
                 ice ? "ice-frame x (m)" : "north x (m)");
  const HeightField& t = sum.terrain;
  if (t.nx() > 1) {
    plot.SetRange(t.y0(), t.y1(), t.x0(), t.x1(), true);
    // Transpose: plot rows follow x (north), columns y (east).
    std::vector<double> v(static_cast<size_t>(t.nx()) * t.ny());
    for (int j = 0; j < t.ny(); ++j)
      for (int i = 0; i < t.nx(); ++i)
        v[static_cast<size_t>(i) * t.ny() + j] = t.node(i, j);
    plot.AddHeatmap(v, t.ny(), t.nx(), t.y0(), t.y1(), t.x0(), t.x1(),
                    t.MinValue(), t.MaxValue(), sum.terrain_meaning + " (m)");
  } else {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& seg : sum.world.segments())
      for (const auto& p : {seg.a, seg.b}) {
        x0 = std::min(x0, p.y());
        x1 = std::max(x1, p.y());
        y0 = std::min(y0, p.x());
        y1 = std::max(y1, p.x());
      }
    plot.SetRange(x0 - 5, x1 + 5, y0 - 5, y1 + 5, true);
    for (const auto& seg : sum.world.segments())
      plot.AddLine({{seg.a.y(), seg.a.x()}, {seg.b.y(), seg.b.x()}}, "#444",
                   2.5);
    for (const auto& c : sum.world.circles()) {
      std::vector<Eigen::Vector2d> ring;
      for (int k = 0; k <= 24; ++k)
        ring.emplace_back(c.c.y() + c.r * std::sin(k * M_PI / 12),
                          c.c.x() + c.r * std::cos(k * M_PI / 12));
      plot.AddLine(ring, "#444", 1.5);
    }
  }
  plot.AddLine(track, "#d62728", 1.6, "ground truth");
  if (!track.empty()) plot.AddPoints({track.front()}, "#d62728", 4, "start");
  return WriteFileAtomically(path, plot.ToString());
}

}  // namespace

RunFunction AddSimulateCommand(CLI::App* sub) {
  auto req = std::make_shared<SimulationRequest>();
  auto print_config = std::make_shared<bool>(false);
  auto preview = std::make_shared<std::string>();
  sub->add_option("--scenario", req->scenario,
                  "bathy-survey | harbor-fls | iceberg | tag-survey | "
                  "butts-survey (the last two: the TAG and Butts Reef "
                  "experiments of Barkby et al. 2012 §4.2 and §4.1)")
      ->required()
      ->check(CLI::IsMember(ScenarioNames()));
  sub->add_option("--out", req->out_dir,
                  "Output dataset directory (written atomically)");
  sub->add_option("--seed", req->seed,
                  "Random seed (overrides the config's `seed`; default 1)")
      ->each([req](const std::string&) { req->has_seed = true; });
  auto configs = std::make_shared<std::vector<std::string>>();
  sub->add_option("--config", *configs,
                  "YAML overriding any scenario parameter (strict keys); the "
                  "defaults are in\n"
                  "datasets/sim/configs/<scenario>.yaml; several apply in "
                  "order (e.g. a scenario config, then nav-compass.yaml)");
  sub->add_option("--terrain", req->terrain_path,
                  "Seabed (or ice keel) DEM: ESRI ASCII grid .asc, CSV matrix "
                  ".csv or XYZ lattice .xyz");
  sub->add_option(
      "--preview", *preview,
      "Also write an SVG top view of the terrain/harbour and the track");
  sub->add_flag(
      "--print-config", *print_config,
      "Print the effective parameters (defaults + --config) as YAML and exit");
  sub->footer(
      "Writes dataset format v1 with ground truth (groundtruth.tum). Default "
      "missions are\n"
      "about 10 minutes of vehicle time; the config scales them up (see\n"
      "datasets/sim/configs/bathy-survey-11h.yaml for an 11-hour survey); "
      "tag-survey and butts-survey\n"
      "are the experiments of Barkby et al. 2012; "
      "datasets/sim/configs/nav-*.yaml overlay the errors of real\n"
      "navigation suites.");
  return [req, configs, print_config, preview]() {
    if (!configs->empty()) {
      req->config_path = configs->front();
      req->overlays.assign(configs->begin() + 1, configs->end());
    }
    if (*print_config) {
      std::string yaml;
      const Status s = DescribeScenario(*req, &yaml);
      if (!s.ok()) return ReportStatus("simulate", s);
      std::cout << yaml;
      return 0;
    }
    if (req->out_dir.empty()) {
      return ReportStatus("simulate",
                          Status::InvalidInput("--out DIR is required"));
    }
    Progress progress("simulate " + req->scenario);
    SimulationSummary sum;
    const Status s = Simulate(
        *req, &sum,
        [&](double f, const std::string& what) { progress.Update(f, what); });
    progress.Done();
    if (!s.ok()) return ReportStatus("simulate", s);
    std::cout << "simulated " << sum.scenario << " (seed " << sum.seed
              << "): " << sum.duration_s << " s, " << sum.path_length_m
              << " m of track -> " << req->out_dir << "\n";
    for (const auto& [stream, n] : sum.records)
      std::cout << "  " << stream << ": " << n << " records\n";
    if (!preview->empty()) {
      const Status ps = WritePreview(req->out_dir, sum, *preview);
      if (!ps.ok()) return ReportStatus("simulate", ps);
      std::cout << "preview: " << *preview << "\n";
    }
    return 0;
  };
}

}  // namespace auvslam
