#include "backend/rbpf/rbpf_filter.h"

#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "datasets/parallel.h"
#include "datasets/random.h"
#include "datasets/importers/utm.h"
#include "datasets/raster.h"
#include "frontend/backend_common.h"
#include "frontend/frontend.h"
#include "frontend/registration_error.h"
#include "frontend/swath_raytrace.h"

namespace auvslam {
namespace {
constexpr int kHistBins = 64;
constexpr double kHistBinM = 0.05;

// Mean of the `n_errors` largest values of a particle's error measures
// (Barkby et al. 2012 §3.8: compares particles on the same number of measures).
double MeanOfLargest(std::vector<double> v, size_t n_errors) {
  if (v.empty() || n_errors == 0) return 0;
  n_errors = std::min(n_errors, v.size());
  std::nth_element(v.begin(), v.begin() + (n_errors - 1), v.end(),
                   std::greater<double>());
  return std::accumulate(v.begin(), v.begin() + n_errors, 0.0) / n_errors;
}

// `out` = `g` with its offsets rotated by `dyaw` (rad) about the vehicle
// (out's other fields must already be g's).
void RotateOffsets(const PingGeometry& g, double dyaw, PingGeometry* out) {
  const float c = static_cast<float>(std::cos(dyaw)),
              s = static_cast<float>(std::sin(dyaw));
  for (size_t b = 0; b < g.size(); ++b) {
    const Eigen::Vector2f& o = g.offset[b];
    out->offset[b] = {c * o.x() - s * o.y(), s * o.x() + c * o.y()};
  }
}
}  // namespace

Status BathymetricRbpf::StartFilter(const std::string& name,
                                    const BackendContext& c,
                                    const BathymetricRbpfOptions& options,
                                    std::unique_ptr<ParticleMap> map) {
  o_ = options;
  if (!c.manifest().Has(StreamKind::kMultibeam))
    return Status::InvalidInput(c.dataset->dir() + ": " + name +
                                " needs a multibeam stream (bathymetric SLAM)");
  mount_ = c.manifest().Find(StreamKind::kMultibeam)->mount;
  manifest_ = &c.manifest();
  R_mount_ = QuaternionFromRollPitchYaw(mount_.rpy_rad(0), mount_.rpy_rad(1),
                                        mount_.rpy_rad(2))
                 .toRotationMatrix();
  map_ = map.get();
  const NavigationErrorOptions& e = o_.errors;
  heading_errors_ = e.heading_bias_std_deg > 0 ||
                    e.compass_deviation_std_deg > 0 || e.heading_gm_std_deg > 0;
  StartLineages(c, o_.lineage, 0x7262 /* "rb" */, std::move(map),
                /*headings=*/heading_errors_);
  const int n = o_.lineage.particles;
  xy_.assign(n, c.start.position_m.head<2>());
  errors_ = NavigationErrorModel(o_.errors);
  err_.clear();
  if (kernel()) {
    // The errors' prior is the kernel's covariance; every mean starts at 0.
    kernel_filter_.Initialize(c.start.t, c.start.Planar(),
                              Eigen::Matrix4d::Zero());
    o_.errors.AddTo(&kernel_filter_);
    for (int k = 0; k < 7; ++k)
      kernel_index_[k] = kernel_filter_.navigation_error_index(k);
    err_.assign(n, NavigationErrorDraw{});
    const int v = kernel_filter_.dvl_velocity_index();
    velocity_index_ = {v, v >= 0 ? v + 1 : -1};
    vel_.assign(v >= 0 ? n : 0, Eigen::Vector2d::Zero());
    const int nb = static_cast<int>(c.manifest().beacons.size());
    beacon_.clear();
    if (o_.beacons.any() && nb > 0 && c.manifest().Has(StreamKind::kLbl)) {
      kernel_filter_.AddBeaconErrors(nb, o_.beacons.beacon_position_std_m,
                                     o_.beacons.beacon_range_gm_std_m,
                                     o_.beacons.beacon_range_gm_tau_s);
      beacon_.assign(n, std::vector<double>(3 * nb, 0.0));
    }
  } else if (errors_.enabled()) {
    for (int i = 0; i < n; ++i) err_.push_back(errors_.Draw(rng()));
  }
  // The prior map's entries (world offsets) are recorded at heading 0.
  yaw_.assign(heading_errors_ ? n : 0, 0.0);
  dr_xy_ = c.start.position_m.head<2>();
  hist_.assign(static_cast<size_t>(n) * kHistBins, 0);
  if (!o_.prior_map.empty())
    if (Status s = AddPriorMap(c); !s.ok()) return s;
  ExcludeStepsFromTrajectory();
  UpdateHeadings();
  RecordStep(c.start.t, xy_, yaw_);
  return Status::Ok();
}

namespace {

// Where a prior map's cells go in the world frame, and the sign that makes
// its values depths (BathymetricOptions::prior_map, prior_map_values).
struct PriorMapPlacement {
  bool grid = false;  // the raster is in the dataset's UTM grid
  bool ned = true;
  double east0 = 0, north0 = 0;
  double sign = 1;
  Status Resolve(const Dem& dem, const BackendContext& c,
                 const std::string& path, const std::string& values) {
    sign = values == "elevation" ||
                   (values == "auto" && dem.band_description == "elevation")
               ? -1
               : 1;
    if (!dem.has_crs) return Status::Ok();
    bool present = false;
    UtmLocalFrame frame;
    const std::string manifest = c.dataset->dir() + "/dataset.yaml";
    if (Status s = UtmLocalFrame::FromMetadata(c.manifest().metadata, manifest,
                                               &present, &frame);
        !s.ok())
      return s;
    const std::string crs =
        dem.epsg ? "EPSG:" + std::to_string(dem.epsg) : "a CRS";
    if (!present)
      return Status::InvalidInput(
          path + ": the raster is in " + crs + ", but the dataset has no " +
          "geodetic origin (" + manifest + ": utm_zone) to place it by");
    if (dem.epsg != frame.Epsg())
      return Status::InvalidInput(
          path + ": the raster is in " + crs + ", the dataset's grid is EPSG:" +
          std::to_string(frame.Epsg()) + " (reproject it, e.g. gdalwarp " +
          "-t_srs EPSG:" + std::to_string(frame.Epsg()) + ")");
    const std::string& wf = c.manifest().world_frame;
    if (wf != "ned" && wf != "enu")
      return Status::InvalidInput(path + ": a raster in a CRS needs a world " +
                                  "frame ned or enu, the dataset's is '" + wf +
                                  "'");
    grid = true;
    ned = wf == "ned";
    east0 = frame.origin_easting_m;
    north0 = frame.origin_northing_m;
    return Status::Ok();
  }
  // The world position of the raster point (a, b): its x and y without a
  // CRS, else its easting and northing.
  Eigen::Vector2d World(double a, double b) const {
    if (!grid) return {a, b};
    const double e = a - east0, n = b - north0;
    return ned ? Eigen::Vector2d(n, e) : Eigen::Vector2d(e, n);
  }
};

}  // namespace

// §3.3: the prior map enters the log before the first ping, in blocks of
// 16 x 16 cells (one log entry each, placed at the start position), so
// that every particle inherits it through the root and a map's lookups
// touch only the blocks near them. Its entries are dated far in the past:
// they are old terrain from the first ping on.
Status BathymetricRbpf::AddPriorMap(const BackendContext& c) {
  Dem dem;
  const std::string where = c.config.Where("prior_map");
  if (Status s = ReadRaster(o_.prior_map, &dem); !s.ok())
    return Status::InvalidInput(where + s.message());
  if (!dem.georeferenced)
    return Status::InvalidInput(
        where + o_.prior_map +
        ": needs a georeferenced raster (a geotransform; ESRI grids: "
        "xllcorner, yllcorner, cellsize)");
  PriorMapPlacement place;
  if (Status s = place.Resolve(dem, c, o_.prior_map, o_.prior_map_values);
      !s.ok())
    return Status::InvalidInput(where + s.message());
  const Eigen::Vector2d start = c.start.position_m.head<2>();
  const float var = static_cast<float>(o_.prior_map_std_m * o_.prior_map_std_m);
  constexpr int kBlock = 16;
  const int blocks =
      ((dem.ny + kBlock - 1) / kBlock) * ((dem.nx + kBlock - 1) / kBlock);
  int block = 0;
  for (int r0 = 0; r0 < dem.ny; r0 += kBlock)
    for (int c0 = 0; c0 < dem.nx; c0 += kBlock, ++block) {
      auto g = std::make_shared<PingGeometry>();
      g->t = Time::FromSeconds(c.start.t.seconds() - 1e7);
      for (int r = r0; r < std::min(dem.ny, r0 + kBlock); ++r)
        for (int col = c0; col < std::min(dem.nx, c0 + kBlock); ++col) {
          const double z = dem.z[static_cast<size_t>(r) * dem.nx + col];
          if (!std::isfinite(z)) continue;
          const Eigen::Vector2d w =
              place.World(dem.x_ll + (col + 0.5) * dem.cell,
                          dem.y_ll + (dem.ny - 1 - r + 0.5) * dem.cell);
          g->offset.emplace_back(static_cast<float>(w.x() - start.x()),
                                 static_cast<float>(w.y() - start.y()));
          g->depth.push_back(static_cast<float>(place.sign * z));
          g->var.push_back(var);
        }
      if (g->size() == 0) continue;
      // One step per entry, a millisecond apart before the start (the
      // trajectory output skips them).
      RecordStep(
          Time::FromSeconds(c.start.t.seconds() - 1e-3 * (blocks - block)), xy_,
          yaw_);
      ParticleHistory::PingPlace place;
      place.cloud_mean = start.cast<float>();
      place.cloud_radius_m = 1e-3f;
      place.dr = start.cast<float>();
      history().AddPing(g, place);
    }
  return Status::Ok();
}

void BathymetricRbpf::Process(const FrontendEvent& e) {
  std::visit([this](const auto& x) { Handle(x); }, e);
}

void BathymetricRbpf::BeforeSelection() {
  while (history().inserted() < history().pings())
    InsertPing(history().inserted());
  ReleaseWeightingData();
#ifdef __GLIBC__
  malloc_trim(0);  // the pages back, whichever thread's arena held them
#endif
}

void BathymetricRbpf::AddCounters(
    std::map<std::string, double>* counters) const {
  auto& c = *counters;
  c["weightings"] = weightings_;
  c["pings"] = pings_;
  if (selection_error_m_ >= 0)
    c["selection_registration_error_m"] = selection_error_m_;
  c["declined_weightings"] = declined_;
  if (o_.use_fixes) {
    c["fixes_used"] = fixes_used_;
    c["ranges_used"] = ranges_used_;
  }
  c["time_weight_s"] = weight_s_;  // wall time: scoring the particles
  c["time_score_s"] = score_s_;
  // Lineage nodes each inserted ping was written for (mean): the map's
  // insertion cost is this times the beams per ping.
  c["map_owners_per_ping"] =
      history().inserted()
          ? static_cast<double>(owners_inserted_) / history().inserted()
          : 0.0;
  if (!err_.empty() && selected_ >= 0) {
    // The selected particle's constant errors (kernels: their means).
    const NavigationErrorDraw& e = err_[selected_];
    c["estimated_heading_bias_deg"] = e.heading[0] * 180 / M_PI;
    c["estimated_dvl_scale"] = e.scale;
    if (kernel() && kernel_index_[0] >= 0)
      c["estimated_heading_bias_std_deg"] =
          std::sqrt(kernel_filter_.full_covariance()(kernel_index_[0],
                                                     kernel_index_[0])) *
          180 / M_PI;
  }
  AddMapCounters(&c);
}

// Motion: every particle samples its increment from the navigation
// filter's distribution (Barkby et al. 2012 §3.1); with navigation errors
// modelled it moves along the heading less its b(psi), by the increment
// over its (1 + s).
void BathymetricRbpf::Handle(const OdometryIncrement& inc) {
  const PlanarIncrement& p = inc.increment;
  Eigen::Matrix2d cov =
      p.covariance.topLeftCorner<2, 2>() * o_.motion_noise_scale;
  Eigen::LLT<Eigen::Matrix2d> llt(cov + 1e-18 * Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d L = llt.matrixL();
  const double yaw = nav().rpy_rad(2);
  const Eigen::Rotation2Dd R(yaw);
  const Eigen::Vector2d mean = p.delta.translation();
  if (err_.empty()) {
    for (Eigen::Vector2d& x : xy_) {
      const Eigen::Vector2d n = GaussianVector<2>(rng());
      x += R * (mean + L * n);
    }
  } else {
    const double dt = (p.t_to - p.t_from).seconds();
    const std::array<double, 5> basis = NavigationErrorDraw::Basis(yaw);
    const double phi_v = std::exp(-dt / o_.errors.dvl_gm_tau_s),
                 phi_b = std::exp(-dt / o_.beacons.beacon_range_gm_tau_s);
    for (size_t i = 0; i < xy_.size(); ++i) {
      NavigationErrorDraw& e = err_[i];
      const Eigen::Vector2d n = GaussianVector<2>(rng());
      if (vel_.empty()) {
        xy_[i] += Eigen::Rotation2Dd(yaw - e.HeadingError(basis)) *
                  (mean + L * n) / (1 + e.scale);
      } else {
        // The kernel's DVL velocity error comes off the displacement
        // (PlanarPoseEkf::AddDvlVelocityError's model), then decays.
        xy_[i] += Eigen::Rotation2Dd(yaw - e.HeadingError(basis)) *
                  (mean + L * n - dt * vel_[i]) / (1 + e.scale);
        vel_[i] *= phi_v;
      }
      if (!beacon_.empty()) {
        std::vector<double>& bk = beacon_[i];
        for (size_t k = 2; k < bk.size(); k += 3) bk[k] *= phi_b;
      }
      // A kernel's g decays to 0 (its spread is the kernel's); a point
      // particle draws its own.
      if (kernel())
        e.slow *= std::exp(-dt / o_.errors.heading_gm_tau_s);
      else
        errors_.Propagate(dt, rng(), &e);
    }
  }
  dr_xy_ += R * mean;
  if (kernel()) {
    // The kernel grows with the navigation errors and the increment noise:
    // the particles sample that noise too, but each resampling takes the
    // spread it made from the cloud (copies are identical).
    kernel_filter_.Predict(p);
    ApplyObservedStates(inc, /*heading=*/true, &kernel_filter_);
    SetKernelCovariance(kernel_filter_.covariance().topLeftCorner<2, 2>());
  }
  FollowNavigation(inc);
  UpdateHeadings();
  RecordStep(p.t_to, xy_, yaw_);
}

// Each particle's heading: the navigation heading less its b(psi).
void BathymetricRbpf::UpdateHeadings() {
  if (!heading_errors_) return;
  const double psi = nav().rpy_rad(2);
  const std::array<double, 5> basis = NavigationErrorDraw::Basis(psi);
  for (size_t i = 0; i < yaw_.size(); ++i)
    yaw_[i] = WrapAngle(psi - err_[i].HeadingError(basis));
}

void BathymetricRbpf::Handle(const MultibeamPing& ping) {
  ++pings_;
  auto geo = std::make_shared<PingGeometry>(Geometry(ping));
  geo->heading_rad = static_cast<float>(nav().rpy_rad(2));
  // Pings older than the delay enter the maps (not the ones just taken:
  // a ping is never weighted against its own neighbours in time).
  ParticleHistory& h = history();
  while (h.inserted() < h.pings() &&
         h.ping(h.inserted()).t.seconds() < ping.t.seconds() - o_.map_delay_s)
    InsertPing(h.inserted());
  ParticleHistory::PingPlace place;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& x : xy_) m += x;
  m /= static_cast<double>(xy_.size());
  double r2 = 0;
  for (const auto& x : xy_) r2 = std::max(r2, (x - m).squaredNorm());
  place.cloud_mean = m.cast<float>();
  place.cloud_radius_m =
      static_cast<float>(std::sqrt(r2)) + 1e-3f;  // + float rounding
  place.dr = dr_xy_.cast<float>();
  h.AddPing(geo, place);
  const auto t0 = Clock::now();
  const double resample_s0 = resample_seconds();
  if (geo->size() > 0) Weight(*geo);
  weight_s_ += Since(t0) - (resample_seconds() - resample_s0);
}

// A fix's robust likelihood: (1 - eps) N(r; 0, S) + eps / W^dof.
template <class F, class M>
void BathymetricRbpf::WeightRobustly(const F& gaussian_loglik, int dof,
                                     const M& move, double outlier_prob) {
  AddRobustLogLikelihood(gaussian_loglik, dof, o_.fix_outlier_window_m,
                         outlier_prob, move);
  Resample();
}

void BathymetricRbpf::MoveKernel(size_t i, const Eigen::VectorXd& delta) {
  xy_[i] += delta.head<2>();
  NavigationErrorDraw& e = err_[i];
  for (int k = 0; k < 5; ++k)
    if (kernel_index_[k] >= 0) e.heading[k] += delta(kernel_index_[k]);
  if (kernel_index_[5] >= 0) e.slow += delta(kernel_index_[5]);
  if (kernel_index_[6] >= 0) e.scale += delta(kernel_index_[6]);
  if (!vel_.empty())
    vel_[i] += Eigen::Vector2d(delta(velocity_index_[0]),
                               delta(velocity_index_[1]));
  if (!beacon_.empty()) {
    std::vector<double>& bk = beacon_[i];
    for (int k = 0; 3 * k < static_cast<int>(bk.size()); ++k) {
      const int p = kernel_filter_.beacon_position_index(k),
                q = kernel_filter_.beacon_range_index(k);
      if (p >= 0) bk[3 * k] += delta(p), bk[3 * k + 1] += delta(p + 1);
      if (q >= 0) bk[3 * k + 2] += delta(q);
    }
  }
}

// Point particles: the fix's density at each particle. Kernels: the
// predictive density N(z; x_i, P_xy + R), and each kernel moves by its
// Kalman gain; the shared covariance then takes the update (linearised at
// the shared filter's mean), unless most particles call the fix an outlier.
void BathymetricRbpf::Handle(const PositionFixRecord& f) {
  if (!o_.use_fixes) return;
  const Eigen::Matrix2d R = f.covariance_m2.topLeftCorner<2, 2>();
  const Eigen::MatrixXd& P = kernel_filter_.full_covariance();
  const Eigen::Matrix2d S = kernel() ? R + P.topLeftCorner<2, 2>() : R;
  Eigen::LLT<Eigen::Matrix2d> llt(S);
  if (llt.info() != Eigen::Success) return;
  const double log_norm =
      -std::log(2 * M_PI) -
      std::log(llt.matrixL().toDenseMatrix().diagonal().prod());
  const Eigen::Vector2d z = f.position_m.head<2>();
  Eigen::MatrixXd K;  // kernel gain, state x 2
  if (kernel()) K = P.leftCols<2>() * llt.solve(Eigen::Matrix2d::Identity());
  double inlier = 0;
  WeightRobustly(
      [&](size_t i) {
        const Eigen::Vector2d w = llt.matrixL().solve(z - xy_[i]);
        return log_norm - 0.5 * w.squaredNorm();
      },
      2,
      [&](size_t i, double rho) {
        if (!kernel()) return;
        inlier += rho;
        MoveKernel(i, rho * (K * (z - xy_[i])));
      },
      o_.fix_outlier_prob);
  if (kernel() && inlier >= 0.5 * xy_.size()) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, 4);
    H(0, 0) = H(1, 1) = 1;
    kernel_filter_.UpdatePose(z - kernel_filter_.pose().ToVector().head<2>(), H,
                              R, 0.0);
  }
  if (kernel()) UpdateHeadings();
  ++fixes_used_;
}

