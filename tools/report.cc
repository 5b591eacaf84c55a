#include "tools/report.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "filters/kalman.h"
#include "tools/staged_output.h"
#include "tools/stats.h"
#include "tools/svg.h"

namespace auvslam {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr size_t kMaxPoints = 2000;

// Report axes: horizontal = east, vertical = north for NED datasets (x
// north, y east); x and y as they are for planar ones.
Eigen::Vector2d View(double x, double y, bool ned) {
  return ned ? Eigen::Vector2d(y, x) : Eigen::Vector2d(x, y);
}

json Curve(const std::vector<double>& t,
           const std::vector<Eigen::Vector2d>& v) {
  json a = json::array();
  const size_t step = ReportCurveStep(v.size());
  for (size_t k = 0; k < v.size(); k += step)
    a.push_back({t[k], v[k].x(), v[k].y()});
  return a;
}

// Block averages of a grid whose cell (i, j) is centred at x0 + (i + 0.5) c,
// y0 + (j + 0.5) c (BlockAverages) as report data in view axes.
json Grid(const BlockAverages& b, double x0, double y0, double cell,
          bool ned) {
  json g;
  if (b.nx <= 0 || b.ny <= 0) return g;
  const int mx = b.nx, my = b.ny;
  // View axes: for NED the horizontal axis is world y.
  const int vx = ned ? my : mx, vy = ned ? mx : my;
  json vals = json::array();
  for (int bb = 0; bb < vy; ++bb)
    for (int a = 0; a < vx; ++a) {
      const size_t k = ned ? static_cast<size_t>(a) * mx + bb
                           : static_cast<size_t>(bb) * mx + a;
      vals.push_back(b.count[k] ? json(b.sum[k] / b.count[k])
                                : json(nullptr));
    }
  const double c = cell * b.factor;
  g["x0"] = ned ? y0 : x0;
  g["y0"] = ned ? x0 : y0;
  g["cell"] = c;
  g["nx"] = vx;
  g["ny"] = vy;
  g["values"] = std::move(vals);
  return g;
}

// A grid (cell (i, j) centred at x0 + (i + 0.5) c, y0 + (j + 0.5) c, values
// row-major by j) as report data in view axes, block-averaged to at most
// kReportGridBlocks per side.
json Grid(const std::vector<float>& values, int nx, int ny, double x0,
          double y0, double cell, bool ned) {
  if (nx <= 0 || ny <= 0) return json();
  BlockAverages b;
  b.Reset(nx, ny, kReportGridBlocks);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      b.Add(i, j, values[static_cast<size_t>(j) * nx + i]);
  return Grid(b, x0, y0, cell, ned);
}

// A registration result's depth or error grid as report data: its block
// averages when it kept them instead of the grid.
json Grid(const RegistrationErrorResult& r, const std::vector<float>& values,
          const BlockAverages& blocks, bool ned) {
  if (values.empty() && blocks.nx > 0)
    return Grid(blocks, r.x0_m, r.y0_m, r.cell_m, ned);
  return Grid(values, r.nx, r.ny, r.x0_m, r.y0_m, r.cell_m, ned);
}

std::vector<Eigen::Vector2d> Points(const json& curve, int a = 1, int b = 2) {
  std::vector<Eigen::Vector2d> p;
  for (const json& r : curve)
    p.emplace_back(r[a].get<double>(), r[b].get<double>());
  return p;
}

void Extend(const std::vector<Eigen::Vector2d>& p, double* x0, double* x1,
            double* y0, double* y1) {
  for (const auto& v : p) {
    *x0 = std::min(*x0, v.x()), *x1 = std::max(*x1, v.x());
    *y0 = std::min(*y0, v.y()), *y1 = std::max(*y1, v.y());
  }
}

std::string Figure(const std::string& id, const std::string& caption,
                   const std::string& svg) {
  return "<figure id=\"plot-" + id + "\">" + svg + "<figcaption>" +
         Escape(caption) + "</figcaption></figure>\n";
}

std::string HeatmapFigure(const std::string& id, const std::string& title,
                          const json& g, const std::string& unit,
                          const std::string& caption,
                          const json& overlay = json()) {
  std::vector<double> v, finite;
  for (const json& x : g["values"]) {
    v.push_back(x.is_null() ? std::numeric_limits<double>::quiet_NaN()
                            : x.get<double>());
    if (!x.is_null()) finite.push_back(v.back());
  }
  // Colour range: 2nd to 98th percentile (outlier soundings do not wash
  // the map out); errors start at 0.
  double lo = 0, hi = 1;
  if (!finite.empty()) {
    std::sort(finite.begin(), finite.end());
    lo = finite[static_cast<size_t>(0.02 * (finite.size() - 1))];
    hi = finite[static_cast<size_t>(0.98 * (finite.size() - 1))];
  }
  if (unit == "m error") lo = 0;
  if (!(hi > lo)) hi = lo + 1e-3;
  const int nx = g["nx"], ny = g["ny"];
  const double x0 = g["x0"], y0 = g["y0"], c = g["cell"];
  SvgPlot p(520, 440, title);
  p.SetRange(x0, x0 + nx * c, y0, y0 + ny * c, true);
  p.SetLabels("east [m]", "north [m]");
  p.AddHeatmap(v, nx, ny, x0, x0 + nx * c, y0, y0 + ny * c, lo, hi,
               unit == "m error" ? "m" : unit);
  if (!overlay.is_null()) p.AddLine(Points(overlay), "#ffffff", 0.8);
  return Figure(id, caption, p.ToString());
}

// Column means of consecutive entries in bins (at least 10 per bin, at
// most 500 bins), each followed by the bin's entry count.
template <size_t N>
json BinnedSeries(const std::vector<std::array<double, N>>& series) {
  const size_t step = std::max<size_t>(10, (series.size() + 499) / 500);
  json a = json::array();
  for (size_t k = 0; k < series.size(); k += step) {
    const size_t end = std::min(series.size(), k + step);
    std::array<double, N> sum{};
    for (size_t i = k; i < end; ++i)
      for (size_t c = 0; c < N; ++c) sum[c] += series[i][c];
    json row = json::array();
    for (size_t c = 0; c < N; ++c) row.push_back(sum[c] / (end - k));
    row.push_back(end - k);
    a.push_back(row);
  }
  return a;
}

}  // namespace

// Iceberg runs: the ice's velocity and yaw rate over time, rows [t, u, v,
// r, su, sv, sr] (m/s, deg/h; s: the cloud's spread) followed by the
// truth's [u, v, r] when the dataset has ice truth, and the keel in the
// ice frame (the soundings placed by the ice-frame trajectory).
json IceReportData(const RunOutcome& out, bool ned) {
  const IceEstimate& ice = *out.result.ice;
  constexpr double kDegPerHour = 180 / M_PI * 3600;
  const size_t n = ice.samples.size();
  const bool truth = out.ice_truth_at_samples.size() == n;
  const size_t step = std::max<size_t>(1, (n + kMaxPoints - 1) / kMaxPoints);
  json d, rows = json::array();
  for (size_t k = 0; k < n; k += step) {
    const IceEstimateSample& s = ice.samples[k];
    json row = {s.t.seconds(),
                s.velocity(0),
                s.velocity(1),
                s.velocity(2) * kDegPerHour,
                s.velocity_std(0),
                s.velocity_std(1),
                s.velocity_std(2) * kDegPerHour};
    if (truth) {
      const Eigen::Vector3d& v = out.ice_truth_at_samples[k].ice_velocity;
      row.push_back(v(0));
      row.push_back(v(1));
      row.push_back(v(2) * kDegPerHour);
    }
    rows.push_back(row);
  }
  d["over_time"] = rows;
  if (out.keel_registration) {
    const RegistrationErrorResult& r = *out.keel_registration;
    d["keel_map"] = Grid(r, r.depth_m, r.depth_blocks, ned);
    d["keel_error_m"] = r.mean_m;
  }
  return d;
}

