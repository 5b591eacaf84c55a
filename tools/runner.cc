#include "tools/runner.h"

#include <sys/resource.h>
#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "datasets/config_binder.h"
#include "datasets/dataset.h"
#include "datasets/esri_grid.h"
#include "datasets/number_format.h"
#include "datasets/raster.h"
#include "frontend/constraints_io.h"
#include "frontend/frontend_recording.h"
#include "frontend/registration_error.h"
#include "tools/ice_metrics.h"
#include "tools/report.h"
#include "tools/run_config.h"
#include "tools/staged_output.h"

namespace auvslam {
namespace fs = std::filesystem;

double CurrentRssMb() {
  std::ifstream in("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(in >> pages_total >> pages_resident)) return 0;
  return pages_resident * (sysconf(_SC_PAGESIZE) / 1048576.0);
}

double PeakRssMb() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

Status DescribeRunConfig(const RunRequest& req, std::string* yaml) {
  auto backend = BackendRegistry::Get().Create(req.backend);
  if (!backend)
    return Status::InvalidInput("unknown backend '" + req.backend + "'");
  RunConfig rc;
  if (Status s = LoadRunConfig(req.config_path, &rc); !s.ok()) return s;
  std::string backend_yaml;
  if (Status s = backend->DescribeConfig(rc.BackendSection(req.backend),
                                         &backend_yaml);
      !s.ok())
    return s;
  auto indent = [](const std::string& text, const std::string& pad) {
    std::string out, line;
    std::istringstream in(text);
    while (std::getline(in, line)) out += pad + line + "\n";
    return out;
  };
  *yaml =
      "seed: " + std::to_string(req.has_seed ? req.seed : rc.seed) +
      "\nfrontend:\n" + indent(OptionsToYaml(rc.frontend), "  ") +
      "registration:\n" + indent(OptionsToYaml(rc.registration), "  ") +
      "backends:\n  " + req.backend + ":" +
      (backend_yaml.empty() ? " {}\n" : "\n" + indent(backend_yaml, "    "));
  return Status::Ok();
}

Status ValidateRunRequest(const RunRequest& req) {
  auto backend = BackendRegistry::Get().Create(req.backend);
  if (!backend)
    return Status::InvalidInput("unknown backend '" + req.backend + "'");
  RunConfig rc;
  Status s = LoadRunConfig(req.config_path, &rc);
  if (!s.ok()) return s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(req.dataset_dir, &s);
  if (!dataset) return s;
  BackendContext ctx;
  ctx.dataset = dataset.get();
  ctx.config = rc.BackendSection(req.backend);
  if (s = FindStartPose(*dataset, &ctx.start); !s.ok()) return s;
  return backend->Start(ctx);
}

namespace {

// Errors of the trajectory against the dataset's ground truth, unaligned
// (every backend starts from the same pose) and after SE(2) alignment.
// The ground truth is streamed twice, never held: the pairing with the
// estimate, then the poses the report draws (out->reference,
// out->reference_at_clouds).
Status ScoreAgainstGroundTruth(const Dataset& dataset, RunOutcome* out,
                               nlohmann::json* metrics_json) {
  Status s;
  StreamedReference truth(&out->result.trajectory);
  {
    const std::unique_ptr<DatasetReader> r =
        dataset.Read(&s, {StreamKind::kGroundTruth});
    if (!r) return s;
    Event e;
    while (r->Next(&e)) truth.Add(std::get<GroundTruthPose>(e.record));
    if (s = r->status(); !s.ok()) return s;
    truth.Finish();
  }
  {
    const size_t step = ReportCurveStep(static_cast<size_t>(truth.records()));
    const std::vector<CloudSnapshot>& clouds = out->result.clouds;
    out->reference_at_clouds.assign(clouds.size(), GroundTruthPose());
    std::vector<bool> found(clouds.size(), false);
    const std::unique_ptr<DatasetReader> r =
        dataset.Read(&s, {StreamKind::kGroundTruth});
    if (!r) return s;
    Event e;
    GroundTruthPose last;
    size_t k = 0;
    for (; r->Next(&e); ++k) {
      last = std::get<GroundTruthPose>(e.record);
      if (k % step == 0) out->reference.push_back(last);
      for (size_t c = 0; c < clouds.size(); ++c)
        if (!found[c] && !(last.t < clouds[c].t))
          out->reference_at_clouds[c] = last, found[c] = true;
    }
    if (s = r->status(); !s.ok()) return s;
    for (size_t c = 0; c < clouds.size(); ++c)
      if (!found[c]) out->reference_at_clouds[c] = last;
    if (k == 0) out->reference_at_clouds.clear();
  }
  if (s = ComputeMetrics(truth, Alignment::kNone, &out->metrics); !s.ok())
    return s;
  if (s = ComputeMetrics(truth, Alignment::kSE2, &out->metrics_se2); !s.ok())
    return s;
  out->has_reference = true;
  nlohmann::json& j = *metrics_json;
  j["matched"] = out->metrics.matched;
  j["ate_rmse_m"] = out->metrics.ate_rmse_m;
  j["ate_max_m"] = out->metrics.ate_max_m;
  j["ate_rmse_se2_m"] = out->metrics_se2.ate_rmse_m;
  j["rpe_trans_rmse_m"] = out->metrics.rpe_trans_rmse_m;
  j["rpe_rot_rmse_deg"] = out->metrics.rpe_rot_rmse_deg;
  j["final_drift_m"] = out->metrics.final_drift_m;
  j["distance_travelled_m"] = out->metrics.distance_m;
  if (out->metrics.distance_m > 0)
    j["final_drift_pct"] =
        100 * out->metrics.final_drift_m / out->metrics.distance_m;
  if (!out->metrics.segments.empty()) {
    j["rpe_dist_trans_pct"] = out->metrics.rpe_dist_trans_pct;
    j["rpe_dist_rot_deg_per_100m"] = out->metrics.rpe_dist_rot_deg_per_100m;
  }
  if (out->metrics.nees_mean) j["nees_mean"] = *out->metrics.nees_mean;
  return Status::Ok();
}

// Map self-consistency of the trajectory (Barkby et al. 2012 §3.8), the same
// computation for every backend.
// The result keeps the report's block averages of its grids, and its
// per-cell statistics take at most `max_cells_per_pass` cells at a time.
Status ScoreRegistration(const Dataset& dataset,
                         const RegistrationErrorOptions& options,
                         size_t max_cells_per_pass, RunOutcome* out,
                         nlohmann::json* metrics_json) {
  RegistrationErrorResult reg;
  RegistrationErrorLayout layout;
  layout.max_blocks = kReportGridBlocks;
  layout.max_cells_per_pass = max_cells_per_pass;
  if (Status s = TrajectoryRegistrationError(dataset, out->result.trajectory,
                                             options, &reg, layout);
      !s.ok())
    return s;
  nlohmann::json& j = *metrics_json;
  // No overlapping submaps: no registration error to report (not 0).
  if (reg.cells_with_overlap > 0) j["registration_error_m"] = reg.mean_m;
  j["registration_cells"] = reg.cells_with_overlap;
  j["registration_submaps"] = reg.submaps;
  out->registration = std::move(reg);
  return Status::Ok();
}

// The time of the mission's last record, for progress: the last record of
// the ground truth or else of the first navigation stream present, read
// through (one record held at a time); false if none can tell.
bool MissionEnd(const Dataset& dataset, Time* end) {
  for (StreamKind k :
       {StreamKind::kGroundTruth, StreamKind::kOdometry2d, StreamKind::kDepth,
        StreamKind::kDvl, StreamKind::kAttitude}) {
    if (!dataset.manifest().Has(k)) continue;
    Status s;
    const std::unique_ptr<DatasetReader> r = dataset.Read(&s, {k});
    Event e;
    bool any = false;
    while (r && r->Next(&e)) {
      *end = e.t();
      any = true;
    }
    return any;
  }
  return false;
}

// The dataset's geodetic origin (manifest metadata), if it has one.
Status ReadGeodeticOrigin(const Manifest& manifest,
                          const std::string& dataset_dir,
                          std::optional<UtmLocalFrame>* origin) {
  bool present = false;
  UtmLocalFrame frame;
  if (Status s = UtmLocalFrame::FromMetadata(
          manifest.metadata, (fs::path(dataset_dir) / "dataset.yaml").string(),
          &present, &frame);
      !s.ok())
    return s;
  if (present) *origin = frame;
  return Status::Ok();
}

// The run's result scored against the dataset: map registration, ground
// truth, the ice estimate, whichever the dataset and result have. The
// registration error goes first, so that its statistics are released
// before the ground truth is read.
Status EvaluateRun(const Dataset& dataset,
                   const RegistrationErrorOptions& registration,
                   size_t max_cells_per_pass, RunOutcome* out,
                   nlohmann::json* j) {
  const Manifest& manifest = dataset.manifest();
  Status s;
  if (manifest.Has(StreamKind::kMultibeam)) {
    if (s = ScoreRegistration(dataset, registration, max_cells_per_pass, out,
                              j);
        !s.ok())
      return s;
#ifdef __GLIBC__
    malloc_trim(0);  // the statistics' pages, for the ground truth's pass
#endif
  }
  if (manifest.Has(StreamKind::kGroundTruth)) {
    if (s = ScoreAgainstGroundTruth(dataset, out, j); !s.ok()) return s;
  }
  if (out->result.ice) {
    if (s = ScoreIceEstimate(dataset, registration, out, j); !s.ok())
      return s;
  }
#ifdef __GLIBC__
  malloc_trim(0);  // the pairing's pages, for writing the outputs
#endif
  return s;
}

// The registration error's statistics at a time (RegistrationErrorLayout::
// max_cells_per_pass) for a run that peaked at `peak_run_mb`: 15 % of that
// peak, at least 8 MB, at 24 bytes a cell (16 for every cell, 32 more for
// the quarter or so seen by two submaps).
size_t EvaluationCellsPerPass(double peak_run_mb) {
  const double mb = std::max(8.0, 0.15 * peak_run_mb);
  return static_cast<size_t>(mb * 1024 * 1024 / 24);
}

// metrics.json of a finished run: what ran on what, the evaluation against
// the dataset (EvaluateRun), the backend's counters, and the run's time and
// memory (`peak_run_mb`: the peak before the evaluation).
Status ScoreRun(const RunRequest& req, const Dataset& dataset,
                const RunConfig& rc, int64_t seed,
                const std::string& start_source,
                const std::string& frontend_mode, double peak_run_mb,
                RunOutcome* out) {
  const Manifest& manifest = dataset.manifest();
  nlohmann::json j;
  out->world_frame = manifest.world_frame;
  j["backend"] = req.backend;
  j["dataset"] = manifest.name;
  j["dataset_dir"] = req.dataset_dir;
  j["seed"] = seed;
  j["poses"] = out->result.trajectory.size();
  j["start_pose_from"] = start_source;
  j["frontend_mode"] = frontend_mode;
  if (req.progress) req.progress(1, "scoring");
  if (Status s = EvaluateRun(dataset, rc.registration,
                             EvaluationCellsPerPass(peak_run_mb), out, &j);
      !s.ok())
    return s;
  for (const auto& [k, v] : out->result.summary.counters) j[k] = v;
  if (!out->stopped.empty()) {
    j["partial"] = true;
    j["stopped"] = out->stopped;
  }
  j["runtime_s"] = out->runtime_s;
  j["peak_rss_run_mb"] = peak_run_mb;
  j["peak_rss_mb"] = PeakRssMb();
  out->metrics_json = j;
  return Status::Ok();
}

}  // namespace

Status RunBackend(const RunRequest& req, RunOutcome* out) {
  auto backend = BackendRegistry::Get().Create(req.backend);
  if (!backend)
    return Status::InvalidInput("unknown backend '" + req.backend + "'");
  RunConfig rc;
  Status s = LoadRunConfig(req.config_path, &rc);
  if (!s.ok()) return s;
  const int64_t seed = req.has_seed ? req.seed : rc.seed;

  const std::unique_ptr<Dataset> dataset = Dataset::Open(req.dataset_dir, &s);
  if (!dataset) return s;
  const Manifest& manifest = dataset->manifest();
  s = ReadGeodeticOrigin(manifest, req.dataset_dir, &out->geodetic_origin);
  if (!s.ok()) return s;
  std::vector<LoopConstraint> constraints;
  if (!req.constraints_path.empty()) {
    if (s = ReadConstraints(req.constraints_path, &constraints); !s.ok())
      return s;
  }
  BackendContext ctx;
  ctx.dataset = dataset.get();
  ctx.seed = static_cast<uint64_t>(seed);
  ctx.threads = req.threads;
  ctx.config = rc.BackendSection(req.backend);
  if (s = FindStartPose(*dataset, &ctx.start); !s.ok()) return s;

  // Progress: the fraction of the mission time streamed, from the first
  // event's time to the mission's end.
  Time t_end;
  const bool progress = req.progress && MissionEnd(*dataset, &t_end);
  double t_first = 0;
  auto report = [&](long event, Time t) {
    if (!progress) return;
    if (event == 1) t_first = t.seconds();
    const double span = t_end.seconds() - t_first;
    req.progress(
        span > 0 ? std::clamp((t.seconds() - t_first) / span, 0.0, 1.0) : 0,
        "streaming");
  };
  const auto t0 = std::chrono::steady_clock::now();
  if (s = backend->Start(ctx); !s.ok()) return s;
  std::optional<Frontend> frontend(std::in_place, rc.frontend, ctx.start,
                                   constraints);
  FrontendSummary fsum;
  // The memory budget, checked every 64 events (and before the first):
  // past it the backend sees no more events and finishes on what it has.
  long events = 0;
  auto over_budget = [&] {
    if (!(req.max_memory_mb > 0) || !out->stopped.empty()) return;
    const double rss = CurrentRssMb();
    if (rss > req.max_memory_mb) {
      char text[160];
      std::snprintf(text, sizeof(text),
                    "memory budget: %.0f MB resident > %.0f MB after %ld "
                    "frontend events",
                    rss, req.max_memory_mb, events);
      out->stopped = text;
    }
  };
  over_budget();
  const Frontend::Sink sink = [&](const FrontendEvent& e) {
    if (++events % 64 == 0) over_budget();
    if (events % 64 == 1) report(events, FrontendEventTime(e));
    if (out->stopped.empty()) backend->Process(e);
  };
  s = req.frontend_path.empty()
          ? frontend->Run(*dataset, sink, &fsum)
          : ReplayFrontend(*dataset, rc.frontend, ctx.start, constraints,
                           req.frontend_path, sink, &fsum);
  if (!s.ok()) return s;
  if (req.progress) req.progress(1, "finishing");
  // A failed run (the backend's one failure channel) names the backend.
  if (s = backend->Finish(&out->result); !s.ok())
    return s.code() == Status::Code::kRunFailed
               ? Status::RunFailed(req.backend + ": " + s.message())
               : s;
  out->runtime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  // Peak memory of the run itself, before the evaluation adds its own.
  const double peak_run_mb = PeakRssMb();
  // The evaluation needs only the result: the backend's state (an RBPF's
  // particle maps and history), the frontend's and the constraints go
  // before it, and their pages back to the system, so that the evaluation
  // reuses them instead of adding to the process's peak.
  backend.reset();
  frontend.reset();
  std::vector<LoopConstraint>().swap(constraints);
#ifdef __GLIBC__
  malloc_trim(0);
#endif
  if (out->result.trajectory.empty())
    return Status::RunFailed(req.backend + ": produced no trajectory");
  // A backend that finished with a caveat says so (the run still counts).
  if (!out->result.summary.message.empty())
    std::fprintf(stderr, "warning: %s: %s\n", req.backend.c_str(),
                 out->result.summary.message.c_str());

  return ScoreRun(req, *dataset, rc, seed, ctx.start.source, fsum.mode,
                  peak_run_mb, out);
}

namespace {

// A bathymetric map as an ESRI grid: cell (i, j) of the map is column i of
// file row ny - 1 - j (rows from north down), the corner half a cell below
// and left of cell (0, 0)'s centre.
Dem EsriGridOf(const GridMap& m) {
  Dem dem;
  dem.nx = m.nx;
  dem.ny = m.ny;
  dem.georeferenced = true;
  dem.x_ll = m.x0_m - m.cell_m / 2;
  dem.y_ll = m.y0_m - m.cell_m / 2;
  dem.cell = m.cell_m;
  dem.z.reserve(m.values.size());
  for (int j = m.ny - 1; j >= 0; --j)
    for (int i = 0; i < m.nx; ++i)
      dem.z.push_back(m.values[static_cast<size_t>(j) * m.nx + i]);
  return dem;
}

// An occupancy map as a binary PGM, rows from north down: 0 = occupied
// (black), 255 = free, 205 = unknown.
std::string PgmOf(const GridMap& m) {
  std::string text =
      "P5\n" + std::to_string(m.nx) + " " + std::to_string(m.ny) + "\n255\n";
  for (int j = m.ny - 1; j >= 0; --j)
    for (int i = 0; i < m.nx; ++i) {
      const double p = m.values[static_cast<size_t>(j) * m.nx + i];
      text += static_cast<char>(
          std::isfinite(p)
              ? static_cast<unsigned char>(std::lround(255 * (1 - p)))
              : 205);
    }
  return text;
}

// A map as a north-up GeoTIFF raster. "ned" worlds (x north, y east):
// columns along y, rows along x from the north down, so the raster is
// map.asc transposed; with a geodetic origin the corner is offset by the
// origin's easting and northing and the CRS is its UTM/UPS grid (the
// local frame is UTM minus the origin, datasets/importers/utm.h), without
// one the coordinates are the local east and north. "planar" worlds: the
// layout of map.asc (columns along x, rows along y from the top), no CRS.
// Bands: bathymetry "depth_m" (positive down) and, if the map has one,
// "depth_std_m"; occupancy "occupancy_probability".
GeoRaster GeoRasterOf(const GridMap& m, const std::string& world_frame,
                      const std::optional<UtmLocalFrame>& origin) {
  const bool ned = world_frame != "planar";
  GeoRaster r;
  r.cell_m = m.cell_m;
  auto band = [&](const std::vector<double>& v, const char* name,
                  const char* unit) {
    GeoRaster::Band b{name, unit, {}};
    b.values.reserve(v.size());
    if (ned) {  // raster row = x from the north, column = y
      for (int i = m.nx - 1; i >= 0; --i)
        for (int j = 0; j < m.ny; ++j)
          b.values.push_back(v[static_cast<size_t>(j) * m.nx + i]);
    } else {
      for (int j = m.ny - 1; j >= 0; --j)
        for (int i = 0; i < m.nx; ++i)
          b.values.push_back(v[static_cast<size_t>(j) * m.nx + i]);
    }
    r.bands.push_back(std::move(b));
  };
  const double x_low = m.x0_m - m.cell_m / 2, y_low = m.y0_m - m.cell_m / 2;
  if (ned) {
    r.nx = m.ny, r.ny = m.nx;
    r.west_m = y_low, r.north_m = x_low + m.nx * m.cell_m;
    if (origin) {
      r.west_m += origin->origin_easting_m;
      r.north_m += origin->origin_northing_m;
      r.epsg = origin->Epsg();
    }
  } else {
    r.nx = m.nx, r.ny = m.ny;
    r.west_m = x_low, r.north_m = y_low + m.ny * m.cell_m;
  }
  if (m.kind == "bathymetry") {
    band(m.values, "depth_m", "m");
    if (!m.std_m.empty()) band(m.std_m, "depth_std_m", "m");
  } else {
    band(m.values, "occupancy_probability", "");
  }
  return r;
}

// map.asc for bathymetry, map.pgm for occupancy; map.tif for both.
Status WriteMap(const fs::path& dir, const GridMap& m,
                const std::string& world_frame,
                const std::optional<UtmLocalFrame>& origin) {
  Status s = m.kind == "bathymetry"
                 ? WriteEsriGrid((dir / "map.asc").string(), EsriGridOf(m))
                 : WriteFileAtomically((dir / "map.pgm").string(), PgmOf(m));
  if (!s.ok() || m.nx < 1 || m.ny < 1) return s;
  return WriteGeoTiff((dir / "map.tif").string(),
                      GeoRasterOf(m, world_frame, origin));
}

// Marginal covariances next to the trajectory: t then the upper triangle of
// the 6x6 over [x y z roll pitch yaw], for the poses that have one. As
// WriteFileAtomically (a temporary file renamed into place), written a
// megabyte at a time rather than held whole.
Status WriteCovarianceCsv(const std::string& path,
                          const std::vector<StampedPose>& trajectory) {
  std::string head = "t_s";
  for (int i = 1; i <= 6; ++i)
    for (int k = i; k <= 6; ++k)
      head += ",c" + std::to_string(i) + std::to_string(k);
  head += "\n";
  return WriteFileAtomically(
      path, head, trajectory.size(), [&](size_t n, std::string* c) {
        const StampedPose& p = trajectory[n];
        if (!p.covariance) return;
        AppendDouble(p.t.seconds(), c);
        for (int i = 0; i < 6; ++i)
          for (int k = i; k < 6; ++k) {
            *c += ',';
            AppendDouble((*p.covariance)(i, k), c);
          }
        *c += '\n';
      });
}

}  // namespace

Status WriteRunOutputs(const std::string& out_dir, const RunOutcome& out) {
  std::unique_ptr<StagedOutput> output;
  if (Status st = StagedOutput::Begin(out_dir, "metrics.json",
                                      "a run directory", &output);
      !st.ok())
    return st;
  const fs::path staging = output->staging();
  Status s =
      WriteTum((staging / "trajectory.tum").string(), out.result.trajectory);
  if (s.ok())
    s = WriteFileAtomically((staging / "metrics.json").string(),
                            out.metrics_json.dump(2) + "\n");
  if (s.ok())
    s = WriteFileAtomically((staging / "report_data.json").string(),
                            ReportData(out).dump() + "\n");
  // An iceberg run's map is in the moving ice frame: no CRS for it.
  if (s.ok() && out.result.map)
    s = WriteMap(staging, *out.result.map, out.world_frame,
                 out.result.ice ? std::nullopt : out.geodetic_origin);
  if (s.ok() && out.result.ice)  // iceberg runs (CONTRACTS.md)
    s = WriteTum((staging / "trajectory_ice.tum").string(),
                 out.result.ice->trajectory_ice);
  if (s.ok() && out.result.ice)
    s = WriteFileAtomically((staging / "ice_estimate.csv").string(),
                            IceEstimateCsv(*out.result.ice));
  if (s.ok() && !out.result.trajectory.empty() &&
      out.result.trajectory.front().covariance)
    s = WriteCovarianceCsv((staging / "covariance.csv").string(),
                           out.result.trajectory);
  for (const BackendFile& f : out.result.files) {
    if (!s.ok()) break;
    const fs::path rel(f.path);
    if (rel.empty() || rel.is_absolute() ||
        std::find(rel.begin(), rel.end(), "..") != rel.end()) {
      s = Status::InvalidInput("backend output file '" + f.path +
                               "': not a path inside the run directory");
      break;
    }
    const fs::path p = staging / rel;
    std::error_code ec;
    fs::create_directories(p.parent_path(), ec);
    s = WriteFileAtomically(p.string(), f.contents);
  }
  if (!s.ok()) return s;  // the staging directory goes with `output`
  return output->Commit();
}

Status RunToDirectory(const RunRequest& req, const std::string& out_dir,
                      RunOutcome* out) {
  if (Status s = RunBackend(req, out); !s.ok()) return s;
  if (out->stopped.empty()) return WriteRunOutputs(out_dir, *out);
  const std::string dir = PartialOutputDir(out_dir);
  if (Status s = WriteRunOutputs(dir, *out); !s.ok()) return s;
  return Status::RunFailed(req.backend + " stopped early (" + out->stopped +
                           "); partial outputs in " + dir);
}

}  // namespace auvslam