void BathymetricRbpf::Handle(const LblRangeRecord& r) {
  if (!o_.use_fixes || !(r.std_m > 0)) return;
  const Beacon* b = manifest_->FindBeacon(r.beacon_id);
  if (!b) return;
  const double depth = nav().depth_m, var = r.std_m * r.std_m;
  const Eigen::MatrixXd& P = kernel_filter_.full_covariance();
  // Per particle: the range's horizontal gradient h, its predictive
  // variance h P_xy h' + sigma^2 (kernels) and innovation.
  struct Linearised {
    Eigen::Vector2d h;
    double var, innovation;
  };
  // With the beacon states: this beacon's slot and state indices, and the
  // range's gradient over the whole shared state (position, the survey
  // error -h, the range error 1) per particle.
  const int slot = static_cast<int>(b - manifest_->beacons.data());
  const bool beacons = !beacon_.empty();
  const int ip = beacons ? kernel_filter_.beacon_position_index(slot) : -1,
            ir = beacons ? kernel_filter_.beacon_range_index(slot) : -1;
  std::vector<Linearised> lin(xy_.size());
  std::vector<Eigen::VectorXd> gain(beacons ? xy_.size() : 0);
  for (size_t i = 0; i < xy_.size(); ++i) {
    Eigen::Vector3d d =
        Eigen::Vector3d(xy_[i].x(), xy_[i].y(), depth) - b->position_m;
    double e = 0;
    if (beacons) {
      const std::vector<double>& bk = beacon_[i];
      if (ip >= 0) d.head<2>() -= Eigen::Vector2d(bk[3 * slot], bk[3 * slot + 1]);
      if (ir >= 0) e = bk[3 * slot + 2];
    }
    const double range = std::max(d.norm(), 1e-6);
    lin[i].h = d.head<2>() / range;
    lin[i].innovation = r.range_m - range - e;
    if (!beacons) {
      lin[i].var =
          var + (kernel() ? lin[i].h.dot(P.topLeftCorner<2, 2>() * lin[i].h) : 0);
      continue;
    }
    Eigen::VectorXd H = Eigen::VectorXd::Zero(P.rows());
    H.head<2>() = lin[i].h;
    if (ip >= 0) H.segment<2>(ip) = -lin[i].h;
    if (ir >= 0) H(ir) = 1;
    gain[i] = P * H;  // P H', the kernel's move per unit of innovation / var
    lin[i].var = var + H.dot(gain[i]);
  }
  const double log_norm = -0.5 * std::log(2 * M_PI) - std::log(r.std_m);
  double inlier = 0;
  WeightRobustly(
      [&](size_t i) {
        const Linearised& l = lin[i];
        if (!kernel()) {
          const double e = l.innovation / r.std_m;
          return log_norm - 0.5 * e * e;
        }
        return -0.5 * std::log(2 * M_PI * l.var) -
               0.5 * l.innovation * l.innovation / l.var;
      },
      1,
      [&](size_t i, double rho) {
        if (!kernel()) return;
        inlier += rho;
        const Linearised& l = lin[i];
        if (beacons)
          MoveKernel(i, (rho * l.innovation / l.var) * gain[i]);
        else
          MoveKernel(i, (rho * l.innovation / l.var) * (P.leftCols<2>() * l.h));
      },
      o_.fix_outlier_prob);
  if (kernel() && inlier >= 0.5 * xy_.size())
    kernel_filter_.UpdateRange(r, b->position_m, /*planar=*/false, 0.0, 0.0,
                               beacons ? slot : -1);
  if (kernel()) UpdateHeadings();
  ++ranges_used_;
}