size_t ReportCurveStep(size_t points) {
  return std::max<size_t>(1, (points + kMaxPoints - 1) / kMaxPoints);
}

json ReportData(const RunOutcome& out) {
  const bool ned = out.world_frame != "planar";
  json d;
  d["world_frame"] = out.world_frame;
  {
    std::vector<double> t;
    std::vector<Eigen::Vector2d> v;
    for (const StampedPose& p : out.result.trajectory) {
      t.push_back(p.t.seconds());
      v.push_back(
          View(p.pose.translation().x(), p.pose.translation().y(), ned));
    }
    d["trajectory"] = Curve(t, v);
  }
  if (out.has_reference) {
    std::vector<double> t;
    std::vector<Eigen::Vector2d> v;
    for (const GroundTruthPose& p : out.reference) {
      t.push_back(p.t.seconds());
      v.push_back(View(p.position_m.x(), p.position_m.y(), ned));
    }
    d["reference"] = Curve(t, v);
    std::vector<Eigen::Vector2d> e;
    for (size_t k = 0; k < out.metrics.times_s.size(); ++k)
      e.emplace_back(out.metrics.errors_m[k], 0);
    json a = json::array();
    const size_t step =
        std::max<size_t>(1, (e.size() + kMaxPoints - 1) / kMaxPoints);
    for (size_t k = 0; k < e.size(); k += step)
      a.push_back({out.metrics.times_s[k], out.metrics.errors_m[k]});
    d["error_over_time"] = a;
    // NEES at the same downsampled times (null where it has none).
    if (out.metrics.nees.size() == e.size()) {
      json n = json::array();
      for (size_t k = 0; k < e.size(); k += step)
        n.push_back({out.metrics.times_s[k], std::isfinite(out.metrics.nees[k])
                                                 ? json(out.metrics.nees[k])
                                                 : json()});
      d["nees_over_time"] = n;
    }
  }
  // NIS / dof ([mean time, mean NIS / dof, updates in the bin]) and the
  // particle filters' ESS / N and resampling rate ([mean time, mean ESS / N,
  // fraction that resampled, weightings]) in bins of consecutive entries.
  if (!out.result.nis_over_time.empty())
    d["nis_over_time"] = BinnedSeries(out.result.nis_over_time);
  if (!out.result.ess_over_time.empty())
    d["ess_over_time"] = BinnedSeries(out.result.ess_over_time);
  if (out.registration) {
    const RegistrationErrorResult& r = *out.registration;
    json reg;
    reg["error_map"] = Grid(r, r.cell_error_m, r.cell_error_blocks, ned);
    reg["depth_map"] = Grid(r, r.depth_m, r.depth_blocks, ned);
    // Histogram of the cell errors, 0.02 m bins up to 2 m (last bin: beyond).
    std::vector<int> h(100, 0);
    for (double e : r.errors_m) ++h[std::min(99, static_cast<int>(e / 0.02))];
    reg["histogram_bin_m"] = 0.02;
    reg["histogram"] = h;
    reg["mean_m"] = r.mean_m;
    d["registration"] = reg;
  }
  if (out.result.map && out.result.map->nx > 0) {
    const GridMap& m = *out.result.map;
    std::vector<float> v(m.values.begin(), m.values.end());
    json g = Grid(v, m.nx, m.ny, m.x0_m - m.cell_m / 2, m.y0_m - m.cell_m / 2,
                  m.cell_m, ned);
    g["kind"] = m.kind;
    d["map"] = g;
  }
  if (out.result.ice) d["ice"] = IceReportData(out, ned);
  if (!out.result.clouds.empty()) {
    json clouds = json::array();
    const size_t n = out.result.clouds.size();
    const size_t step = std::max<size_t>(1, (n + 7) / 8);
    // Each particle's offset from the ground truth at the snapshot (from the
    // cloud's mean without a reference): the spread and bias the filter
    // carries, at a scale where they are visible.
    for (size_t k = 0; k < n; k += step) {
      const CloudSnapshot& c = out.result.clouds[k];
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (const auto& x : c.xy) centre += x.cast<double>();
      centre /= std::max<size_t>(1, c.xy.size());
      bool from_truth = false;
      if (out.has_reference && k < out.reference_at_clouds.size()) {
        const GroundTruthPose* it = &out.reference_at_clouds[k];
        if (std::fabs((it->t - c.t).seconds()) < 0.5)
          centre = it->position_m.head<2>(), from_truth = true;
      }
      json pts = json::array();
      const size_t s = std::max<size_t>(1, (c.xy.size() + 399) / 400);
      for (size_t i = 0; i < c.xy.size(); i += s) {
        const Eigen::Vector2d v =
            View(c.xy[i].x() - centre.x(), c.xy[i].y() - centre.y(), ned);
        pts.push_back({v.x(), v.y()});
      }
      clouds.push_back(
          {{"t", c.t.seconds()}, {"offsets", pts}, {"from_truth", from_truth}});
    }
    d["clouds"] = clouds;
  }
  return d;
}

namespace {

// "seed-K" directories hold runs; "dataset-D" directories hold the runs on
// realisation D. A run stopped early ("seed-K.partial") does not count.
bool IsRunDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && fs::exists(p / "metrics.json", ec) &&
         !IsPartialOutputDir(p);
}

// Realisations in numeric order when both are numbers, else by text.
bool RealisationLess(const std::string& a, const std::string& b) {
  const bool na = !a.empty() && a.find_first_not_of("0123456789") == a.npos;
  const bool nb = !b.empty() && b.find_first_not_of("0123456789") == b.npos;
  if (na && nb && a.size() != b.size()) return a.size() < b.size();
  return a < b;
}

}  // namespace

