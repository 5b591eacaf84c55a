// `iceberg`: bathymetric distributed particle SLAM in a drifting, rotating
// ice frame (NTNU SAMCoT 2016, slides "The AUV ice mapping problem" and
// "Ice mapping SLAM algorithm"; the map of Barkby et al. 2011/2012 §3).
//
// Each particle holds the AUV's planar position in the ice frame and the
// ice's yaw psi and yaw rate r (sampled through the Gauss-Markov model of
// ice_motion.h), and, Rao-Blackwellised, a Kalman filter over the ice's
// world position and velocity (linear given psi). The ice frame is the
// world frame at the start of the run (the ice's pose is 0 then). The DVL
// tracks the ice, so the navigation increment is the AUV's motion relative
// to the ice: along the world heading less psi in the ice frame. The keel
// map is the distributed-particle grid (DpGridMap) in the ice frame,
// reached through the lineage filter's ancestry tree; a multibeam ping
// weights every particle by the joint likelihood of its soundings over its
// map (Barkby et al. 2012 Algorithm 3) and enters the maps map_delay_s
// later. Earth-frame fixes (GPS, USBL) measure the ice origin plus the
// rotated ice-frame position: they weight each particle by its filter's
// predictive density (robust) and update that filter.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

#include "backend/backend.h"
#include "backend/rbpf/dp_grid_map.h"
#include "backend/rbpf/ice_motion.h"
#include "backend/rbpf/lineage_filter.h"
#include "datasets/config_binder.h"
#include "datasets/pose_layout.h"
#include "datasets/se2.h"
#include "datasets/se3.h"
#include "frontend/backend_common.h"
#include "frontend/swath_raytrace.h"