// Each particle's displacement since t_from against the constraint
// (LineageParticleFilter::WeightByConstraint).
void BathymetricRbpf::Handle(const LoopConstraint& lc) {
  if (o_.constraints.use_constraints &&
      WeightByConstraint(lc, o_.constraints, xy_))
    Resample();
}

PingGeometry BathymetricRbpf::Geometry(const MultibeamPing& ping) const {
  PingGeometry g;
  g.t = ping.t;
  const Eigen::Vector3d& rpy = nav().rpy_rad;
  const double depth = nav().depth_m, depth_std = nav().depth_std_m;
  const Eigen::Matrix3d R =
      QuaternionFromRollPitchYaw(rpy(0), rpy(1), rpy(2)).toRotationMatrix() *
      R_mount_;
  const Eigen::Vector3d lever =
      QuaternionFromRollPitchYaw(rpy(0), rpy(1), rpy(2)) * mount_.lever_arm_m;
  for (size_t b = 0; b < ping.beams.size(); b += o_.beam_stride) {
    const MultibeamBeam& beam = ping.beams[b];
    if (beam.quality <= 0 || beam.range_m <= 0) continue;
    const Eigen::Vector3d d = R * BeamDirection(beam);
    const Eigen::Vector3d v = lever + beam.range_m * d;
    g.offset.emplace_back(static_cast<float>(v.x()), static_cast<float>(v.y()));
    g.depth.push_back(static_cast<float>(depth + v.z()));
    // Range noise projected on the vertical, plus the depth sensor's.
    const double sr = o_.range_std_fraction * beam.range_m * std::fabs(d.z());
    g.var.push_back(static_cast<float>(sr * sr + depth_std * depth_std + 1e-6));
  }
  return g;
}

