// The bathymetric proposal and measurement model of rbpf-grid and rbpf-traj
// (BPSLAM, Barkby et al. 2012 §3) on the lineage particle filter
// (lineage_filter.h): the two backends differ only in the map they plug in
// (a ParticleMap) and in how a ping becomes soundings.
//
// Each particle holds only [x, y] (Barkby et al. 2012 eq. 2); depth, attitude
// and velocity come from the shared navigation filter (§3.1), and each particle
// samples its motion from the filter's increment distribution, optionally
// along its own heading and speed corrected by its draw of the navigation
// errors (frontend/navigation_errors.h), or, as Gaussian kernels
// (fix_update: kernel), by its kernel's means of the errors, which fixes
// and ranges correct through one shared error-state filter. A multibeam
// ping weights every particle by the joint likelihood of its soundings that
// its map can predict (Algorithm 3, minimum overlap B_min = N_beams *
// gamma_overlap, joint likelihood over the L_min soundings common to all
// weighted particles), the set is resampled (SIR) when the effective sample
// size drops below a threshold, and the ping then enters the surviving
// particles' maps through the ancestry tree (DPM; Algorithm 4). At the end
// one particle is chosen (§3.8): offline by map registration error
// (Algorithm 5) among the best-weighted candidates, online by the
// histograms of observation/prediction differences, or by weight.
#ifndef AUVSLAM_BACKEND_RBPF_RBPF_FILTER_H_
#define AUVSLAM_BACKEND_RBPF_RBPF_FILTER_H_

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "backend/rbpf/lineage_filter.h"
#include "backend/rbpf/particle_map.h"
#include "frontend/navigation_errors.h"
#include "frontend/pose_filter.h"

namespace auvslam {

// The bathymetric model's options (both backends read them from their
// config section, with the lineage filter's).
struct BathymetricRbpfOptions : PingWeightingOptions {
  LineageFilterOptions lineage;
  // Per-particle navigation errors (all stds 0: none): each particle draws
  // its heading error and DVL scale factor and moves along its own
  // corrected heading, so the cloud spreads as the drift they cause and
  // the map picks the particles whose errors are right.
  NavigationErrorOptions errors;
  // Earth-frame aiding: GPS/USBL fixes (horizontal) and LBL ranges weight
  // the particles (robust: a mixture with a uniform outlier density).
  // false: as Barkby et al. 2012 §4, the fixes only place the start.
  bool use_fixes = false;
  // How fixes and ranges enter: "weight", each point particle is weighted
  // by the fix's robust likelihood; "kernel", each particle is a Gaussian
  // kernel whose covariance is that of one shared filter with the
  // navigation errors above as states (their means per particle, starting
  // at 0 instead of drawn): a fix moves every particle and its error means
  // by the Kalman gain (times its inlier probability) and weights it by
  // the predictive density (a Gaussian sum with a shared covariance,
  // Alspach & Sorenson 1972; the bathymetric weights score the kernel
  // means). The reported covariance is the cloud's plus the kernel's.
  std::string fix_update = "weight";
  // Kernel mode: the LBL beacons' survey and slowly varying range errors as
  // states of the shared filter too (PlanarPoseEkf::AddBeaconErrors), their
  // means per particle.
  BeaconErrorOptions beacons;
  double fix_outlier_prob = 0.05;     // prior probability of an outlier
  double fix_outlier_window_m = 100;  // width of the uniform outlier density
  // Loop-closure constraints (lineage_filter.h).
  ConstraintWeightingOptions constraints;
  std::string final_selection = "offline";  // offline | online | weight
  int offline_candidates = 8;  // best-weighted particles scored by Algorithm 5
  // Prior map (Barkby et al. 2012 §3.3): a georeferenced raster of the
  // seabed, any GDAL format, entered as the first entries of the shared
  // log, owned by the root of the ancestry tree, so every particle inherits
  // it. Empty: none. A raster without a CRS is in the world frame, columns
  // along its x and rows along its y, as the map.asc a run writes; one with
  // a CRS (map.tif, a GeoTIFF or BAG survey) must be in the UTM grid of the
  // dataset's geodetic origin (manifest metadata), and is placed in the
  // world frame through it (ned: x north, y east; enu: x east, y north).
  std::string prior_map;
  double prior_map_std_m = 0.2;  // depth std of each prior cell, m
  // The prior map's values: depth (m, positive down, as map.asc and
  // map.tif), elevation (m, positive up: negated), or auto: elevation when
  // band 1 is described as "elevation" (a BAG), depth otherwise.
  std::string prior_map_values = "auto";
  template <class B>
  void Bind(B& b) {
    lineage.Bind(b, [&] {
      PingWeightingOptions::Bind(b);
      errors.Bind(b);
      errors.BindDvlVelocity(b);
      beacons.Bind(b);
      b.Field("use_fixes", &use_fixes);
      b.Field("fix_update", &fix_update);
      b.Check((errors.dvl_gm_std_mps == 0 && !beacons.any()) ||
                  (use_fixes && fix_update == "kernel"),
              "fix_update",
              "the DVL velocity error (dvl_gm_std_mps) and the beacon errors "
              "(beacon_*) are kernel states: they need use_fixes: true and "
              "fix_update: kernel");
      b.Check(fix_update == "weight" || fix_update == "kernel", "fix_update",
              "must be weight or kernel");
      b.Check(fix_update != "kernel" || errors.any(), "fix_update",
              "kernel needs the navigation errors (heading_bias_std_deg, "
              "compass_deviation_std_deg, dvl_scale_std or heading_gm_std_deg "
              "> 0): they make the kernel's covariance");
      b.Field("fix_outlier_prob", &fix_outlier_prob);
      b.Field("fix_outlier_window_m", &fix_outlier_window_m);
      b.Check(fix_outlier_prob >= 0 && fix_outlier_prob < 1, "fix_outlier_prob",
              "must be in [0, 1)");
      b.Check(fix_outlier_window_m > 0, "fix_outlier_window_m", "must be > 0");
      constraints.Bind(b);
      b.Field("final_selection", &final_selection);
      b.Field("offline_candidates", &offline_candidates);
      b.Check(final_selection == "offline" || final_selection == "online" ||
                  final_selection == "weight",
              "final_selection", "must be offline, online or weight");
      b.Check(offline_candidates >= 1, "offline_candidates", "must be >= 1");
    });
    b.Field("prior_map", &prior_map);
    b.Field("prior_map_std_m", &prior_map_std_m);
    b.Check(prior_map_std_m > 0, "prior_map_std_m", "must be > 0");
    b.OneOf("prior_map_values", &prior_map_values,
            {"auto", "depth", "elevation"});
  }
};

// The bathymetric proposal and measurement model on the lineage filter:
// rbpf-grid and rbpf-traj derive from it and plug in their map.
class BathymetricRbpf : public LineageParticleFilter {
 public:
  void Process(const FrontendEvent& e) override;