namespace auvslam {
namespace {

constexpr double kDegPerHour = M_PI / 180 / 3600;  // rad/s of 1 deg/h

// The ping keys as rbpf-grid's, except the tempered likelihood_exponent
// (0.1): the pings then resample less often, so the cloud keeps its spread
// of yaw rates until revisits can tell them apart.
struct IcebergBackendOptions : PingWeightingOptions {
  LineageFilterOptions lineage;
  DpGridOptions map;  // cell_m, model_std_m, outlier_prob (ice frame)
  // Ice model (NTNU SAMCoT 2016, slide "Propagate"): time constants T (s)
  // and white-noise stds sigma of the velocity (m/s per sqrt(s), both
  // axes) and of the yaw rate (deg/h per sqrt(s)); the priors at the start
  // are zero-mean with these stds. The time constants default to 10^4 s, a
  // drift that persists over a mission: a T shorter than the berg's pulls
  // the estimate towards zero between fixes, a longer one only lags.
  double ice_velocity_time_constant_s = 1e4;
  double ice_velocity_noise_std = 2e-4;
  double ice_velocity_prior_std_mps = 0.3;
  double ice_yaw_rate_time_constant_s = 1e4;
  double ice_yaw_rate_noise_std_degph = 0.005;
  double ice_yaw_rate_prior_std_degph = 5;
  // Kernel smoothing of the yaw rate at each resampling (Liu & West 2001):
  // the discount delta in (0, 1]; 1: none.
  double yaw_rate_kernel_discount = 0.98;
  // Earth-frame fixes (GPS, USBL) weight the particles and update their ice
  // filters: a mixture with a uniform outlier density of this prior
  // probability over a square of this width (m).
  bool use_fixes = true;
  double fix_outlier_prob = 0.05;
  double fix_outlier_window_m = 100;
  IcebergBackendOptions() { likelihood_exponent = 0.1; }
  template <class B>
  void Bind(B& b) {
    lineage.Bind(b, [&] {
      map.Bind(b);
      PingWeightingOptions::Bind(b);
      BindIce(b);
    });
  }
  template <class B>
  void BindIce(B& b) {
    b.Field("ice_velocity_time_constant_s", &ice_velocity_time_constant_s);
    b.Field("ice_velocity_noise_std", &ice_velocity_noise_std);
    b.Field("ice_velocity_prior_std_mps", &ice_velocity_prior_std_mps);
    b.Field("ice_yaw_rate_time_constant_s", &ice_yaw_rate_time_constant_s);
    b.Field("ice_yaw_rate_noise_std_degph", &ice_yaw_rate_noise_std_degph);
    b.Field("ice_yaw_rate_prior_std_degph", &ice_yaw_rate_prior_std_degph);
    b.Check(ice_velocity_time_constant_s > 0, "ice_velocity_time_constant_s",
            "must be > 0");
    b.Check(ice_yaw_rate_time_constant_s > 0, "ice_yaw_rate_time_constant_s",
            "must be > 0");
    b.Check(ice_velocity_noise_std >= 0, "ice_velocity_noise_std",
            "must be >= 0");
    b.Check(ice_yaw_rate_noise_std_degph >= 0, "ice_yaw_rate_noise_std_degph",
            "must be >= 0");
    b.Check(ice_velocity_prior_std_mps >= 0, "ice_velocity_prior_std_mps",
            "must be >= 0");
    b.Check(ice_yaw_rate_prior_std_degph >= 0, "ice_yaw_rate_prior_std_degph",
            "must be >= 0");
    b.Field("yaw_rate_kernel_discount", &yaw_rate_kernel_discount);
    b.Check(yaw_rate_kernel_discount > 1.0 / 3 && yaw_rate_kernel_discount <= 1,
            "yaw_rate_kernel_discount", "must be in (1/3, 1]");
    b.Field("use_fixes", &use_fixes);
    b.Field("fix_outlier_prob", &fix_outlier_prob);
    b.Field("fix_outlier_window_m", &fix_outlier_window_m);
    b.Check(fix_outlier_prob >= 0 && fix_outlier_prob < 1, "fix_outlier_prob",
            "must be in [0, 1)");
    b.Check(fix_outlier_window_m > 0, "fix_outlier_window_m", "must be > 0");
  }
};

// `out` = `g` with its offsets rotated by `dyaw` (rad) about the vehicle.
void RotateIceOffsets(const PingGeometry& g, double dyaw, PingGeometry* out) {
  const float c = static_cast<float>(std::cos(dyaw)),
              s = static_cast<float>(std::sin(dyaw));
  for (size_t b = 0; b < g.size(); ++b) {
    const Eigen::Vector2f& o = g.offset[b];
    out->offset[b] = {c * o.x() - s * o.y(), s * o.x() + c * o.y()};
  }
}

// Whether a sensor's boresight (its z axis) points up in the body frame.
bool LooksUp(const StreamInfo& s) {
  const Eigen::Vector3d boresight =
      QuaternionFromRollPitchYaw(s.mount.rpy_rad(0), s.mount.rpy_rad(1),
                                 s.mount.rpy_rad(2)) *
      Eigen::Vector3d::UnitZ();
  return boresight.z() < 0;
}

// The dataset must be what the model assumes: world NED, an upward-looking
// multibeam (a keel above the vehicle) and a DVL tracking the ice, and a
// heading sensor giving the world heading.
Status CheckIcebergDataset(const BackendContext& c) {
  const Manifest& m = c.manifest();
  const std::string where = c.dataset->dir() + ": iceberg ";
  if (m.world_frame != "ned")
    return Status::InvalidInput(where + "needs world_frame ned (got '" +
                                m.world_frame +
                                "'): the ice moves in the earth's NED frame");
  if (!m.Has(StreamKind::kDvl))
    return Status::InvalidInput(
        where +
        "needs a dvl stream tracking the ice (velocity relative to "
        "the ice)");
  if (!m.Has(StreamKind::kAttitude))
    return Status::InvalidInput(where +
                                "needs an attitude stream (world heading)");
  const StreamInfo* mb = m.Find(StreamKind::kMultibeam);
  if (!mb)
    return Status::InvalidInput(where + "needs a multibeam stream (the keel)");
  if (!LooksUp(*mb))
    return Status::InvalidInput(
        where + "needs an upward-looking multibeam (manifest line " +
        std::to_string(mb->manifest_line) +
        ": its mount looks down, so its soundings are of the seabed, which "
        "does not move with the ice)");
  return Status::Ok();
}

// The particle filter in the ice frame (on the one lineage filter).
class IcebergFilter : public LineageParticleFilter {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<IcebergBackendOptions>(c, yaml);
  }
  Status Start(const BackendContext& c) override;
  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }
  // The weighted mean of the ice's state at every step.
  const std::vector<IceEstimateSample>& samples() const { return samples_; }
  // The earth-frame trajectory of `particle` (after Finish: the selected
  // one): at each step of `in_ice` (Finish's ice-frame trajectory), the
  // particle's own ice origin plus its rotated ice-frame position (its
  // filter's mean), the navigation's world heading, and the cloud's
  // earth-frame position covariance at that step.
  std::vector<StampedPose> EarthTrajectory(
      int particle, const std::vector<StampedPose>& in_ice) const;