// Algorithm 3: joint likelihood over the soundings that every qualifying
// particle's map can predict.
void BathymetricRbpf::Weight(const PingGeometry& g) {
  const int n = static_cast<int>(xy_.size()), B = static_cast<int>(g.size());
  loglik_.resize(static_cast<size_t>(n) * B);
  diff_.resize(static_cast<size_t>(n) * B);
  counts_.assign(n, 0);
  const int bmin =
      std::max(1, static_cast<int>(std::ceil(B * o_.overlap_fraction)));
  // Soundings no particle can place on observed map are skipped; when
  // fewer than B_min remain no particle can qualify (exact shortcut).
  Eigen::Vector2d lo = xy_[0], hi = xy_[0];
  for (const auto& x : xy_) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  if (heading_errors_) {
    // A sounding at range r rotated by dyaw moves at most r |dyaw|.
    double r = 0, d = 0;
    for (const auto& o : g.offset) r = std::max(r, double(o.norm()));
    for (double y : yaw_)
      d = std::max(d, std::fabs(WrapAngle(y - g.heading_rad)));
    lo.array() -= r * d + 1e-3, hi.array() += r * d + 1e-3;
  }
  map_->ActiveSoundings(g, lo, hi, &active_);
  if (std::accumulate(active_.begin(), active_.end(), 0) < bmin) return;
  if (!map_->Prepare(tree(), xy_, g, threads())) {
    ++declined_;
    return;
  }
  const auto ts0 = Clock::now();
  ParallelFor(n, threads(), [&](int b, int e) {
    PingGeometry rotated;
    if (heading_errors_) rotated = g;
    for (int i = b; i < e; ++i) {
      if (heading_errors_) RotateOffsets(g, yaw_[i] - g.heading_rad, &rotated);
      counts_[i] = map_->Score(
          tree(), tree().leaf(i), xy_[i], heading_errors_ ? rotated : g,
          &loglik_[static_cast<size_t>(i) * B],
          &diff_[static_cast<size_t>(i) * B], active_.data());
    }
  });
  score_s_ += Since(ts0);
  std::vector<char> qualifies(n, 0);
  int nq = 0;
  for (int i = 0; i < n; ++i) nq += (qualifies[i] = counts_[i] >= bmin);
  if (nq < o_.min_particles_fraction * n) return;
  // The soundings every qualifying particle scored (per-chunk flags, then
  // their AND: the same whatever the thread count).
  const int T = std::max(1, std::min(threads(), n));
  std::vector<std::vector<char>> chunk_common(T, std::vector<char>(B, 1));
  ParallelFor(T, T, [&](int tb, int te) {
    for (int t = tb; t < te; ++t)
      for (int i = static_cast<int>(static_cast<long>(n) * t / T);
           i < static_cast<long>(n) * (t + 1) / T; ++i)
        if (qualifies[i])
          for (int b = 0; b < B; ++b)
            if (std::isnan(loglik_[static_cast<size_t>(i) * B + b]))
              chunk_common[t][b] = 0;
  });
  std::vector<char> common(B, 1);
  for (const auto& cc : chunk_common)
    for (int b = 0; b < B; ++b) common[b] &= cc[b];
  const int ncommon = std::accumulate(common.begin(), common.end(), 0);
  if (ncommon < bmin) return;
  std::vector<double> L(n, 0.0);
  ParallelFor(n, threads(), [&](int pb, int pe) {
    for (int i = pb; i < pe; ++i) {
      if (!qualifies[i]) continue;
      for (int b = 0; b < B; ++b)
        if (common[b]) {
          L[i] += loglik_[static_cast<size_t>(i) * B + b];
          const int bin =
              std::min(kHistBins - 1,
                       static_cast<int>(diff_[static_cast<size_t>(i) * B + b] /
                                        kHistBinM));
          ++hist_[static_cast<size_t>(i) * kHistBins + bin];
        }
    }
  });
  double lmin = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i)
    if (qualifies[i]) lmin = std::min(lmin, L[i]);
  // Algorithm 3 line 18: a particle without enough overlap is not
  // preferred: it gets the lowest weight of those that have it.
  std::vector<double>& logw = log_weights();
  for (int i = 0; i < n; ++i)
    logw[i] += o_.likelihood_exponent * (qualifies[i] ? L[i] : lmin);
  ++weightings_;
  Resample();
}

