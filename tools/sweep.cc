#include "tools/sweep.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "datasets/dataset.h"
#include "datasets/number_format.h"
#include "datasets/parallel.h"
#include "frontend/frontend_recording.h"
#include "tools/dataset_cache.h"
#include "tools/report.h"
#include "tools/run_config.h"
#include "tools/svg.h"

namespace auvslam {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string PointId(size_t p) {
  char b[32];
  std::snprintf(b, sizeof(b), "p%03zu", p);
  return b;
}

// The values of point p's parameters: key -> value as written.
json PointParameters(const SweepPlan& plan, size_t p) {
  json params = json::object();
  const std::vector<size_t> vi = plan.PointValues(p);
  for (size_t k = 0; k < plan.parameters.size(); ++k)
    params[plan.parameters[k].key] = plan.parameters[k].values[vi[k]];
  return params;
}

std::string Resolve(const fs::path& base_dir, const std::string& p) {
  const fs::path q(p);
  return (q.is_absolute() ? q : (base_dir / q)).lexically_normal().string();
}

}  // namespace

size_t SweepPlan::points() const {
  size_t n = 1;
  for (const Parameter& p : parameters) n *= p.values.size();
  return n;
}

std::vector<size_t> SweepPlan::PointValues(size_t p) const {
  std::vector<size_t> v(parameters.size());
  for (size_t k = parameters.size(); k-- > 0;) {
    v[k] = p % parameters[k].values.size();
    p /= parameters[k].values.size();
  }
  return v;
}

namespace {

// seeds: [a, b, ...] (integers), or runs: N for seeds 1..N (default 1).
Status ReadSeeds(const YamlMap& root, std::vector<int64_t>* seeds) {
  if (root.Has("seeds") && root.Has("runs"))
    return Status::InvalidInput(root.Where("runs") +
                                "give seeds or runs, not both");
  if (root.Has("seeds")) {
    std::vector<double> v;
    if (Status s = root.Get("seeds", &v); !s.ok()) return s;
    for (double x : v) {
      if (x != std::floor(x) || std::abs(x) > 9.0e15)
        return Status::InvalidInput(root.Where("seeds") +
                                    "seeds must be integers");
      seeds->push_back(static_cast<int64_t>(x));
    }
    if (seeds->empty())
      return Status::InvalidInput(root.Where("seeds") + "empty");
    return Status::Ok();
  }
  int runs = 1;
  if (Status s = root.Optional("runs", &runs); !s.ok()) return s;
  if (runs < 1)
    return Status::InvalidInput(root.Where("runs") + "must be >= 1");
  for (int k = 1; k <= runs; ++k) seeds->push_back(k);
  return Status::Ok();
}

// parameters: {dotted.key: [values as written], ...}, in file order.
Status ReadParameters(const YamlMap& root,
                      std::vector<SweepPlan::Parameter>* parameters) {
  YamlMap map;
  bool present = false;
  if (Status s = root.OptionalMap("parameters", &map, &present);
      !s.ok() || !present)
    return s;
  for (const std::string& key : map.Keys()) {
    SweepPlan::Parameter p;
    p.key = key;
    p.line = map.LineOf(key);
    if (Status s = map.Get(key, &p.values); !s.ok()) return s;
    if (p.values.empty())
      return Status::InvalidInput(map.Where(key) +
                                  "must be a non-empty list of values");
    parameters->push_back(p);
  }
  return Status::Ok();
}

// The realisation request of a scenario plan.
RealisationRequest SweepRealisations(const SweepPlan& plan, int jobs) {
  RealisationRequest r;
  r.scenario = plan.scenario;
  r.overlays = plan.scenario_configs;
  r.seeds = plan.dataset_seeds;
  r.cache_dir = plan.dataset_cache;
  r.jobs = jobs;
  return r;
}

// dataset: DIR, or scenario: NAME with dataset_seeds, scenario_config and
// dataset_cache: the data every point runs on.
Status ReadSweepData(const YamlMap& root, const fs::path& dir,
                     SweepPlan* plan) {
  if (root.Has("dataset") == root.Has("scenario"))
    return Status::InvalidInput(root.Where("dataset") +
                                "give either dataset or scenario");
  if (root.Has("dataset")) {
    std::string dataset;
    if (Status s = root.Get("dataset", &dataset); !s.ok()) return s;
    plan->dataset = Resolve(dir, dataset);
    Manifest m;
    if (Status s = ReadManifest(plan->dataset, &m); !s.ok())
      return Status::InvalidInput(root.Where("dataset") + s.message());
    plan->datasets = {{"", plan->dataset}};
    return Status::Ok();
  }
  std::string seeds, cache;
  std::vector<std::string> overlays;
  Status s = root.Get("scenario", &plan->scenario);
  if (s.ok()) s = root.Get("dataset_seeds", &seeds);
  if (s.ok()) s = root.Optional("scenario_config", &overlays);
  if (s.ok()) s = root.Optional("dataset_cache", &cache);
  if (!s.ok()) return s;
  const auto& names = SimulatedScenarios();
  if (std::find(names.begin(), names.end(), plan->scenario) == names.end())
    return Status::InvalidInput(root.Where("scenario") + "unknown scenario '" +
                                plan->scenario + "'");
  if (s = ParseSeedList(seeds, &plan->dataset_seeds); !s.ok())
    return Status::InvalidInput(root.Where("dataset_seeds") + s.message());
  for (const std::string& o : overlays)
    plan->scenario_configs.push_back(Resolve(dir, o));
  plan->dataset_cache =
      cache.empty() ? DefaultDatasetCache() : Resolve(dir, cache);
  std::vector<std::string> dirs;
  if (s = RealisationDirs(SweepRealisations(*plan, 1), &dirs); !s.ok())
    return s;
  for (size_t i = 0; i < dirs.size(); ++i)
    plan->datasets.push_back({std::to_string(plan->dataset_seeds[i]), dirs[i]});
  return Status::Ok();
}

}  // namespace