 protected:
  // Call from Start() after reading the options: sets up the particles at
  // the start pose and takes ownership of the map.
  Status StartFilter(const std::string& name, const BackendContext& c,
                     const BathymetricRbpfOptions& options,
                     std::unique_ptr<ParticleMap> map);
  // One ping's soundings relative to the vehicle (shared by all particles).
  // Default: each beam projected with the navigation attitude and depth,
  // with the range noise projected on the vertical.
  virtual PingGeometry Geometry(const MultibeamPing& ping) const;
  // Grid cell of the offline final selection's registration error, m.
  virtual double SelectionCellM() const = 0;
  // After the last weighting, before the final selection: the map may free
  // what only weighting uses (its caches), so that the selection's
  // registration grids reuse that memory.
  virtual void ReleaseWeightingData() {}
  // Extra counters for the summary.
  virtual void AddMapCounters(std::map<std::string, double>* counters) const {
    (void)counters;
  }

  const BathymetricRbpfOptions& options() const { return o_; }
  const SensorMount& mount() const { return mount_; }
  const Eigen::Matrix3d& mount_rotation() const { return R_mount_; }

 private:
  void Handle(const OdometryIncrement& inc);
  void Handle(const MultibeamPing& ping);
  // Fixes and ranges weight the particles with use_fixes, constraints
  // with use_constraints; landmarks, sonar and laser scans are ignored
  // explicitly.
  void Handle(const PositionFixRecord& f);
  void Handle(const LblRangeRecord& r);
  void Handle(const LandmarkObservation&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}
  void Handle(const LoopConstraint& lc);
  void Weight(const PingGeometry& g);
  // Adds the robust log-likelihood of each particle's residual (a fix or a
  // range; AddRobustLogLikelihood with W = fix_outlier_window_m) to its log
  // weight and resamples when degenerate. `move(i, rho)` is called with
  // particle i's inlier probability rho (kernels move by it).
  template <class F, class M>
  void WeightRobustly(const F& gaussian_loglik, int dof, const M& move,
                      double outlier_prob);
  // Kernel mode: particle i's state moves by rho * K * innovation (K over
  // the shared filter's state, the rows of x, y and the error terms used).
  void MoveKernel(size_t i, const Eigen::VectorXd& delta);
  bool kernel() const { return o_.use_fixes && o_.fix_update == "kernel"; }
  void UpdateHeadings();
  void Resample();
  void InsertPing(int p);
  Status AddPriorMap(const BackendContext& c);
  void BeforeSelection() override;
  int SelectParticle() override;  // ChooseParticle, remembered
  int ChooseParticle();
  void AddCounters(std::map<std::string, double>* counters) const override;

  BathymetricRbpfOptions o_;
  SensorMount mount_;
  Eigen::Matrix3d R_mount_ = Eigen::Matrix3d::Identity();
  ParticleMap* map_ = nullptr;  // owned by the lineage filter
  std::vector<Eigen::Vector2d> xy_;
  NavigationErrorModel errors_{NavigationErrorOptions{}};
  PlanarPoseEkf kernel_filter_;           // kernel mode: the shared covariance
  std::array<int, 7> kernel_index_{};     // state of each error term, or -1
  std::vector<NavigationErrorDraw> err_;  // per particle, when modelled
  // Kernel mode: the shared filter's indices of the DVL velocity error
  // (x, y; -1: none), and per particle the means of it and of each
  // beacon's survey error [dx, dy] and range error (beacon_ stride 3).
  std::array<int, 2> velocity_index_{{-1, -1}};
  std::vector<Eigen::Vector2d> vel_;
  std::vector<std::vector<double>> beacon_;
  // With heading errors modelled: each particle's corrected heading, rad
  // (recorded with its positions; its soundings rotate with it).
  bool heading_errors_ = false;
  std::vector<double> yaw_;
  Eigen::Vector2d dr_xy_ = Eigen::Vector2d::Zero();  // mean increments only
  std::vector<uint32_t> hist_;
  std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>> placed_;
  std::vector<float> loglik_, diff_;
  std::vector<int> counts_;
  std::vector<char> active_;
  const Manifest* manifest_ = nullptr;
  long weightings_ = 0, pings_ = 0, declined_ = 0, owners_inserted_ = 0;
  long fixes_used_ = 0, ranges_used_ = 0;
  double selection_error_m_ = -1;
  int selected_ = -1;
  double score_s_ = 0, weight_s_ = 0;
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_RBPF_FILTER_H_