Status ReadRuns(const std::string& runs_dir, std::vector<RunRecord>* runs) {
  runs->clear();
  std::error_code ec;
  if (!fs::is_directory(runs_dir, ec))
    return Status::InvalidInput(runs_dir + ": no run directories");
  std::vector<std::pair<fs::path, std::string>> dirs;  // run, realisation
  const std::string prefix = "dataset-";
  for (const auto& b : fs::directory_iterator(runs_dir, ec)) {
    if (!b.is_directory()) continue;
    for (const auto& r : fs::directory_iterator(b.path(), ec)) {
      const std::string name = r.path().filename().string();
      if (IsRunDir(r.path())) {
        dirs.push_back({r.path(), ""});
      } else if (r.is_directory() && name.rfind(prefix, 0) == 0) {
        for (const auto& k : fs::directory_iterator(r.path(), ec))
          if (IsRunDir(k.path()))
            dirs.push_back({k.path(), name.substr(prefix.size())});
      }
    }
  }
  std::sort(dirs.begin(), dirs.end());
  for (const auto& [d, realisation] : dirs) {
    RunRecord rec;
    rec.dir = d.string();
    rec.realisation = realisation;
    std::ifstream m(d / "metrics.json");
    try {
      rec.metrics = json::parse(m);
      std::ifstream p(d / "report_data.json");
      if (p) rec.plots = json::parse(p);
    } catch (const std::exception& e) {
      return Status::InvalidInput(rec.dir +
                                  ": unreadable run files: " + e.what());
    }
    const fs::path backend_dir =
        realisation.empty() ? d.parent_path() : d.parent_path().parent_path();
    rec.backend = rec.metrics.value("backend", backend_dir.filename().string());
    rec.seed = rec.metrics.value("seed", int64_t{0});
    runs->push_back(std::move(rec));
  }
  std::stable_sort(runs->begin(), runs->end(),
                   [](const RunRecord& a, const RunRecord& b) {
                     if (a.backend != b.backend) return a.backend < b.backend;
                     if (a.realisation != b.realisation)
                       return RealisationLess(a.realisation, b.realisation);
                     return a.seed < b.seed;
                   });
  return Status::Ok();
}

MetricSense SenseOf(const std::string& m) {
  auto starts = [&](const char* p) { return m.rfind(p, 0) == 0; };
  auto has = [&](const char* p) { return m.find(p) != std::string::npos; };
  auto ends = [&](const std::string& p) {
    return m.size() >= p.size() &&
           m.compare(m.size() - p.size(), p.npos, p) == 0;
  };
  if (m == "nees_mean" || ends("_per_dof_mean"))
    return MetricSense::kConsistency;
  if (starts("ate_") || starts("rpe_") || starts("final_drift_") ||
      starts("time_") || starts("peak_rss") || has("rmse") ||
      has("registration_error") || m == "runtime_s")
    return MetricSense::kLowerIsBetter;
  return MetricSense::kNone;
}

double ConsistencyTarget(const std::string& metric) {
  return metric == "nees_mean" ? 2.0 : 1.0;
}

namespace {

// backend -> metric -> unit -> the values of the backend's runs on it.
using UnitValues =
    std::map<std::string,
             std::map<std::string, std::map<std::string, std::vector<double>>>>;

// The summary's units: realisations when the runs span >= 2, else seeds.
bool PairByRealisation(const std::vector<RunRecord>& runs) {
  std::set<std::string> r;
  for (const RunRecord& x : runs) r.insert(x.realisation);
  return r.size() >= 2;
}

UnitValues GroupByUnit(const std::vector<RunRecord>& runs) {
  const bool by_realisation = PairByRealisation(runs);
  UnitValues u;
  for (const RunRecord& r : runs) {
    const std::string unit =
        by_realisation ? r.realisation : std::to_string(r.seed);
    for (const auto& [k, v] : r.metrics.items())
      if (v.is_number() && k != "seed")
        u[r.backend][k][unit].push_back(v.get<double>());
  }
  return u;
}

// The paired comparison of `mine` against `theirs` (unit -> runs' values)
// on their common units; null when there are none.
json PairedEntry(const std::string& metric,
                 const std::map<std::string, std::vector<double>>& mine,
                 const std::map<std::string, std::vector<double>>& theirs,
                 bool by_realisation) {
  const MetricSense sense = SenseOf(metric);
  auto value = [&](const std::vector<double>& runs) {
    const double x = Mean(runs);
    if (sense != MetricSense::kConsistency) return x;
    return std::fabs(std::log(std::max(x, 1e-300) / ConsistencyTarget(metric)));
  };
  std::vector<double> a, b;
  for (const auto& [unit, v] : mine) {
    auto it = theirs.find(unit);
    if (it == theirs.end()) continue;
    a.push_back(value(v));
    b.push_back(value(it->second));
  }
  if (a.empty()) return json();
  const std::vector<double> d = PairedDifferences(a, b);
  json e = {{"median_difference", Median(d)},
            {"wilcoxon_p", WilcoxonSignedRank(d).p},
            {"n", a.size()},
            {"pairs_of", by_realisation ? "realisations" : "seeds"}};
  if (sense != MetricSense::kNone) e["win_fraction"] = WinFraction(a, b);
  if (sense == MetricSense::kConsistency)
    e["compared"] = "|ln(" + metric + " / " +
                    FormatNumber(ConsistencyTarget(metric)) + ")|";
  return e;
}

}  // namespace

json Summarize(const std::vector<RunRecord>& runs) {
  const bool by_realisation = PairByRealisation(runs);
  const UnitValues u = GroupByUnit(runs);
  json s = json::object();
  for (const auto& [backend, metrics] : u)
    for (const auto& [name, units] : metrics) {
      std::vector<double> x;
      size_t nruns = 0;
      for (const auto& [unit, v] : units)
        x.push_back(Mean(v)), nruns += v.size();
      const Interval ci = BootstrapMeanCi95(x, kSummaryBootstrapSeed);
      json e = {{"mean", Mean(x)},     {"median", Median(x)},
                {"std", SampleStd(x)}, {"ci95", {ci.lo, ci.hi}},
                {"n", x.size()},       {"runs", nruns}};
      json paired = json::object();
      for (const auto& [other, om] : u) {
        if (other == backend || !om.count(name)) continue;
        json p = PairedEntry(name, units, om.at(name), by_realisation);
        if (!p.is_null()) paired[other] = std::move(p);
      }
      if (!paired.empty()) e["paired"] = std::move(paired);
      s[backend][name] = std::move(e);
    }
  return s;
}

std::string SummaryCsvHeader() {
  return "backend,metric,mean,std,runs,median,ci95_lo,ci95_hi,n";
}

std::string SummaryCsv(const json& summary) {
  std::string csv = SummaryCsvHeader() + "\n";
  for (const auto& [backend, metrics] : summary.items())
    for (const auto& [name, v] : metrics.items()) {
      std::ostringstream line;
      line.precision(17);
      line << backend << ',' << name << ',' << v["mean"].get<double>() << ','
           << v["std"].get<double>() << ',' << v["runs"].get<long>() << ','
           << v["median"].get<double>() << ',' << v["ci95"][0].get<double>()
           << ',' << v["ci95"][1].get<double>() << ',' << v["n"].get<long>()
           << '\n';
      csv += line.str();
    }
  return csv;
}

std::string FormatNumber(double v, double scale, int digits) {
  if (!std::isfinite(v)) return "–";
  if (v == 0 || std::fabs(v) <= 1e-9 * std::fabs(scale)) return "0";
  char b[64];
  std::snprintf(b, sizeof(b), "%.*g", digits, v);
  // Whole numbers instead of "1e+02" (also when rounding reaches 10^digits).
  if (std::strstr(b, "e+") && std::fabs(v) < 1e15)
    std::snprintf(b, sizeof(b), "%.0f", v);
  return b;
}