Status SimulateSweepData(const SweepPlan& plan, int jobs) {
  if (plan.scenario.empty()) return Status::Ok();
  std::vector<std::string> dirs;
  return SimulateRealisations(SweepRealisations(plan, jobs), &dirs);
}

Status LoadSweepPlan(const std::string& path, SweepPlan* plan) {
  *plan = SweepPlan();
  plan->plan_path = fs::absolute(path).lexically_normal().string();
  const fs::path dir = fs::path(plan->plan_path).parent_path();
  YamlMap root;
  Status s = YamlMap::LoadFile(path, &root);
  std::string config;
  if (s.ok()) s = ReadSweepData(root, dir, plan);
  if (s.ok()) s = root.Get("backends", &plan->backends);
  if (s.ok() && plan->backends.empty())
    s = Status::InvalidInput(root.Where("backends") + "empty");
  for (size_t k = 0; s.ok() && k < plan->backends.size(); ++k)
    if (!BackendRegistry::Get().Create(plan->backends[k]))
      s = Status::InvalidInput(root.Where("backends") + "unknown backend '" +
                               plan->backends[k] + "'");
  if (s.ok()) s = ReadSeeds(root, &plan->seeds);
  if (s.ok()) s = root.Optional("config", &config);
  if (s.ok()) s = ReadParameters(root, &plan->parameters);
  if (s.ok()) s = root.CheckAllKeysRead();
  if (!s.ok()) return s;
  if (!config.empty()) plan->base_config = Resolve(dir, config);
  // The base config is a run config of its own (errors name its lines);
  // each point's config is checked again when the sweep is prepared.
  RunConfig base;
  return LoadRunConfig(plan->base_config, &base);
}