 private:
  void Handle(const OdometryIncrement& inc);
  void Handle(const MultibeamPing& ping);
  void Handle(const PositionFixRecord& f);
  // LBL ranges (earth-fixed beacons, not modelled), landmarks, sonar and
  // laser scans and loop-closure constraints are ignored explicitly.
  void Handle(const LblRangeRecord&) {}
  void Handle(const LandmarkObservation&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}
  void Handle(const LoopConstraint&) {}
  PingGeometry Geometry(const MultibeamPing& ping, double heading) const;
  void Weight(const PingGeometry& g);
  void Resample();
  void InsertPing(int p);
  void BeforeSelection() override;
  void AddCounters(std::map<std::string, double>* counters) const override;
  // Every particle's heading in the ice frame (world heading less psi).
  void UpdateHeadings();
  void Record(Time t);

  IcebergBackendOptions o_;
  DpGridMap* map_ = nullptr;  // owned by the lineage filter
  Eigen::Matrix3d R_mount_ = Eigen::Matrix3d::Identity();
  SensorMount mount_;
  std::vector<Eigen::Vector2d> xy_;  // AUV in the ice frame, m
  std::vector<double> yaw_;          // AUV heading in the ice frame, rad
  std::vector<IceYawState> ice_yaw_;
  std::vector<IceTranslationFilter> ice_xy_;
  std::vector<IceEstimateSample> samples_;
  // Per step (as samples_): the cloud's earth-frame position covariance,
  // m^2: the mixture of the particles' ice-origin filters and the spread of
  // their earth positions.
  std::vector<Eigen::Matrix2d> earth_cov_;
  std::vector<float> loglik_, diff_;
  std::vector<int> counts_;
  std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>> placed_;
  long pings_ = 0, weightings_ = 0, fixes_used_ = 0, fixes_rejected_ = 0;
  long owners_inserted_ = 0;
};

Status IcebergFilter::Start(const BackendContext& c) {
  if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
  if (Status s = CheckIcebergDataset(c); !s.ok()) return s;
  mount_ = c.manifest().Find(StreamKind::kMultibeam)->mount;
  R_mount_ = QuaternionFromRollPitchYaw(mount_.rpy_rad(0), mount_.rpy_rad(1),
                                        mount_.rpy_rad(2))
                 .toRotationMatrix();
  auto map = std::make_unique<DpGridMap>(o_.map, &history());
  map_ = map.get();
  StartLineages(c, o_.lineage, 0x6963 /* "ic" */, std::move(map),
                /*headings=*/true);
  const int n = o_.lineage.particles;
  xy_.assign(n, c.start.position_m.head<2>());
  ice_yaw_.assign(n, IceYawState{});
  ice_xy_.assign(n, IceTranslationFilter{});
  const double sv = o_.ice_velocity_prior_std_mps;
  for (int i = 0; i < n; ++i) {
    ice_yaw_[i].rate_radps =
        rng().Gaussian(0, o_.ice_yaw_rate_prior_std_degph * kDegPerHour);
    ice_xy_[i].cov.bottomRightCorner<2, 2>() =
        sv * sv * Eigen::Matrix2d::Identity();
  }
  UpdateHeadings();
  Record(c.start.t);
  return Status::Ok();
}

void IcebergFilter::UpdateHeadings() {
  yaw_.resize(xy_.size());
  for (size_t i = 0; i < xy_.size(); ++i)
    yaw_[i] = WrapAngle(nav().rpy_rad(2) - ice_yaw_[i].yaw_rad);
}