// SIR on the effective sample size; a particle's histogram follows it.
void BathymetricRbpf::Resample() {
  std::vector<int> parents;
  if (!ResampleIfDegenerate(&parents)) return;
  CopyParents(parents, &xy_);
  if (!err_.empty()) CopyParents(parents, &err_);
  if (!vel_.empty()) CopyParents(parents, &vel_);
  if (!beacon_.empty()) CopyParents(parents, &beacon_);
  if (!yaw_.empty()) CopyParents(parents, &yaw_);
  std::vector<uint32_t> hist(hist_.size());
  for (size_t k = 0; k < parents.size(); ++k)
    std::copy_n(&hist_[static_cast<size_t>(parents[k]) * kHistBins], kHistBins,
                &hist[k * kHistBins]);
  hist_ = std::move(hist);
}

// A logged ping enters the map of every lineage node that owned the
// vehicle position at that ping, once per node, at that node's position.
void BathymetricRbpf::InsertPing(int p) {
  const uint32_t step = history().ping_step(p);
  ForEachOwner(step, [&](const std::vector<Owner>& owners) {
    placed_.clear();
    for (const Owner& o : owners)
      placed_.emplace_back(o.node,
                           history().PositionAt(o.node, step).cast<double>());
    const PingGeometry& ping = history().ping(p);
    if (!heading_errors_) {
      map_->InsertMany(placed_, ping, threads());
      return;
    }
    // Each owner's soundings rotate with its heading at that step.
    PingGeometry rotated = ping;
    for (const auto& placed : placed_) {
      RotateOffsets(ping,
                    history().YawAt(placed.first, step) - ping.heading_rad,
                    &rotated);
      map_->InsertMany({placed}, rotated, threads());
    }
  });
  owners_inserted_ += static_cast<long>(placed_.size());
  history().SetInserted(p + 1);
  if (p % 64 == 0) SampleMapMemory();
}