Status PointConfigYaml(const SweepPlan& plan, size_t point, std::string* yaml) {
  YAML::Node root;
  try {
    root = plan.base_config.empty() ? YAML::Node(YAML::NodeType::Map)
                                    : YAML::LoadFile(plan.base_config);
  } catch (const YAML::Exception& e) {
    return Status::InvalidInput(plan.base_config + ":" +
                                std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  const std::vector<size_t> vi = plan.PointValues(point);
  for (size_t k = 0; k < plan.parameters.size(); ++k) {
    std::vector<std::string> parts;
    std::stringstream in(plan.parameters[k].key);
    for (std::string part; std::getline(in, part, '.');) parts.push_back(part);
    // Walk (creating maps) to the parent, then set the value.
    std::vector<YAML::Node> chain = {root};
    for (size_t d = 0; d + 1 < parts.size(); ++d) {
      YAML::Node child = chain.back()[parts[d]];
      if (!child.IsDefined() || child.IsNull()) {
        chain.back()[parts[d]] = YAML::Node(YAML::NodeType::Map);
        child = chain.back()[parts[d]];
      }
      chain.push_back(child);
    }
    chain.back()[parts.back()] = YAML::Load(plan.parameters[k].values[vi[k]]);
  }
  YAML::Emitter e;
  e << root;
  *yaml = std::string("# generated by auvslam sweep from ") + plan.plan_path +
          "\n" + e.c_str() + "\n";
  return Status::Ok();
}

Status PrepareSweep(const SweepPlan& plan, const std::string& out_dir,
                    std::vector<PlannedRun>* runs) {
  runs->clear();
  std::error_code ec;
  for (size_t p = 0; p < plan.points(); ++p) {
    const fs::path pd = fs::path(out_dir) / "points" / PointId(p);
    fs::create_directories(pd / "runs", ec);
    fs::create_directories(pd / "logs", ec);
    if (ec)
      return Status::RunFailed(pd.string() +
                               ": cannot create: " + ec.message());
    std::string yaml;
    Status s = PointConfigYaml(plan, p, &yaml);
    if (!s.ok()) return s;
    const std::string cfg = (pd / "config.yaml").string();
    if (s = WriteFileAtomically(cfg, yaml); !s.ok()) return s;
    const json params = PointParameters(plan, p);
    if (s = WriteFileAtomically((pd / "point.json").string(),
                                params.dump(2) + "\n");
        !s.ok())
      return s;
    for (const std::string& b : plan.backends) {
      for (const SweepPlan::Data& d : plan.datasets)
        for (int64_t seed : plan.seeds) {
          const std::string data = d.label.empty() ? "" : "dataset-" + d.label;
          const std::string run = "seed-" + std::to_string(seed);
          PlannedRun r;
          r.request.dataset_dir = d.dir;
          r.request.backend = b;
          r.request.config_path = cfg;
          r.request.has_seed = true;
          r.request.seed = seed;
          r.out_dir =
              (pd / "runs" / b / data / run).lexically_normal().string();
          r.log_path =
              (pd / "logs" /
               (b + (data.empty() ? "" : "-" + data) + "-" + run + ".log"))
                  .string();
          r.label = PointId(p) + " " + b +
                    (d.label.empty() ? "" : " dataset " + d.label) + " seed " +
                    std::to_string(seed);
          fs::create_directories(fs::path(r.out_dir).parent_path(), ec);
          runs->push_back(r);
        }
      // Bad parameter names or values fail here, before anything runs.
      PlannedRun probe = runs->back();
      if (Status v = ValidateRunRequest(probe.request); !v.ok()) {
        std::string where;
        for (const auto& prm : plan.parameters)
          where += " " + prm.key + " (line " + std::to_string(prm.line) + ")";
        return Status::InvalidInput(
            plan.plan_path + ": point " + PointId(p) + " (" + params.dump() +
            ") is not a valid run config for " + b + " (parameters:" + where +
            "): " + v.message());
      }
    }
  }
  return Status::Ok();
}

Status PlanSweepRecordings(const SweepPlan& plan, const std::string& dir,
                           std::vector<PlannedRun>* runs,
                           std::vector<SweepRecording>* recordings) {
  recordings->clear();
  std::map<std::string, std::string> label;  // dataset dir -> label
  for (const SweepPlan::Data& d : plan.datasets) label[d.dir] = d.label;
  // Each dataset opened once (its start pose), each point config read once.
  struct Opened {
    std::unique_ptr<Dataset> dataset;
    StartPose start;
  };
  std::map<std::string, Opened> datasets;
  std::map<std::string, FrontendOptions> options;
  std::set<std::string> made;
  const fs::path fdir = fs::path(dir) / "frontend";
  for (PlannedRun& r : *runs) {
    const std::string& data = r.request.dataset_dir;
    Status s;
    if (!datasets.count(data)) {
      Opened o;
      if (!(o.dataset = Dataset::Open(data, &s))) return s;
      if (s = FindStartPose(*o.dataset, &o.start); !s.ok()) return s;
      datasets[data] = std::move(o);
    }
    if (!options.count(r.request.config_path)) {
      RunConfig rc;
      if (s = LoadRunConfig(r.request.config_path, &rc); !s.ok()) return s;
      options[r.request.config_path] = rc.frontend;
    }
    // Sweep runs read no constraints: the recording's constraints are none.
    const Opened& o = datasets[data];
    FrontendRecordingKey key;
    if (s = MakeFrontendRecordingKey(*o.dataset, options[r.request.config_path],
                                     o.start, {}, &key);
        !s.ok())
      return s;
    const std::string& l = label[data];
    r.request.frontend_path =
        (fdir / ((l.empty() ? "" : "dataset-" + l + "-") + key.frontend +
                 ".csv"))
            .string();
    if (made.insert(r.request.frontend_path).second)
      recordings->push_back(
          {data, r.request.config_path, r.request.frontend_path});
  }
  return Status::Ok();
}

namespace {

// The dataset, start pose and frontend options of a recording (an error
// when the dataset or the config is at fault), and in `*current` whether
// `path` is a whole, current recording of them (no constraints).
Status CheckRecording(const std::string& dataset_dir,
                      const std::string& config_path, const std::string& path,
                      FrontendOptions* options, StartPose* start,
                      std::unique_ptr<Dataset>* dataset, Status* current) {
  Status s;
  RunConfig rc;
  if (s = LoadRunConfig(config_path, &rc); !s.ok()) return s;
  *options = rc.frontend;
  if (!(*dataset = Dataset::Open(dataset_dir, &s))) return s;
  if (s = FindStartPose(**dataset, start); !s.ok()) return s;
  *current = CheckFrontendRecording(**dataset, *options, *start, {}, path);
  return Status::Ok();
}

}  // namespace

Status MakeSweepRecordings(const std::vector<SweepRecording>& recordings,
                           int jobs, std::ostream* log) {
  if (recordings.empty()) return Status::Ok();
  std::error_code ec;
  fs::create_directories(fs::path(recordings.front().path).parent_path(), ec);
  if (ec)
    return Status::RunFailed(
        fs::path(recordings.front().path).parent_path().string() +
        ": cannot create: " + ec.message());
  std::vector<Status> status(recordings.size());
  std::mutex mu;
  ParallelFor(static_cast<int>(recordings.size()), jobs, [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      const SweepRecording& r = recordings[i];
      FrontendOptions options;
      StartPose start;
      std::unique_ptr<Dataset> dataset;
      Status check;
      if (status[i] = CheckRecording(r.dataset_dir, r.config_path, r.path,
                                     &options, &start, &dataset, &check);
          !status[i].ok() || check.ok())
        continue;
      std::error_code exists_ec;
      if (fs::exists(r.path, exists_ec)) {
        std::lock_guard<std::mutex> lock(mu);
        *log << "sweep: making the frontend recording again: "
             << check.message() << "\n";
      }
      status[i] = RecordFrontend(*dataset, options, start, {}, r.path);
    }
  });
  for (const Status& s : status)
    if (!s.ok()) return s;
#ifdef __GLIBC__
  // The recording's buffers back to the system before the runs are forked
  // (a forked run's peak memory starts from this process's resident pages).
  malloc_trim(0);
#endif
  return Status::Ok();
}

void CheckSweepRunRecording(PlannedRun* run, std::ostream* log) {
  if (run->request.frontend_path.empty()) return;
  FrontendOptions options;
  StartPose start;
  std::unique_ptr<Dataset> dataset;
  Status s;
  const Status setup =
      CheckRecording(run->request.dataset_dir, run->request.config_path,
                     run->request.frontend_path, &options, &start, &dataset,
                     &s);
  if (!setup.ok()) return;  // the run fails on its own, saying why
  if (s.ok()) return;
  *log << "sweep: no current frontend recording (" << s.message()
       << "); this run dead reckons itself\n";
  run->request.frontend_path.clear();
}

void RemoveSweepRecordings(const std::string& dir) {
  std::error_code ec;
  fs::remove_all(fs::path(dir) / "frontend", ec);
}

namespace {

// One point's summary (Summarize over its runs) with its parameter values.
struct PointSummary {
  json parameters;  // key -> value as written
  json summary;
};

// The axis of parameter k in the report: its values as numbers when they
// all are (log10 when positive and spanning a factor of 8 or more), else
// their indices.
struct ParameterAxis {
  std::vector<double> x;
  bool log = false;
};

ParameterAxis AxisOf(const SweepPlan::Parameter& parameter) {
  ParameterAxis axis;
  bool numeric = true;
  for (const std::string& v : parameter.values) {
    char* end = nullptr;
    axis.x.push_back(std::strtod(v.c_str(), &end));
    numeric = numeric && end && *end == 0;
  }
  if (!numeric) {
    axis.x.clear();
    for (size_t i = 0; i < parameter.values.size(); ++i)
      axis.x.push_back(static_cast<double>(i));
  }
  const auto [lo, hi] = std::minmax_element(axis.x.begin(), axis.x.end());
  axis.log = numeric && *lo > 0 && *hi / *lo >= 8;
  return axis;
}

// Reads every point's runs (all must have finished) and summarizes them.
Status ReadPoints(const SweepPlan& plan, const std::string& out_dir,
                  std::vector<PointSummary>* points) {
  for (size_t p = 0; p < plan.points(); ++p) {
    const fs::path pd = fs::path(out_dir) / "points" / PointId(p);
    std::vector<RunRecord> runs;
    Status s = ReadRuns((pd / "runs").string(), &runs);
    if (!s.ok()) return s;
    const size_t want =
        plan.backends.size() * plan.datasets.size() * plan.seeds.size();
    if (runs.size() != want)
      return Status::RunFailed(
          pd.string() + ": " + std::to_string(runs.size()) + " of " +
          std::to_string(want) + " runs finished (see its logs/)");
    points->push_back({PointParameters(plan, p), Summarize(runs)});
  }
  return Status::Ok();
}

// OUT/summary.json (every point's summary) and OUT/summary.csv (one row per
// point, backend and metric).
Status WriteSweepSummaries(const SweepPlan& plan, const std::string& out_dir,
                           const std::vector<PointSummary>& merged) {
  json points = json::array();
  std::string csv = "point";
  for (const auto& p : plan.parameters) csv += "," + p.key;
  csv += "," + SummaryCsvHeader() + "\n";
  for (size_t p = 0; p < merged.size(); ++p) {
    points.push_back({{"point", PointId(p)},
                      {"parameters", merged[p].parameters},
                      {"summary", merged[p].summary}});
    const std::vector<size_t> vi = plan.PointValues(p);
    std::string prefix = PointId(p);
    for (size_t k = 0; k < plan.parameters.size(); ++k)
      prefix += "," + plan.parameters[k].values[vi[k]];
    std::istringstream lines(SummaryCsv(merged[p].summary));
    std::string line;
    std::getline(lines, line);  // header
    while (std::getline(lines, line)) csv += prefix + "," + line + "\n";
  }
  json keys = json::array();
  for (const auto& p : plan.parameters) keys.push_back(p.key);
  const json all = {
      {"plan", plan.plan_path},
      {"dataset", plan.scenario.empty() ? plan.dataset : plan.scenario},
      {"parameters", keys},
      {"points", points}};
  Status s = WriteFileAtomically((fs::path(out_dir) / "summary.json").string(),
                                 all.dump(2) + "\n");
  if (s.ok())
    s = WriteFileAtomically((fs::path(out_dir) / "summary.csv").string(), csv);
  return s;
}

// Mean +- std of `metric` against parameter k: one series per backend and
// combination of the other parameters' values, name -> (x, mean, std).
using Series = std::map<std::string, std::vector<std::array<double, 3>>>;
Series MetricSeries(const SweepPlan& plan, size_t k, const ParameterAxis& axis,
                    const char* metric,
                    const std::vector<PointSummary>& merged) {
  Series series;
  for (size_t p = 0; p < merged.size(); ++p) {
    const std::vector<size_t> vi = plan.PointValues(p);
    std::string others;
    for (size_t q = 0; q < plan.parameters.size(); ++q)
      if (q != k)
        others += " " + plan.parameters[q].key + "=" +
                  plan.parameters[q].values[vi[q]];
    for (const auto& [b, metrics] : merged[p].summary.items()) {
      if (!metrics.contains(metric)) continue;
      const double x = axis.log ? std::log10(axis.x[vi[k]]) : axis.x[vi[k]];
      series[b + others].push_back({x, metrics[metric]["mean"].get<double>(),
                                    metrics[metric]["std"].get<double>()});
    }
  }
  return series;
}

// One figure: the series with std error bars.
std::string SeriesFigure(const SweepPlan& plan, size_t k, bool logx,
                         const char* metric, const char* label,
                         const Series& series) {
  double x0 = 1e300, x1 = -1e300, y1 = 0;
  for (const auto& [_, pts] : series)
    for (const auto& v : pts)
      x0 = std::min(x0, v[0]), x1 = std::max(x1, v[0]),
      y1 = std::max(y1, v[1] + v[2]);
  if (!(x1 > x0)) x1 = x0 + 1;
  const std::string& key = plan.parameters[k].key;
  SvgPlot plot(560, 360, std::string(label) + " vs " + key);
  const double pad = 0.05 * (x1 - x0);
  plot.SetRange(x0 - pad, x1 + pad, 0, y1 * 1.1 + 1e-9);
  plot.SetLabels((logx ? "log10 " : "") + key, label);
  int c = 0;
  for (const auto& [name, pts] : series) {
    std::vector<Eigen::Vector2d> line;
    for (const auto& v : pts) {
      line.emplace_back(v[0], v[1]);
      plot.AddLine({{v[0], v[1] - v[2]}, {v[0], v[1] + v[2]}},
                   SvgPlot::Palette(c), 1.0);  // error bar: std
    }
    plot.AddLine(line, SvgPlot::Palette(c), 1.5, name);
    plot.AddPoints(line, SvgPlot::Palette(c), 3.0);
    ++c;
  }
  std::string id = std::string(metric) + "-vs-" + key;
  for (char& ch : id)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') ch = '-';
  return "<figure id=\"plot-" + id + "\">" + plot.ToString() +
         "<figcaption>mean ± std over " + std::to_string(plan.seeds.size()) +
         " seeds</figcaption></figure>\n";
}

// Each metric against each parameter.
std::string SweepFigures(const SweepPlan& plan,
                         const std::vector<PointSummary>& merged) {
  static const char* kMetrics[][2] = {
      {"ate_rmse_m", "ATE RMSE [m]"},
      {"registration_error_m", "registration error [m]"},
      {"final_drift_m", "final drift [m]"},
      {"runtime_s", "runtime [s]"},
      {"peak_rss_mb", "peak memory [MB]"}};
  std::string figs;
  for (size_t k = 0; k < plan.parameters.size(); ++k) {
    const ParameterAxis axis = AxisOf(plan.parameters[k]);
    for (const auto& m : kMetrics) {
      const Series series = MetricSeries(plan, k, axis, m[0], merged);
      if (!series.empty())
        figs += SeriesFigure(plan, k, axis.log, m[0], m[1], series);
    }
  }
  return figs;
}

// One row per point and backend.
std::string SweepTable(const SweepPlan& plan,
                       const std::vector<PointSummary>& merged) {
  std::string table = "<table><thead><tr><th>point</th>";
  for (const auto& p : plan.parameters) table += "<th>" + p.key + "</th>";
  table +=
      "<th>backend</th><th>runs</th><th>ATE RMSE [m]</th><th>registration "
      "[m]</th><th>runtime [s]</th><th>peak memory "
      "[MB]</th></tr></thead><tbody>\n";
  auto cell = [](const json& m, const char* k) {
    if (!m.contains(k)) return std::string("–");
    char b[64];
    std::snprintf(b, sizeof(b), "%.4g ± %.2g", m[k]["mean"].get<double>(),
                  m[k]["std"].get<double>());
    return std::string(b);
  };
  for (size_t p = 0; p < merged.size(); ++p) {
    const std::vector<size_t> vi = plan.PointValues(p);
    for (const auto& [b, m] : merged[p].summary.items()) {
      table += "<tr><td>" + PointId(p) + "</td>";
      for (size_t k = 0; k < plan.parameters.size(); ++k)
        table += "<td>" + plan.parameters[k].values[vi[k]] + "</td>";
      table += "<td>" + b + "</td><td>" +
               std::to_string(m.contains("runtime_s")
                                  ? m["runtime_s"]["runs"].get<long>()
                                  : 0) +
               "</td><td>" + cell(m, "ate_rmse_m") + "</td><td>" +
               cell(m, "registration_error_m") + "</td><td>" +
               cell(m, "runtime_s") + "</td><td>" + cell(m, "peak_rss_mb") +
               "</td></tr>\n";
    }
  }
  return table + "</tbody></table>\n";
}

}  // namespace

Status MergeSweep(const SweepPlan& plan, const std::string& out_dir) {
  std::vector<PointSummary> merged;
  Status s = ReadPoints(plan, out_dir, &merged);
  if (s.ok()) s = WriteSweepSummaries(plan, out_dir, merged);
  if (!s.ok()) return s;
  const std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta "
      "charset=\"utf-8\"><title>auvslam sweep</title>\n"
      "<style>body{font-family:sans-serif;max-width:1500px;margin:1em "
      "auto;padding:0 1em}table{border-collapse:collapse}"
      "td,th{border:1px solid #ccc;padding:3px "
      "7px;text-align:right}figure{display:inline-block;margin:8px}</style>"
      "</head><body>\n<h1>auvslam sweep</h1>\n<p>Plan <code>" +
      plan.plan_path + "</code>, " +
      (plan.scenario.empty()
           ? "dataset <code>" + plan.dataset + "</code>"
           : "scenario <code>" + plan.scenario + "</code> over " +
                 std::to_string(plan.datasets.size()) + " realisations") +
      ": " + std::to_string(plan.points()) + " points × " +
      std::to_string(plan.backends.size()) + " backends × " +
      std::to_string(plan.seeds.size()) +
      " seeds.</p>\n<h2>Metrics against parameters</h2>\n" +
      SweepFigures(plan, merged) + "<h2>Table</h2>\n" +
      SweepTable(plan, merged) + "</body></html>\n";
  return WriteFileAtomically((fs::path(out_dir) / "report.html").string(),
                             html);
}

Status EmitSlurm(const SweepPlan& plan, const std::string& out_dir,
                 const std::string& slurm_dir, const std::string& binary,
                 double max_memory_mb) {
  std::error_code ec;
  fs::create_directories(slurm_dir, ec);
  if (ec)
    return Status::RunFailed(slurm_dir + ": cannot create: " + ec.message());
  const std::string out = fs::absolute(out_dir).lexically_normal().string();
  const std::string logs = out + "/slurm-logs";
  const std::string head =
      "#!/bin/bash\n# Generated by auvslam sweep --emit-slurm from " +
      plan.plan_path + "\n";
  const std::string array =
      head + "#SBATCH --job-name=auvslam-sweep\n#SBATCH --array=0-" +
      std::to_string(plan.tasks() - 1) +
      "\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n#SBATCH --output=" +
      logs +
      "/task-%a.log\n"
      "set -euo pipefail\nexec '" +
      binary + "' sweep --plan '" + plan.plan_path + "' --out '" + out +
      "' --task \"$SLURM_ARRAY_TASK_ID\"" +
      (max_memory_mb > 0 ? " --max-memory-mb " + FormatDouble(max_memory_mb)
                         : std::string()) +
      "\n";
  const std::string merge = head +
                            "#SBATCH --job-name=auvslam-merge\n#SBATCH "
                            "--ntasks=1\n#SBATCH --output=" +
                            logs + "/merge.log\nset -euo pipefail\nexec '" +
                            binary + "' sweep --plan '" + plan.plan_path +
                            "' --out '" + out + "' --merge\n";
  const fs::path sd = fs::absolute(slurm_dir);
  const std::string submit =
      head +
      "# Submits the job array and the merge job that waits for it; prints "
      "both job ids.\n"
      "set -euo pipefail\nmkdir -p '" +
      logs +
      "'\n"
      "array=$(sbatch --parsable '" +
      (sd / "array.sbatch").string() +
      "')\n"
      "merge=$(sbatch --parsable --dependency=afterok:${array%%;*} '" +
      (sd / "merge.sbatch").string() +
      "')\necho \"array job $array, merge job $merge\"\n";
  Status s = WriteFileAtomically((sd / "array.sbatch").string(), array);
  if (s.ok()) s = WriteFileAtomically((sd / "merge.sbatch").string(), merge);
  if (s.ok()) s = WriteFileAtomically((sd / "submit.sh").string(), submit);
  if (!s.ok()) return s;
  fs::permissions(
      sd / "submit.sh",
      fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read,
      ec);
  return Status::Ok();
}

}  // namespace auvslam