namespace {

// "< 0.001" or two significant digits.
std::string FormatP(double p) {
  return p < 0.001 ? "< 0.001" : FormatNumber(p, 0, 2);
}

// The verdict of one paired entry against `baseline` at p < 0.05.
std::string Verdict(const json& e, const std::string& baseline) {
  const double p =
      e["wilcoxon_p"].is_number() ? e["wilcoxon_p"].get<double>() : 1.0;
  if (!(p < 0.05)) return "not significantly different from " + baseline;
  if (!e.contains("win_fraction"))
    return "significantly different from " + baseline;
  const double md = e["median_difference"].get<double>();
  const double wf = e["win_fraction"].get<double>();
  const int dir = md < 0 ? 1 : md > 0 ? -1 : wf > 0.5 ? 1 : wf < 0.5 ? -1 : 0;
  if (dir == 0) return "not significantly different from " + baseline;
  return (dir > 0 ? "better than " : "worse than ") + baseline;
}

const json* PairedWith(const json& summary, const std::string& backend,
                       const std::string& metric, const std::string& other) {
  if (!summary.contains(backend) || !summary[backend].contains(metric))
    return nullptr;
  const json& m = summary[backend][metric];
  if (!m.contains("paired") || !m["paired"].contains(other)) return nullptr;
  return &m["paired"][other];
}

}  // namespace

std::string VerdictLines(const json& summary, const std::string& metric,
                         const std::string& baseline) {
  std::string out;
  for (const auto& [b, _] : summary.items()) {
    if (b == baseline) continue;
    char name[64];
    std::snprintf(name, sizeof(name), "%-16s ", b.c_str());
    const json* e = PairedWith(summary, b, metric, baseline);
    if (!e) {
      out += name + std::string("no paired runs with ") + baseline + "\n";
      continue;
    }
    std::string line = name + Verdict(*e, baseline) +
                       " (p = " + FormatP((*e)["wilcoxon_p"].get<double>()) +
                       "; median difference " +
                       FormatNumber((*e)["median_difference"].get<double>());
    if (e->contains("win_fraction"))
      line += "; wins " +
              FormatNumber(100 * (*e)["win_fraction"].get<double>(), 0, 2) +
              " %";
    line += "; " + std::to_string((*e)["n"].get<long>()) + " " +
            (*e)["pairs_of"].get<std::string>() + ")";
    out += line + "\n";
  }
  return out;
}

namespace {

// What every part of the comparison report reads: the backends (summary
// order, which fixes their colours), the first run (lowest seed) of each,
// and the summary.
struct ReportView {
  std::vector<std::string> backends;
  std::map<std::string, const RunRecord*> first;
  const json& summary;
  bool by_realisation;
  UnitValues units;  // the summary's sample: per backend, metric and unit

  ReportView(const std::vector<RunRecord>& runs, const json& s)
      : summary(s),
        by_realisation(PairByRealisation(runs)),
        units(GroupByUnit(runs)) {
    for (const auto& [b, _] : summary.items()) backends.push_back(b);
    for (const RunRecord& r : runs)
      if (!first.count(r.backend)) first[r.backend] = &r;
  }
  std::string Colour(const std::string& b) const {
    return SvgPlot::Palette(static_cast<int>(
        std::find(backends.begin(), backends.end(), b) - backends.begin()));
  }
  double Mean(const std::string& b, const char* m) const {
    return summary[b].contains(m) ? summary[b][m]["mean"].get<double>()
                                  : std::numeric_limits<double>::quiet_NaN();
  }
  double Std(const std::string& b, const char* m) const {
    return summary[b].contains(m) ? summary[b][m]["std"].get<double>() : 0.0;
  }
  // One value per unit (the mean of the backend's runs on it).
  std::vector<double> Sample(const std::string& b, const char* m) const {
    std::vector<double> x;
    auto it = units.find(b);
    if (it == units.end() || !it->second.count(m)) return x;
    for (const auto& [unit, runs] : it->second.at(m))
      x.push_back(auvslam::Mean(runs));
    return x;
  }
  size_t NumUnits() const {
    std::set<std::string> all;
    for (const auto& [b, metrics] : units)
      for (const auto& [m, u] : metrics)
        for (const auto& [unit, runs] : u) all.insert(unit);
    return all.size();
  }
  std::string UnitName() const {
    return by_realisation ? "realisation" : "filter seed";
  }
};

// 1. Trajectories over the reference.
std::string TrajectoriesFigure(const ReportView& v) {
  json reference;
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("reference")) reference = r->plots["reference"];
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  SvgPlot p(720, 560, "Trajectories (first run of each backend)");
  if (!reference.is_null()) Extend(Points(reference), &x0, &x1, &y0, &y1);
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("trajectory"))
      Extend(Points(r->plots["trajectory"]), &x0, &x1, &y0, &y1);
  if (!(x1 > x0)) return "";
  const double m = 0.05 * std::max(x1 - x0, y1 - y0);
  p.SetRange(x0 - m, x1 + m, y0 - m, y1 + m, true);
  p.SetLabels("east [m]", "north [m]");
  if (!reference.is_null())
    p.AddLine(Points(reference), "#000000", 2.5, "ground truth", true);
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("trajectory"))
      p.AddLine(Points(r->plots["trajectory"]), v.Colour(b), 1.2, b);
  return Figure("trajectories",
                "Estimated trajectories over the ground truth (dashed).",
                p.ToString());
}

// 2. Error over time.
std::string ErrorOverTimeFigure(const ReportView& v) {
  SvgPlot p(720, 360, "Position error over time (first run, unaligned)");
  double t0 = 1e300, t1 = -1e300, e1 = 0;
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("error_over_time"))
      for (const json& x : r->plots["error_over_time"]) {
        t0 = std::min(t0, x[0].get<double>()),
        t1 = std::max(t1, x[0].get<double>());
        e1 = std::max(e1, x[1].get<double>());
      }
  if (!(t1 > t0)) return "";
  p.SetRange(t0, t1, 0, e1 * 1.05 + 1e-9);
  p.SetLabels("time [s]", "error [m]");
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("error_over_time"))
      p.AddLine(Points(r->plots["error_over_time"], 0, 1), v.Colour(b), 1.2, b);
  return Figure("error-over-time",
                "Horizontal position error against the ground truth.",
                p.ToString());
}