// A step of every particle's lineage (its ice-frame position and heading,
// and its earth-frame position: ice origin + R(psi) * ice-frame position)
// and the cloud's ice estimate: the weighted mean and spread (velocity and
// earth position: the mixture of the particles' filters).
void IcebergFilter::Record(Time t) {
  RecordStep(t, xy_, yaw_);
  const std::vector<double> w = NormalizeLogWeights(log_weights());
  std::vector<Eigen::Vector2d> earth(xy_.size());
  Eigen::Vector2d earth_mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < xy_.size(); ++i) {
    earth[i] = ice_xy_[i].mean.head<2>() +
               SE2(0, 0, ice_yaw_[i].yaw_rad).rotation() * xy_[i];
    history().RecordAux(tree().leaf(static_cast<int>(i)),
                        earth[i].cast<float>());
    earth_mean += w[i] * earth[i];
  }
  Eigen::Matrix2d earth_cov = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < xy_.size(); ++i) {
    const Eigen::Vector2d d = earth[i] - earth_mean;
    earth_cov += w[i] * (ice_xy_[i].cov.topLeftCorner<2, 2>() + d * d.transpose());
  }
  IceEstimateSample s;
  s.t = t;
  double c = 0, sn = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    s.pose.head<2>() += w[i] * ice_xy_[i].mean.head<2>();
    s.velocity.head<2>() += w[i] * ice_xy_[i].mean.tail<2>();
    s.velocity(2) += w[i] * ice_yaw_[i].rate_radps;
    c += w[i] * std::cos(ice_yaw_[i].yaw_rad);
    sn += w[i] * std::sin(ice_yaw_[i].yaw_rad);
  }
  s.pose(2) = std::atan2(sn, c);
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector2d d = ice_xy_[i].mean.tail<2>() - s.velocity.head<2>();
    const double dr = ice_yaw_[i].rate_radps - s.velocity(2);
    var.head<2>() +=
        w[i] * (d.cwiseProduct(d) + ice_xy_[i].cov.diagonal().tail<2>());
    var(2) += w[i] * dr * dr;
  }
  s.velocity_std = var.cwiseSqrt();
  if (!samples_.empty() && samples_.back().t == t) {
    samples_.back() = s;
    earth_cov_.back() = earth_cov;
  } else {
    samples_.push_back(s);
    earth_cov_.push_back(earth_cov);
  }
}

std::vector<StampedPose> IcebergFilter::EarthTrajectory(
    int particle, const std::vector<StampedPose>& in_ice) const {
  const std::vector<Eigen::Vector2f> earth =
      history().AuxPath(tree(), tree().leaf(particle));
  std::vector<StampedPose> out;
  out.reserve(in_ice.size());
  size_t k = 0;
  for (const StampedPose& p : in_ice) {
    // Steps and samples share their times (one sample per recorded step).
    while (k + 1 < samples_.size() && samples_[k].t < p.t) ++k;
    const Eigen::Vector3d rpy = RollPitchYawFromQuaternion(p.pose.quaternion());
    const Eigen::Vector3d xyz(earth[k].x(), earth[k].y(),
                              p.pose.translation().z());
    out.push_back(PlanarTrajectoryPose(p.t, xyz, rpy(0), rpy(1),
                                       StepYaw(static_cast<uint32_t>(k)),
                                       earth_cov_[k], kPose6Xy));
  }
  return out;
}