int BathymetricRbpf::SelectParticle() {
  selected_ = ChooseParticle();
  return selected_;
}

int BathymetricRbpf::ChooseParticle() {
  const int n = static_cast<int>(xy_.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  const std::vector<double>& logw = log_weights();
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return logw[a] > logw[b]; });
  if (o_.final_selection == "weight" || n == 1) return order[0];
  if (o_.final_selection == "online") {
    // Histograms of |observation - prediction| built during weighting.
    size_t n_errors = std::numeric_limits<size_t>::max();
    for (int i = 0; i < n; ++i)
      n_errors = std::min<size_t>(
          n_errors, std::accumulate(
                        &hist_[static_cast<size_t>(i) * kHistBins],
                        &hist_[static_cast<size_t>(i) * kHistBins] + kHistBins,
                        size_t{0}));
    if (n_errors == 0) return order[0];
    int best = order[0];
    double best_score = std::numeric_limits<double>::infinity();
    for (int i : order) {
      double taken = 0, sum = 0;
      for (int bin = kHistBins - 1; bin >= 0 && taken < n_errors; --bin) {
        const double c = std::min<double>(
            hist_[static_cast<size_t>(i) * kHistBins + bin], n_errors - taken);
        sum += c * (bin + 0.5) * kHistBinM;
        taken += c;
      }
      if (sum / n_errors < best_score) best_score = sum / n_errors, best = i;
    }
    selection_error_m_ = best_score;
    return best;
  }
  // Offline (Algorithm 5) over the best-weighted candidates.
  const int k = std::min(n, o_.offline_candidates);
  // Only each candidate's cell errors are kept (the maps of a long mission
  // are large); candidates with the same trajectory are scored once.
  std::vector<std::vector<double>> errors(k);
  std::vector<std::vector<Eigen::Vector2f>> paths;
  std::vector<int> path_of(k);
  RegistrationErrorOptions ro;
  ro.cell_m = SelectionCellM();
  for (int c = 0; c < k; ++c) {
    std::vector<Eigen::Vector2f> path =
        history().Path(tree(), tree().leaf(order[c]));
    const auto same = std::find(paths.begin(), paths.end(), path);
    if (same != paths.end()) {
      errors[c] = errors[path_of[same - paths.begin()]];
      continue;
    }
    const std::vector<float> yaw =
        heading_errors_ ? history().YawPath(tree(), tree().leaf(order[c]))
                        : std::vector<float>();
    // The candidate's soundings georeferenced one ping at a time, on each
    // of the registration error's passes (not all held at once).
    GeoPing ping;
    const GeoPingSource pings = [&](const GeoPingVisitor& visit) {
      for (int p = 0; p < history().pings(); ++p) {
        const PingGeometry& g = history().ping(p);
        const uint32_t step = history().ping_step(p);
        const Eigen::Vector2f x = path[step];
        const Eigen::Rotation2Df R(yaw.empty() ? 0.f
                                               : yaw[step] - g.heading_rad);
        ping.t = g.t;
        ping.points.clear();
        for (size_t b = 0; b < g.size(); ++b) {
          const Eigen::Vector2f o = R * g.offset[b];
          ping.points.emplace_back(x.x() + o.x(), x.y() + o.y(), g.depth[b]);
        }
        visit(ping);
      }
      return Status::Ok();
    };
    RegistrationErrorResult r;
    ComputeRegistrationError(pings, ro, &r);
    errors[c] = std::move(r.errors_m);
    path_of[paths.size()] = c;
    paths.push_back(std::move(path));
  }
  size_t n_errors = std::numeric_limits<size_t>::max();
  for (const auto& e : errors) n_errors = std::min(n_errors, e.size());
  int best = order[0];
  double best_score = std::numeric_limits<double>::infinity();
  for (int c = 0; c < k; ++c) {
    const double score = MeanOfLargest(errors[c], n_errors);
    if (score < best_score) best_score = score, best = order[c];
  }
  selection_error_m_ = n_errors > 0 ? best_score : -1;
  return best;
}

}  // namespace auvslam