// 2b. The NEES of each backend averaged over its runs (those sampled at the
// first run's times: the realisations of one scenario, or filter seeds),
// against time on a log10 axis, with the two-sided 95 % band of such an
// average for a consistent estimator (ChiSquareMeanBounds95, 2 dof).
std::string NeesOverTimeFigure(const ReportView& v,
                               const std::vector<RunRecord>& runs) {
  std::map<std::string, std::vector<const json*>> by_backend;
  for (const RunRecord& r : runs)
    if (r.plots.contains("nees_over_time"))
      by_backend[r.backend].push_back(&r.plots["nees_over_time"]);
  if (by_backend.empty()) return "";
  SvgPlot p(720, 360, "NEES over time (mean over runs, log10 axis)");
  double t0 = 1e300, t1 = -1e300, y0 = std::log10(0.02), y1 = std::log10(20.0);
  int n_min = std::numeric_limits<int>::max();
  std::map<std::string, std::vector<Eigen::Vector2d>> curves;
  for (const auto& [b, series] : by_backend) {
    const json& first = *series.front();
    std::vector<const json*> same;
    for (const json* s : series)
      if (s->size() == first.size() &&
          std::abs((*s)[0][0].get<double>() - first[0][0].get<double>()) <
              1e-6 &&
          std::abs(s->back()[0].get<double>() - first.back()[0].get<double>()) <
              1e-6)
        same.push_back(s);
    n_min = std::min<int>(n_min, same.size());
    for (size_t k = 0; k < first.size(); ++k) {
      double sum = 0;
      int n = 0;
      for (const json* s : same)
        if (!(*s)[k][1].is_null()) sum += (*s)[k][1].get<double>(), ++n;
      if (n == 0) continue;
      const double t = first[k][0].get<double>(),
                   y = std::log10(std::max(sum / n, 1e-6));
      curves[b].emplace_back(t, y);
      t0 = std::min(t0, t), t1 = std::max(t1, t);
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  }
  if (!(t1 > t0)) return "";
  p.SetRange(t0, t1, y0 - 0.1, y1 + 0.1);
  p.SetLabels("time [s]", "log10 NEES (2 dof)");
  double lo, hi;
  ChiSquareMeanBounds95(2, n_min, &lo, &hi);
  for (double y : {lo, hi})
    p.AddLine({{t0, std::log10(y)}, {t1, std::log10(y)}}, "#444", 1.0,
              y == hi ? "95 % band, " + std::to_string(n_min) + " runs" : "",
              true);
  for (const auto& [b, c] : curves) p.AddLine(c, v.Colour(b), 1.2, b);
  return Figure("nees-over-time",
                "Normalised estimation error squared of the horizontal "
                "position, averaged over each backend's runs at each time; "
                "dashed: the two-sided 95 % band of that average for a "
                "consistent estimator (chi-square, 2 dof, " +
                    std::to_string(n_min) +
                    " runs). Above the band: overconfident.",
                p.ToString());
}

// 2c. NIS / dof of the first run of each backend that reports it, averaged
// over bins of consecutive updates, on a log10 axis, with the two-sided
// 95 % band of a bin mean of 1-dof updates (the widest for a bin of that
// size; ChiSquareMeanBounds95).
std::string NisOverTimeFigure(const ReportView& v) {
  double t0 = 1e300, t1 = -1e300, y0 = std::log10(0.2), y1 = std::log10(5.0);
  long bin = std::numeric_limits<long>::max();
  std::map<std::string, std::vector<Eigen::Vector2d>> curves;
  for (const auto& [b, r] : v.first) {
    if (!r->plots.contains("nis_over_time")) continue;
    for (const json& x : r->plots["nis_over_time"]) {
      const double t = x[0].get<double>(),
                   y = std::log10(std::max(x[1].get<double>(), 1e-6));
      curves[b].emplace_back(t, y);
      bin = std::min(bin, x[2].get<long>());
      t0 = std::min(t0, t), t1 = std::max(t1, t);
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  }
  if (curves.empty() || !(t1 > t0)) return "";
  SvgPlot p(720, 360, "NIS / dof over time (first run, log10 axis)");
  p.SetLabels("time [s]", "log10 NIS / dof");
  double lo, hi;
  ChiSquareMeanBounds95(1, bin, &lo, &hi);
  p.SetRange(t0, t1, std::min(y0, std::log10(lo)) - 0.1,
             std::max(y1, std::log10(hi)) + 0.1);
  for (double y : {lo, hi})
    p.AddLine({{t0, std::log10(y)}, {t1, std::log10(y)}}, "#444", 1.0,
              y == hi ? "95 % band" : "", true);
  for (const auto& [b, c] : curves) p.AddLine(c, v.Colour(b), 1.2, b);
  return Figure("nis-over-time",
                "Normalised innovation squared per degree of freedom of the "
                "measurement updates (fixes, ranges, constraints), averaged "
                "over bins of " +
                    std::to_string(bin) +
                    " or more consecutive updates; dashed: the two-sided "
                    "95 % band of such a bin mean (chi-square, 1 dof). Above "
                    "the band the filter is surprised by its measurements.",
                p.ToString());
}

// 2d. The particle filters' effective sample size / N (solid) and the
// fraction of weightings that resampled (dashed), over bins of consecutive
// weightings of each backend's first run.
std::string EssOverTimeFigure(const ReportView& v) {
  double t0 = 1e300, t1 = -1e300;
  long bin = std::numeric_limits<long>::max();
  std::map<std::string, std::array<std::vector<Eigen::Vector2d>, 2>> curves;
  for (const auto& [b, r] : v.first) {
    if (!r->plots.contains("ess_over_time")) continue;
    for (const json& x : r->plots["ess_over_time"]) {
      const double t = x[0].get<double>();
      curves[b][0].emplace_back(t, x[1].get<double>());
      curves[b][1].emplace_back(t, x[2].get<double>());
      bin = std::min(bin, x[3].get<long>());
      t0 = std::min(t0, t), t1 = std::max(t1, t);
    }
  }
  if (curves.empty() || !(t1 > t0)) return "";
  SvgPlot p(720, 360, "Effective sample size and resampling (first run)");
  p.SetLabels("time [s]", "ESS / N; resampled fraction");
  p.SetRange(t0, t1, 0, 1.05);
  for (const auto& [b, c] : curves) {
    p.AddLine(c[0], v.Colour(b), 1.2, b + " ESS / N");
    p.AddLine(c[1], v.Colour(b), 1.0, b + " resampled", true);
  }
  return Figure("ess-over-time",
                "Effective sample size over the number of particles before "
                "each weighting's resampling decision (solid) and the "
                "fraction of weightings that resampled (dashed), averaged "
                "over bins of " +
                    std::to_string(bin) +
                    " or more consecutive weightings. A cloud resampled at "
                    "almost every weighting has collapsed: its spread no "
                    "longer covers the drift.",
                p.ToString());
}

// 3. One bar per backend: the metric's mean, error bar = std over units.
std::string BarsFigure(const ReportView& v, const char* metric,
                       const std::string& id, const std::string& title,
                       const std::string& unit, const std::string& caption) {
  std::vector<double> mean, err;
  std::vector<std::string> labels;
  for (const std::string& b : v.backends)
    if (std::isfinite(v.Mean(b, metric)))
      mean.push_back(v.Mean(b, metric)), err.push_back(v.Std(b, metric)),
          labels.push_back(b);
  if (mean.empty()) return "";
  SvgPlot p(560, 340, title);
  p.SetLabels("", unit);
  p.AddBars(mean, labels, "#1f77b4", err);
  return Figure(id, caption, p.ToString());
}

// 3b. Box plot of a metric over the units, one box per backend: quartiles
// (Quantile), median line, whiskers to the furthest value within 1.5 IQR of
// the box (Tukey), every unit's value as a point. `expected` (if finite):
// a dashed reference line; `log10_axis`: values drawn as log10.
std::string BoxFigure(
    const ReportView& v, const char* metric, const std::string& id,
    const std::string& title, const std::string& unit,
    const std::string& caption,
    double expected = std::numeric_limits<double>::quiet_NaN(),
    bool log10_axis = false) {
  auto axis = [&](double x) {
    return log10_axis ? std::log10(std::max(x, 1e-12)) : x;
  };
  const double ey = axis(expected);
  std::vector<std::string> labels;
  std::vector<std::vector<double>> samples;
  double lo = std::isfinite(ey) ? ey : 1e300;
  double hi = std::isfinite(ey) ? ey : -1e300;
  for (const std::string& b : v.backends) {
    std::vector<double> x = v.Sample(b, metric);
    if (x.empty()) continue;
    for (double& e : x) e = axis(e);
    for (double e : x) lo = std::min(lo, e), hi = std::max(hi, e);
    labels.push_back(b);
    samples.push_back(std::move(x));
  }
  if (samples.empty()) return "";
  const double m = hi > lo ? 0.08 * (hi - lo) : 0.05 * std::fabs(hi) + 1e-3;
  const int n = static_cast<int>(samples.size());
  SvgPlot p(120 + 90 * n, 340, title);
  p.SetRange(-0.5, n - 0.5, lo - m, hi + m);
  p.SetCategories(labels);
  p.SetLabels("", unit);
  using P = Eigen::Vector2d;
  for (int k = 0; k < n; ++k) {
    const std::vector<double>& x = samples[k];
    const std::string c = v.Colour(labels[k]);
    const double q1 = Quantile(x, 0.25), q2 = Quantile(x, 0.5),
                 q3 = Quantile(x, 0.75), fence = 1.5 * (q3 - q1);
    double w0 = q1, w1 = q3;
    for (double e : x) {
      if (e >= q1 - fence) w0 = std::min(w0, e);
      if (e <= q3 + fence) w1 = std::max(w1, e);
    }
    p.AddLine({P(k - 0.3, q1), P(k + 0.3, q1), P(k + 0.3, q3), P(k - 0.3, q3),
               P(k - 0.3, q1)},
              c, 1.5);
    p.AddLine({P(k - 0.3, q2), P(k + 0.3, q2)}, c, 3.0);
    p.AddLine({P(k, q3), P(k, w1)}, c, 1.2);
    p.AddLine({P(k, q1), P(k, w0)}, c, 1.2);
    p.AddLine({P(k - 0.12, w1), P(k + 0.12, w1)}, c, 1.2);
    p.AddLine({P(k - 0.12, w0), P(k + 0.12, w0)}, c, 1.2);
    std::vector<P> pts;
    for (size_t i = 0; i < x.size(); ++i)
      pts.emplace_back(k - 0.2 + 0.4 * (i + 0.5) / x.size(), x[i]);
    p.AddPoints(pts, c + "b0", 2.5);
  }
  if (std::isfinite(ey))
    p.AddLine({P(-0.5, ey), P(n - 0.5, ey)}, "#000000", 1.0,
              "expected " + FormatNumber(expected), true);
  return Figure(id,
                caption + " One point per " + v.UnitName() +
                    (v.by_realisation ? " (mean over its filter seeds)" : "") +
                    "; box: quartiles and median, whiskers: 1.5 IQR.",
                p.ToString());
}

// Distributions of the key metrics, runtime and memory.
std::string MetricPlots(const ReportView& v) {
  return BoxFigure(v, "ate_rmse_m", "ate", "ATE RMSE", "m",
                   "Absolute trajectory error (unaligned).") +
         BoxFigure(v, "registration_error_m", "registration",
                   "Map registration error", "m",
                   "Mean registration error of the bathymetry georeferenced "
                   "with each trajectory (Barkby et al. 2012 §3.8).") +
         BoxFigure(v, "final_drift_m", "drift", "Final drift", "m",
                   "Horizontal position error at the end of the mission.") +
         BoxFigure(v, "nees_mean", "nees", "Mean NEES (log axis)",
                   "log10 mean NEES (2 dof)",
                   "Mean NEES of the horizontal position on a log10 axis; a "
                   "consistent filter has mean 2 (dashed).",
                   2.0, true) +
         BarsFigure(v, "runtime_s", "runtime", "Runtime", "s",
                    "Wall-clock time per run (frontend + backend), mean ± "
                    "std.") +
         BarsFigure(
             v, "peak_rss_mb", "memory", "Peak memory", "MB",
             "Peak resident memory per run (each run in its own process), "
             "mean ± std.");
}

// 4. Registration-error histograms.
std::string RegistrationHistogramFigure(const ReportView& v) {
  SvgPlot p(720, 340, "Registration error histogram (first run)");
  double hmax = 0;
  std::vector<std::pair<std::string, std::vector<Eigen::Vector2d>>> curves;
  for (const auto& [b, r] : v.first) {
    if (!r->plots.contains("registration")) continue;
    const json& reg = r->plots["registration"];
    const double bin = reg["histogram_bin_m"];
    std::vector<Eigen::Vector2d> c;
    double total = 0;
    for (const json& x : reg["histogram"]) total += x.get<double>();
    int k = 0;
    for (const json& x : reg["histogram"]) {
      c.emplace_back((k++ + 0.5) * bin,
                     total > 0 ? x.get<double>() / total : 0);
      hmax = std::max(hmax, c.back().y());
    }
    curves.push_back({b, c});
  }
  if (curves.empty()) return "";
  p.SetRange(0, 1.0, 0, hmax * 1.05 + 1e-9);
  p.SetLabels("cell registration error [m]", "fraction of cells");
  for (const auto& [b, c] : curves) p.AddLine(c, v.Colour(b), 1.5, b);
  return Figure("registration-histogram",
                "Distribution of the per-cell registration errors (Barkby et "
                "al. 2012 Fig. 8).",
                p.ToString());
}

// 4b. Position-error histograms (all matched poses of the first run).
std::string ErrorHistogramFigure(const ReportView& v) {
  std::vector<std::pair<std::string, std::vector<double>>> errs;
  double emax = 0;
  for (const auto& [b, r] : v.first) {
    if (!r->plots.contains("error_over_time")) continue;
    std::vector<double> e;
    for (const json& x : r->plots["error_over_time"])
      e.push_back(x[1].get<double>()), emax = std::max(emax, e.back());
    errs.push_back({b, e});
  }
  if (errs.empty() || !(emax > 0)) return "";
  const int bins = 40;
  const double w = emax / bins;
  SvgPlot p(720, 340, "Position error histogram (first run)");
  double hmax = 0;
  std::vector<std::pair<std::string, std::vector<Eigen::Vector2d>>> curves;
  for (const auto& [b, e] : errs) {
    std::vector<double> h(bins, 0.0);
    for (double x : e)
      h[std::min(bins - 1, static_cast<int>(x / w))] += 1.0 / e.size();
    std::vector<Eigen::Vector2d> c;
    for (int k = 0; k < bins; ++k)
      c.emplace_back((k + 0.5) * w, h[k]), hmax = std::max(hmax, h[k]);
    curves.push_back({b, c});
  }
  p.SetRange(0, emax, 0, hmax * 1.05);
  p.SetLabels("horizontal position error [m]", "fraction of poses");
  for (const auto& [b, c] : curves) p.AddLine(c, v.Colour(b), 1.5, b);
  return Figure("error-histogram",
                "Distribution of the position errors over the mission.",
                p.ToString());
}

// 5. Per backend: bathymetry (or the backend's own map) and
// registration-error map.
std::string MapFigures(const ReportView& v) {
  std::string figs;
  for (const auto& [b, r] : v.first) {
    if (r->plots.contains("registration")) {
      const json& reg = r->plots["registration"];
      if (reg.contains("depth_map") && !reg["depth_map"].is_null())
        figs += HeatmapFigure("map-" + b, "Bathymetry: " + b, reg["depth_map"],
                              "m depth",
                              "Soundings georeferenced with the " + b +
                                  " trajectory, mean depth per cell.");
      if (reg.contains("error_map") && !reg["error_map"].is_null())
        figs += HeatmapFigure(
            "regerr-" + b, "Registration error: " + b, reg["error_map"],
            "m error",
            "Per-cell registration error of the " + b + " map (mean " +
                FormatNumber(reg["mean_m"].get<double>()) + " m).");
    } else if (r->plots.contains("map") && !r->plots["map"].is_null()) {
      const json& m = r->plots["map"];
      figs += HeatmapFigure(
          "map-" + b, "Map: " + b, m,
          m.value("kind", "") == "occupancy" ? "p(occupied)" : "m depth",
          "The map returned by " + b + ".");
    }
  }
  return figs;
}

// One quantity of the ice's motion over time: the estimate (column `est`
// of the rows, solid), its 95 % band (column `est` + 3, thin) and the
// truth (column `est` + 6, dashed) when present.
void AddIceSeries(const json& rows, int est, const std::string& name,
                  const std::string& colour, SvgPlot* p) {
  std::vector<Eigen::Vector2d> e, lo, hi, t;
  for (const json& r : rows) {
    const double x = r[0].get<double>(), m = r[est].get<double>(),
                 s = r[est + 3].get<double>();
    e.emplace_back(x, m);
    lo.emplace_back(x, m - 1.96 * s);
    hi.emplace_back(x, m + 1.96 * s);
    if (r.size() > 7) t.emplace_back(x, r[est + 6].get<double>());
  }
  p->AddLine(e, colour, 1.4, name + " estimate");
  p->AddLine(lo, colour, 0.5, name + " 95 % spread");
  p->AddLine(hi, colour, 0.5);
  if (!t.empty()) p->AddLine(t, "#000000", 1.2, name + " truth", true);
}

// Iceberg runs: the ice's velocity and yaw rate against truth over time
// with the cloud's spread, and the keel in the ice frame beside the same
// soundings placed in the earth frame.
std::string IceFigures(const ReportView& v) {
  std::string figs;
  for (const auto& [b, r] : v.first) {
    if (!r->plots.contains("ice")) continue;
    const json& ice = r->plots["ice"];
    const json& rows = ice["over_time"];
    if (rows.size() >= 2) {
      const double t0 = rows.front()[0].get<double>(),
                   t1 = rows.back()[0].get<double>();
      double v0 = 0, v1 = 0, r0 = 0, r1 = 0;
      for (const json& x : rows) {
        for (int c : {1, 2})
          v0 = std::min(v0, x[c].get<double>() - 1.96 * x[c + 3].get<double>()),
          v1 = std::max(v1, x[c].get<double>() + 1.96 * x[c + 3].get<double>());
        r0 = std::min(r0, x[3].get<double>() - 1.96 * x[6].get<double>());
        r1 = std::max(r1, x[3].get<double>() + 1.96 * x[6].get<double>());
      }
      SvgPlot pv(720, 360, "Ice velocity (ice axes): " + b);
      pv.SetRange(t0, t1, v0 - 0.01, v1 + 0.01);
      pv.SetLabels("time [s]", "velocity [m/s]");
      AddIceSeries(rows, 1, "u", SvgPlot::Palette(0), &pv);
      AddIceSeries(rows, 2, "v", SvgPlot::Palette(1), &pv);
      figs += Figure("ice-velocity-" + b,
                     "The ice's velocity estimated by " + b +
                         " (weighted mean of the cloud, thin: mean ± 1.96 "
                         "spread) against the truth (dashed).",
                     pv.ToString());
      SvgPlot pr(720, 360, "Ice yaw rate: " + b);
      pr.SetRange(t0, t1, r0 - 0.5, r1 + 0.5);
      pr.SetLabels("time [s]", "yaw rate [deg/h]");
      AddIceSeries(rows, 3, "r", SvgPlot::Palette(2), &pr);
      figs += Figure("ice-yaw-rate-" + b,
                     "The ice's yaw rate estimated by " + b +
                         " against the truth (dashed).",
                     pr.ToString());
    }
    if (ice.contains("keel_map") && !ice["keel_map"].is_null())
      figs += HeatmapFigure(
          "keel-ice-" + b, "Keel, ice frame: " + b, ice["keel_map"], "m depth",
          "Soundings placed by the " + b +
              " ice-frame trajectory, mean draft per cell (registration "
              "error " +
              FormatNumber(ice["keel_error_m"].get<double>()) + " m).");
    if (r->plots.contains("registration") &&
        !r->plots["registration"]["depth_map"].is_null())
      figs += HeatmapFigure(
          "keel-earth-" + b, "Keel, earth frame: " + b,
          r->plots["registration"]["depth_map"], "m depth",
          "The same soundings placed by the " + b +
              " earth-frame trajectory: the ice's drift and turn warp them "
              "(registration error " +
              FormatNumber(r->plots["registration"]["mean_m"].get<double>()) +
              " m).");
  }
  return figs;
}

// 6. Particle clouds of one backend: offsets of the particles from the
// truth (or from the cloud mean).
std::string CloudsFigure(const std::string& b, const json& clouds) {
  SvgPlot p(620, 520, "Particle clouds: " + b);
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  for (const json& c : clouds)
    Extend(Points(c["offsets"], 0, 1), &x0, &x1, &y0, &y1);
  const double m = std::max({-x0, x1, -y0, y1, 0.05}) * 1.1;
  p.SetRange(-m, m, -m, m, true);
  const bool truth = !clouds.empty() && clouds[0].value("from_truth", false);
  p.SetLabels(truth ? "east offset from ground truth [m]"
                    : "east offset from the cloud mean [m]",
              truth ? "north offset [m]" : "north offset [m]");
  p.AddPoints({{0.0, 0.0}}, "#000000", 3.0,
              truth ? "ground truth" : "cloud mean");
  const int n = static_cast<int>(clouds.size());
  int k = 0;
  for (const json& c : clouds) {
    const bool labelled = k == 0 || k == n - 1;
    p.AddPoints(
        Points(c["offsets"], 0, 1), Viridis(n > 1 ? k / double(n - 1) : 0), 1.8,
        labelled ? "t = " + FormatNumber(c["t"].get<double>(), 0, 4) + " s"
                 : "");
    ++k;
  }
  return Figure(
      "clouds-" + b,
      "Particle cloud snapshots of " + b + " over the mission (colour: time, " +
          std::to_string(n) + " snapshots), as offsets from " +
          (truth ? "the ground-truth position" : "the cloud mean") +
          ": the spread is the filter's uncertainty, the offset its error.",
      p.ToString());
}

// The summary table: one row per backend, mean ± std over the units and the
// bootstrap 95 % CI of the mean (when the units spread).
std::string SummaryTable(const ReportView& v) {
  static const char* kColumns[][2] = {
      {"ate_rmse_m", "ATE RMSE [m]"},
      {"ate_rmse_se2_m", "ATE SE(2) [m]"},
      {"ate_max_m", "ATE max [m]"},
      {"final_drift_m", "final drift [m]"},
      {"rpe_trans_rmse_m", "RPE [m]"},
      {"registration_error_m", "registration [m]"},
      {"nees_mean", "NEES"},
      {"loop_closures_used", "loops used"},
      {"runtime_s", "runtime [s]"},
      {"peak_rss_mb", "peak memory [MB]"}};
  std::string table =
      "<table id=\"summary\"><thead><tr><th>backend</th>"
      "<th>runs</th><th>n</th>";
  for (const auto& c : kColumns) table += std::string("<th>") + c[1] + "</th>";
  table += "</tr></thead><tbody>\n";
  for (const std::string& b : v.backends) {
    const json& rt = v.summary[b].contains("runtime_s")
                         ? v.summary[b]["runtime_s"]
                         : json::object();
    const long nruns = rt.value("runs", 0L), n = rt.value("n", 0L);
    table += "<tr><td>" + Escape(b) + "</td><td>" + std::to_string(nruns) +
             "</td><td>" + std::to_string(n) + "</td>";
    for (const auto& c : kColumns) {
      const double m = v.Mean(b, c[0]);
      std::string cell = FormatNumber(m);
      const std::string sd = FormatNumber(v.Std(b, c[0]), m, 2);
      if (std::isfinite(m) && v.summary[b][c[0]]["n"].get<long>() > 1)
        cell += " ± " + sd;
      if (std::isfinite(m) && sd != "0") {  // no spread, no interval
        const json& ci = v.summary[b][c[0]]["ci95"];
        cell += "<br><small>[" + FormatNumber(ci[0].get<double>(), m) + ", " +
                FormatNumber(ci[1].get<double>(), m) + "]</small>";
      }
      table += "<td>" + cell + "</td>";
    }
    table += "</tr>\n";
  }
  return table + "</tbody></table>\n";
}

// Each backend against dr on the key metrics: the paired statistics of
// summary.json and the verdict at p < 0.05.
std::string SignificanceTable(const ReportView& v) {
  static const std::string kBaseline = "dr";
  static const char* kMetrics[][2] = {
      {"ate_rmse_m", "ATE RMSE [m]"},
      {"registration_error_m", "registration [m]"},
      {"final_drift_m", "final drift [m]"},
      {"nees_mean", "NEES: |ln(NEES / 2)|"}};
  if (!v.summary.contains(kBaseline)) return "";
  std::string rows;
  for (const auto& m : kMetrics)
    for (const std::string& b : v.backends) {
      const json* e = PairedWith(v.summary, b, m[0], kBaseline);
      if (!e) continue;
      const double md = (*e)["median_difference"].get<double>();
      const double scale = v.Mean(kBaseline, m[0]);
      rows += "<tr><td>" + std::string(m[1]) + "</td><td>" + Escape(b) +
              "</td><td>" + std::to_string((*e)["n"].get<long>()) +
              "</td><td>" + FormatNumber(md, scale) + "</td><td>" +
              Escape(FormatP((*e)["wilcoxon_p"].get<double>())) + "</td><td>" +
              (e->contains("win_fraction")
                   ? FormatNumber((*e)["win_fraction"].get<double>(), 0, 2)
                   : "–") +
              "</td><td>" + Verdict(*e, kBaseline) + "</td></tr>\n";
    }
  if (rows.empty()) return "";
  const std::string unit = v.by_realisation ? "realisation" : "filter seed";
  return "<h2>Significance against dr</h2>\n<p>Paired by " + unit +
         " (each backend's value on a " + unit +
         (v.by_realisation ? " is the mean over its filter seeds" : "") +
         "): median of the differences backend − dr (negative: lower than "
         "dr), two-sided Wilcoxon signed-rank p-value (Wilcoxon 1945; zero "
         "differences dropped), fraction of " +
         unit +
         "s on which the backend is better (ties count ½); verdict at p &lt; "
         "0.05. NEES compares the distance |ln(NEES / 2)| from its expected "
         "value. With n pairs the exact test cannot go below p = 2 / 2ⁿ, so "
         "at least 6 are needed for p &lt; 0.05.</p>\n"
         "<table id=\"significance\"><thead><tr><th>metric</th>"
         "<th>backend</th><th>n</th><th>median difference</th><th>p</th>"
         "<th>win fraction</th><th>verdict</th></tr></thead><tbody>\n" +
         rows + "</tbody></table>\n";
}

// " (N constraints, precision p and recall r against ground truth)", or
// nothing when the constraints were not computed by the comparison.
std::string ConstraintsNote(const json& constraints) {
  if (!constraints.is_object() || !constraints.contains("constraints"))
    return "";
  std::string note = " (" +
                     std::to_string(constraints["constraints"].get<long>()) +
                     " constraints";
  if (constraints.contains("precision"))
    note += ", precision " +
            FormatNumber(constraints["precision"].get<double>()) +
            " and recall " + FormatNumber(constraints["recall"].get<double>()) +
            " against ground truth";
  return note + ")";
}

}  // namespace

std::string ReportHtml(const std::string& title, const std::string& dataset_dir,
                       const std::vector<RunRecord>& runs, const json& summary,
                       const json& constraints) {
  const ReportView v(runs, summary);
  std::string figs = TrajectoriesFigure(v) + ErrorOverTimeFigure(v) +
                     NeesOverTimeFigure(v, runs) + NisOverTimeFigure(v) +
                     EssOverTimeFigure(v) + MetricPlots(v) +
                     RegistrationHistogramFigure(v) + ErrorHistogramFigure(v) +
                     MapFigures(v) + IceFigures(v);
  for (const auto& [b, r] : v.first)
    if (r->plots.contains("clouds"))
      figs += CloudsFigure(b, r->plots["clouds"]);
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta "
         "charset=\"utf-8\"><title>" +
         Escape(title) +
         "</"
         "title>\n<style>body{font-family:sans-serif;max-width:1500px;margin:"
         "1em auto;padding:0 1em;color:#222}"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid "
         "#ccc;padding:4px 8px;text-align:right}"
         "td:first-child,th:first-child{text-align:left}figure{display:inline-"
         "block;margin:8px;vertical-align:top}"
         "figcaption{font-size:85%;max-width:700px;color:#444}</style></"
         "head><body>\n<h1>" +
         Escape(title) + "</h1>\n<p>Dataset <code>" + Escape(dataset_dir) +
         "</code>; " + std::to_string(runs.size()) +
         " runs. All backends saw the same frontend output and the same "
         "loop-closure constraints" +
         ConstraintsNote(constraints) +
         ". "
         "Errors are against the dataset's ground truth; formulas in "
         "docs/METRICS.md. Statistics over the " +
         std::to_string(v.NumUnits()) + " " + v.UnitName() +
         "s: mean ± sample standard deviation and, below, the bootstrap 95 % "
         "confidence interval of the mean.</p>\n<h2>Summary</h2>\n" +
         SummaryTable(v) + SignificanceTable(v) + "<h2>Plots</h2>\n" + figs +
         "</body></html>\n";
}

}  // namespace auvslam