// Propagate (NTNU SAMCoT 2016, slide "Propagate"): the ice's yaw and rate
// by the exact Gauss-Markov step, its translation filter likewise, and the
// AUV by the DVL's ice-relative increment along its ice-frame heading.
void IcebergFilter::Handle(const OdometryIncrement& inc) {
  const PlanarIncrement& p = inc.increment;
  const double dt = (p.t_to - p.t_from).seconds();
  Eigen::LLT<Eigen::Matrix2d> llt(p.covariance.topLeftCorner<2, 2>() *
                                      o_.motion_noise_scale +
                                  1e-18 * Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d L = llt.matrixL();
  const Eigen::Vector2d mean = p.delta.translation();
  const double yaw_world = nav().rpy_rad(2);
  if (dt > 0) {
    const GaussMarkovStep vstep = DiscretizeGaussMarkov(
        o_.ice_velocity_time_constant_s, o_.ice_velocity_noise_std, dt);
    const GaussMarkovStep rstep = DiscretizeGaussMarkov(
        o_.ice_yaw_rate_time_constant_s,
        o_.ice_yaw_rate_noise_std_degph * kDegPerHour, dt);
    for (size_t i = 0; i < xy_.size(); ++i) {
      const double psi0 = ice_yaw_[i].yaw_rad;
      const Eigen::Vector2d n = GaussianVector<2>(rng());
      xy_[i] += Eigen::Rotation2Dd(yaw_world - psi0) * (mean + L * n);
      SampleYawStep(rstep, rng(), &ice_yaw_[i]);
      ice_xy_[i].Predict(vstep,
                         psi0 + 0.5 * WrapAngle(ice_yaw_[i].yaw_rad - psi0));
    }
  }
  FollowNavigation(inc);
  UpdateHeadings();
  Record(p.t_to);
}

// The soundings relative to the vehicle in the ice frame at `heading` (the
// AUV's ice-frame heading), with the range noise projected on the vertical.
PingGeometry IcebergFilter::Geometry(const MultibeamPing& ping,
                                     double heading) const {
  PingGeometry g;
  g.t = ping.t;
  g.heading_rad = static_cast<float>(heading);
  const Eigen::Vector3d& rpy = nav().rpy_rad;
  const Eigen::Quaterniond q =
      QuaternionFromRollPitchYaw(rpy(0), rpy(1), heading);
  const Eigen::Matrix3d R = q.toRotationMatrix() * R_mount_;
  const Eigen::Vector3d lever = q * mount_.lever_arm_m;
  const double depth_std = nav().depth_std_m;
  for (size_t b = 0; b < ping.beams.size(); b += o_.beam_stride) {
    const MultibeamBeam& beam = ping.beams[b];
    if (beam.quality <= 0 || beam.range_m <= 0) continue;
    const Eigen::Vector3d d = R * BeamDirection(beam);
    const Eigen::Vector3d v = lever + beam.range_m * d;
    g.offset.emplace_back(static_cast<float>(v.x()), static_cast<float>(v.y()));
    g.depth.push_back(static_cast<float>(nav().depth_m + v.z()));
    const double sr = o_.range_std_fraction * beam.range_m * std::fabs(d.z());
    g.var.push_back(static_cast<float>(sr * sr + depth_std * depth_std + 1e-6));
  }
  return g;
}

void IcebergFilter::Handle(const MultibeamPing& ping) {
  ++pings_;
  // The geometry at the cloud's mean ice-frame heading; each particle
  // rotates it by its own difference from it.
  double c = 0, s = 0;
  for (double y : yaw_) c += std::cos(y), s += std::sin(y);
  auto geo = std::make_shared<PingGeometry>(Geometry(ping, std::atan2(s, c)));
  ParticleHistory& h = history();
  while (h.inserted() < h.pings() &&
         h.ping(h.inserted()).t.seconds() < ping.t.seconds() - o_.map_delay_s)
    InsertPing(h.inserted());
  // The cloud's circle, widened by how far the rotation moves a sounding
  // (r |dyaw|), bounds every particle's footprint (DpGridMap::Settle).
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& x : xy_) m += x;
  m /= static_cast<double>(xy_.size());
  double r2 = 0, range = 0, dyaw = 0;
  for (const auto& x : xy_) r2 = std::max(r2, (x - m).squaredNorm());
  for (const auto& o : geo->offset) range = std::max(range, double(o.norm()));
  for (double y : yaw_)
    dyaw = std::max(dyaw, std::fabs(WrapAngle(y - geo->heading_rad)));
  PingPlace place;
  place.cloud_mean = m.cast<float>();
  place.cloud_radius_m =
      static_cast<float>(std::sqrt(r2) + range * dyaw) + 1e-3f;
  place.dr = m.cast<float>();
  h.AddPing(geo, place);
  if (geo->size() > 0) Weight(*geo);
}

// Weight (NTNU SAMCoT 2016, slide "Weighting"; Barkby et al. 2012
// Algorithm 3): the joint likelihood of the soundings every qualifying
// particle's map predicts; a particle without B_min of them gets the
// lowest weight of those that have them.
void IcebergFilter::Weight(const PingGeometry& g) {
  const int n = static_cast<int>(xy_.size()), B = static_cast<int>(g.size());
  loglik_.resize(static_cast<size_t>(n) * B);
  diff_.resize(static_cast<size_t>(n) * B);
  counts_.assign(n, 0);
  const int bmin =
      std::max(1, static_cast<int>(std::ceil(B * o_.overlap_fraction)));
  if (!map_->Prepare(tree(), xy_, g, threads())) return;
  PingGeometry rotated = g;
  for (int i = 0; i < n; ++i) {
    RotateIceOffsets(g, yaw_[i] - g.heading_rad, &rotated);
    counts_[i] = map_->Score(tree(), tree().leaf(i), xy_[i], rotated,
                             &loglik_[static_cast<size_t>(i) * B],
                             &diff_[static_cast<size_t>(i) * B]);
  }
  std::vector<char> common(B, 1);
  int nq = 0;
  for (int i = 0; i < n; ++i) {
    if (counts_[i] < bmin) continue;
    ++nq;
    for (int b = 0; b < B; ++b)
      if (std::isnan(loglik_[static_cast<size_t>(i) * B + b])) common[b] = 0;
  }
  if (nq < o_.min_particles_fraction * n) return;
  if (std::accumulate(common.begin(), common.end(), 0) < bmin) return;
  std::vector<double> L(n, 0.0);
  double lmin = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    if (counts_[i] < bmin) continue;
    for (int b = 0; b < B; ++b)
      if (common[b]) L[i] += loglik_[static_cast<size_t>(i) * B + b];
    lmin = std::min(lmin, L[i]);
  }
  std::vector<double>& logw = log_weights();
  for (int i = 0; i < n; ++i)
    logw[i] += o_.likelihood_exponent * (counts_[i] >= bmin ? L[i] : lmin);
  SubtractMaxLogWeight();
  ++weightings_;
  Resample();
}

// SIR (slide "Resampling"); a particle's ice state follows it.
void IcebergFilter::Resample() {
  std::vector<int> parents;
  if (!ResampleIfDegenerate(&parents)) return;
  CopyParents(parents, &xy_);
  CopyParents(parents, &yaw_);
  CopyParents(parents, &ice_yaw_);
  CopyParents(parents, &ice_xy_);
  if (o_.yaw_rate_kernel_discount >= 1) return;
  // Liu & West 2001 (kernel shrinkage): the copies' yaw rates shrink towards
  // the mean and take a kernel draw, so the cloud keeps its spread of a state
  // the fixes do not observe (a = (3 delta - 1) / (2 delta), h^2 = 1 - a^2).
  const double delta = o_.yaw_rate_kernel_discount;
  const double a = (3 * delta - 1) / (2 * delta), h = std::sqrt(1 - a * a);
  double m = 0, v = 0;
  for (const IceYawState& y : ice_yaw_) m += y.rate_radps;
  m /= static_cast<double>(ice_yaw_.size());
  for (const IceYawState& y : ice_yaw_)
    v += (y.rate_radps - m) * (y.rate_radps - m);
  const double sd = std::sqrt(v / static_cast<double>(ice_yaw_.size()));
  for (IceYawState& y : ice_yaw_) {
    const double n = rng().Gaussian();
    y.rate_radps = a * y.rate_radps + (1 - a) * m + h * sd * n;
  }
}

// An earth-frame fix z of the AUV = ice origin + R(psi) * ice-frame
// position: per particle a linear measurement of its ice filter, weighted
// by (1 - eps) N(z; predicted, P_xy + R) + eps / W^2; the filter takes
// the update when the fix is more likely an inlier.
void IcebergFilter::Handle(const PositionFixRecord& f) {
  if (!o_.use_fixes) return;
  const Eigen::Matrix2d R = f.covariance_m2.topLeftCorner<2, 2>();
  // A fix without a positive-definite covariance says nothing; with one,
  // every particle's predictive covariance P_xy + R is positive definite.
  if (Eigen::LLT<Eigen::Matrix2d>(R).info() != Eigen::Success) return;
  std::vector<Eigen::Vector2d> z(xy_.size());
  long inliers = 0;
  AddRobustLogLikelihood(
      [&](size_t i) {
        const IceTranslationFilter& k = ice_xy_[i];
        z[i] = f.position_m.head<2>() -
               SE2(0, 0, ice_yaw_[i].yaw_rad).rotation() * xy_[i];
        const Eigen::LLT<Eigen::Matrix2d> llt(k.cov.topLeftCorner<2, 2>() + R);
        const Eigen::Vector2d w = llt.matrixL().solve(z[i] - k.mean.head<2>());
        return -std::log(2 * M_PI) -
               std::log(llt.matrixL().toDenseMatrix().diagonal().prod()) -
               0.5 * w.squaredNorm();
      },
      2, o_.fix_outlier_window_m, o_.fix_outlier_prob,
      [&](size_t i, double rho) {
        if (rho >= 0.5 && ice_xy_[i].Update(z[i], R)) ++inliers;
      });
  (2 * inliers >= static_cast<long>(xy_.size()) ? fixes_used_
                                                : fixes_rejected_)++;
  Resample();
}

// A logged ping enters the map of every lineage node that owned the
// vehicle's position at that ping (slide "Update"), once per node, with
// the soundings rotated to that node's ice-frame heading.
void IcebergFilter::InsertPing(int p) {
  const uint32_t step = history().ping_step(p);
  ForEachOwner(step, [&](const std::vector<Owner>& owners) {
    const PingGeometry& ping = history().ping(p);
    PingGeometry rotated = ping;
    for (const Owner& o : owners) {
      RotateIceOffsets(ping, history().YawAt(o.node, step) - ping.heading_rad,
                       &rotated);
      placed_.assign(
          1, {o.node, history().PositionAt(o.node, step).cast<double>()});
      map_->InsertMany(placed_, rotated, threads());
    }
    owners_inserted_ += static_cast<long>(owners.size());
  });
  history().SetInserted(p + 1);
  if (p % 64 == 0) SampleMapMemory();
}

void IcebergFilter::BeforeSelection() {
  while (history().inserted() < history().pings())
    InsertPing(history().inserted());
}

void IcebergFilter::AddCounters(std::map<std::string, double>* counters) const {
  auto& c = *counters;
  c["pings"] = pings_;
  c["weightings"] = weightings_;
  c["fixes_used"] = fixes_used_;
  c["fixes_rejected"] = fixes_rejected_;
  c["map_owners_per_ping"] =
      history().inserted()
          ? static_cast<double>(owners_inserted_) / history().inserted()
          : 0.0;
}

// The backend: the filter's result (in the ice frame) becomes the ice-frame
// trajectory; the world trajectory is the selected particle's earth-frame
// path (its own ice pose composed with its ice-frame position) with the
// cloud's earth-frame covariance; the cloud snapshots are carried into the
// world by the cloud's weighted mean ice pose at their time.
class IcebergBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return filter_.DescribeConfig(c, yaml);
  }
  Status Start(const BackendContext& c) override { return filter_.Start(c); }
  void Process(const FrontendEvent& e) override { filter_.Process(e); }
  Status Finish(BackendResult* result) override;

 private:
  IcebergFilter filter_;
};

// The ice's pose at `t` (linear between samples, held outside them).
SE2 IcePoseAt(const std::vector<IceEstimateSample>& s, Time t) {
  const auto it = std::lower_bound(
      s.begin(), s.end(), t,
      [](const IceEstimateSample& a, Time x) { return a.t < x; });
  if (it == s.begin())
    return SE2(s.front().pose(0), s.front().pose(1), s.front().pose(2));
  if (it == s.end())
    return SE2(s.back().pose(0), s.back().pose(1), s.back().pose(2));
  const IceEstimateSample& a = *(it - 1);
  const IceEstimateSample& b = *it;
  const double span = (b.t - a.t).seconds();
  const double u = span > 0 ? (t - a.t).seconds() / span : 0;
  const Eigen::Vector2d xy = (1 - u) * a.pose.head<2>() + u * b.pose.head<2>();
  return SE2(xy.x(), xy.y(), a.pose(2) + u * WrapAngle(b.pose(2) - a.pose(2)));
}

Status IcebergBackend::Finish(BackendResult* result) {
  BackendResult in_ice;
  if (Status s = filter_.Finish(&in_ice); !s.ok()) return s;
  const std::vector<IceEstimateSample>& samples = filter_.samples();
  *result = std::move(in_ice);
  IceEstimate ice;
  ice.trajectory_ice = std::move(result->trajectory);
  ice.samples = samples;
  result->trajectory = filter_.EarthTrajectory(
      static_cast<int>(result->summary.counters.at("selected_particle")),
      ice.trajectory_ice);
  for (CloudSnapshot& snap : result->clouds) {
    const SE2 ice_pose = IcePoseAt(samples, snap.t);
    for (Eigen::Vector2f& x : snap.xy)
      x = (ice_pose * x.cast<double>()).cast<float>();
  }
  result->ice = std::move(ice);
  return Status::Ok();
}

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF(
    "iceberg",
    "bathymetric RBPF-SLAM in a drifting, rotating ice frame: AUV and ice "
    "motion, keel map in the ice frame (NTNU SAMCoT 2016)",
    IcebergBackend, [](const Manifest& m) {
      const StreamInfo* mb = m.Find(StreamKind::kMultibeam);
      return mb && LooksUp(*mb) && m.Has(StreamKind::kDvl);
    });

}  // namespace auvslam
