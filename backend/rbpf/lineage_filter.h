// The lineage particle filter: the one engine of the particle-filter
// backends (distributed particle SLAM, Eliazar & Parr 2004; Barkby et al.
// 2012 §3). It owns what every such filter has: the ancestry tree
// (filters/ancestry_tree.h) through which particle maps are shared, the
// per-node trajectory segments and the shared measurement log
// (particle_history.h), the log weights, resampling on the effective sample
// size, the per-step records the trajectory is read from, the particle
// cloud snapshots and the final selection of one particle.
//
// Two plug-ins make a filter: the map (a LineageMap, per-node data that
// follows the tree) and the proposal/measurement model, which is the
// derived backend. The model owns its particles' state; it calls the
// engine at each step (RecordStep), after weighting (ResampleIfDegenerate)
// and to enter a measurement into the maps (ForEachOwner).
#ifndef AUVSLAM_BACKEND_RBPF_LINEAGE_FILTER_H_
#define AUVSLAM_BACKEND_RBPF_LINEAGE_FILTER_H_

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "backend/rbpf/particle_history.h"
#include "backend/rbpf/particle_map.h"
#include "datasets/random.h"
#include "datasets/se2.h"
#include "filters/ancestry_tree.h"
#include "filters/particles.h"

namespace auvslam {

// The options every lineage particle filter has. A backend's options embed
// one and bind it with Bind(b, model_keys): the filter's keys come first,
// then the model's (model_keys()), then snapshot_interval_s.
struct LineageFilterOptions {
  int particles = 200;
  std::string resampling =
      "systematic";            // systematic | stratified | multinomial
  double ess_threshold = 0.5;  // resample when ESS < this * N
  double snapshot_interval_s =
      60.0;                    // particle-cloud snapshots for reports (0: none)
  int max_particles = 100000;  // not a key: the backend's upper limit
  template <class B, class F>
  void Bind(B& b, const F& model_keys) {
    b.Field("particles", &particles);
    b.Field("resampling", &resampling);
    b.Field("ess_threshold", &ess_threshold);
    ResamplingScheme scheme;
    b.Check(particles >= 1 && particles <= max_particles, "particles",
            "must be in [1, " + std::to_string(max_particles) + "]");
    b.Check(ParseResamplingScheme(resampling, &scheme), "resampling",
            "must be systematic, stratified or multinomial");
    b.Check(ess_threshold > 0 && ess_threshold <= 1, "ess_threshold",
            "must be in (0, 1]");
    model_keys();
    b.Field("snapshot_interval_s", &snapshot_interval_s);
  }
};

// Loop-closure constraints in a lineage filter (a constraints file given to
// the run): each weights every particle by the robust likelihood of its own
// horizontal displacement between t_from and t_to (through its lineage), in
// the frame of its heading at t_from, against the constraint's (dx, dy) and
// covariance: (1 - eps) N + eps / W^2, eps = constraint_outlier_prob over
// W = constraint_outlier_window_m. use_constraints false: ignored.
struct ConstraintWeightingOptions {
  bool use_constraints = true;
  double constraint_outlier_prob = 0.1;
  double constraint_outlier_window_m = 100;  // uniform outlier density, m
  double constraint_time_tolerance_s = 0.5;  // placing t_from/t_to on steps
  template <class B>
  void Bind(B& b) {
    b.Field("use_constraints", &use_constraints);
    b.Field("constraint_outlier_prob", &constraint_outlier_prob);
    b.Check(constraint_outlier_prob >= 0 && constraint_outlier_prob < 1,
            "constraint_outlier_prob", "must be in [0, 1)");
    b.Field("constraint_outlier_window_m", &constraint_outlier_window_m);
    b.Check(constraint_outlier_window_m > 0, "constraint_outlier_window_m",
            "must be > 0");
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Check(constraint_time_tolerance_s >= 0, "constraint_time_tolerance_s",
            "must be >= 0");
  }
};

// How multibeam pings weight a bathymetric lineage filter's particles
// (Barkby et al. 2012 Algorithm 3; keys of rbpf-grid, rbpf-traj and
// iceberg, bound where each backend's model keys start).
struct PingWeightingOptions {
  double overlap_fraction = 0.1;  // gamma_overlap of Algorithm 3
  // Weight only when at least this fraction of particles have B_min
  // soundings over their map (others get the lowest weight of those that do).
  double min_particles_fraction = 0.5;
  int beam_stride = 1;  // use every k-th beam
  double range_std_fraction =
      0.01;  // sounding range std / range (Barkby et al. 2012 eq. 4: lambda)
  // Exponent on each ping's joint likelihood (1: the soundings are
  // independent, as NTNU 2016 models them; < 1 tempers the weights for
  // soundings that share attitude and map errors).
  double likelihood_exponent = 1.0;
  double map_delay_s =
      5.0;  // a ping enters the map this long after it is weighted
  double motion_noise_scale =
      1.0;  // multiplies the increment covariance before sampling
  template <class B>
  void Bind(B& b) {
    b.Field("overlap_fraction", &overlap_fraction);
    b.Field("min_particles_fraction", &min_particles_fraction);
    b.Field("beam_stride", &beam_stride);
    b.Field("range_std_fraction", &range_std_fraction);
    b.Field("likelihood_exponent", &likelihood_exponent);
    b.Field("map_delay_s", &map_delay_s);
    b.Field("motion_noise_scale", &motion_noise_scale);
    b.Check(overlap_fraction > 0 && overlap_fraction <= 1, "overlap_fraction",
            "must be in (0, 1]");
    b.Check(min_particles_fraction > 0 && min_particles_fraction <= 1,
            "min_particles_fraction", "must be in (0, 1]");
    b.Check(beam_stride >= 1, "beam_stride", "must be >= 1");
    b.Check(range_std_fraction > 0, "range_std_fraction", "must be > 0");
    b.Check(likelihood_exponent > 0 && likelihood_exponent <= 1,
            "likelihood_exponent", "must be in (0, 1]");
    b.Check(map_delay_s >= 0, "map_delay_s", "must be >= 0");
    b.Check(motion_noise_scale >= 0, "motion_noise_scale", "must be >= 0");
  }
};

// Per-step records of the shared navigation filter (Barkby et al. 2012
// §3.1: depth and attitude are common to all particles).
struct NavigationState {
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  double depth_m = 0, depth_std_m = 0;
  double yaw_std_rad = 0;  // 0: the heading is not observed absolutely
};

class LineageParticleFilter : public Backend, private AncestryTree::Listener {
 public:
  // Selects a particle (SelectParticle), returns its trajectory (from the
  // recorded steps and its lineage's segments) and its map, the cloud
  // snapshots and the filter's counters (plus AddCounters).
  Status Finish(BackendResult* result) final;

 protected:
  using Node = AncestryTree::Node;
  // A lineage node owning some particle's pose at a step, with the first
  // particle whose lineage it is.
  struct Owner {
    Node node;
    int particle;
  };

  // Call from Start(): N particles, one leaf each under the root, log
  // weights 0, resampling draws from substream `rng_stream` of the run
  // seed; takes the map. `headings`: the particles estimate a heading
  // (recorded with their positions). The navigation state starts at the
  // context's start pose.
  void StartLineages(const BackendContext& c,
                     const LineageFilterOptions& options, uint64_t rng_stream,
                     std::unique_ptr<LineageMap> map, bool headings);
  // A new step at `t` (or the last one again at the same t): every
  // particle's position xy[k] (and heading yaw[k] when the filter has
  // headings) enters its lineage's segment; the record keeps the cloud's
  // covariance over [x, y, yaw] and the navigation depth and attitude; a
  // cloud snapshot is taken every snapshot_interval_s.
  void RecordStep(Time t, const std::vector<Eigen::Vector2d>& xy,
                  const std::vector<double>& yaw = {});
  // The same for particles with headings.
  void RecordStep(Time t, const std::vector<SE2>& poses);
  // Each particle is a Gaussian kernel of this covariance over [x, y]
  // (m^2; zero: point particles): recorded steps add it to the cloud's.
  void SetKernelCovariance(const Eigen::Matrix2d& c) { kernel_cov_ = c; }
  // The steps recorded so far are not part of the trajectory (a prior
  // map's log entries).
  void ExcludeStepsFromTrajectory() { prior_steps_ = steps_.size(); }
  // Normalises the log weights and records the effective sample size (for
  // BackendResult::ess_over_time, at the last step's time); when it is below
  // ess_threshold * N draws the parents (`*parents`, new particle k copies
  // old particle parents[k]), resamples the tree and resets the weights.
  // The caller copies its particle state. Returns whether it resampled.
  bool ResampleIfDegenerate(std::vector<int>* parents);
  // Particle state after resampling: new particle k gets old parents[k]'s.
  template <class T>
  static void CopyParents(const std::vector<int>& parents,
                          std::vector<T>* state) {
    std::vector<T> copied(parents.size());
    for (size_t k = 0; k < parents.size(); ++k)
      copied[k] = (*state)[parents[k]];
    *state = std::move(copied);
  }
  // Keeps the log weights bounded (only their differences matter): the
  // largest becomes 0.
  void SubtractMaxLogWeight();
  // Calls insert(owners) with the distinct lineage nodes owning some
  // particle's pose at `step`, in id order (the youngest nodes' map entries
  // append at the end of id-sorted lists); timed as map insertion.
  template <class F>
  void ForEachOwner(uint32_t step, const F& insert) {
    const auto t0 = Clock::now();
    FindOwners(step);
    insert(owners_);
    insert_s_ += Since(t0);
  }
  // The recorded step nearest to `t` within `tolerance_s` (-1: none), and a
  // step's navigation heading (rad).
  int StepNear(Time t, double tolerance_s) const;
  double StepYaw(uint32_t step) const { return steps_[step].rpy.z(); }
  uint32_t last_step() const {
    return static_cast<uint32_t>(steps_.size() - 1);
  }
  // Adds each particle's robust log likelihood log((1 - eps) N_i + eps /
  // W^dof) to its log weight, then shifts the log weights (largest 0):
  // `gaussian_loglik(i)` is the Gaussian log density of particle i's
  // residual, `dof` the measurement's dimension, eps = `outlier_prob`, W =
  // `window_m`; `inlier(i, rho)` receives particle i's inlier probability.
  template <class F, class M>
  void AddRobustLogLikelihood(const F& gaussian_loglik, int dof,
                              double window_m, double outlier_prob,
                              const M& inlier) {
    const double log_eps =
        outlier_prob > 0 ? std::log(outlier_prob) - dof * std::log(window_m)
                         : -std::numeric_limits<double>::infinity();
    const double log_in = std::log1p(-outlier_prob);
    for (size_t i = 0; i < logw_.size(); ++i) {
      const double a = log_in + gaussian_loglik(i), m = std::max(a, log_eps);
      const double total =
          m + std::log(std::exp(a - m) + std::exp(log_eps - m));
      logw_[i] += total;
      inlier(i, std::exp(a - total));
    }
    SubtractMaxLogWeight();
  }
  // A loop-closure constraint (ConstraintWeightingOptions) against every
  // particle's position now, `xy_now` (the frontend ends an increment at
  // t_to just before it, so the last step must be at t_to): weights the
  // particles and counts it used, rejected (most particles' inlier
  // probability below 1/2, or a covariance that is not positive definite)
  // or unplaced (t_from or t_to on no step, or t_from before a lineage's
  // history). Returns whether it weighted them (the caller resamples).
  // Finish reports the counts (loop_closures_used, _rejected, _unplaced).
  bool WeightByConstraint(const LoopConstraint& lc,
                          const ConstraintWeightingOptions& options,
                          const std::vector<Eigen::Vector2d>& xy_now);
  // Samples the map's memory for the peak counter.
  void SampleMapMemory();
  void FollowNavigation(const OdometryIncrement& inc);

  // Hooks. The final selection (Barkby et al. 2012 §3.8); default: the
  // highest weight (the first of equals).
  virtual int SelectParticle();
  // Before the final selection (e.g. flush measurements still pending).
  virtual void BeforeSelection() {}
  virtual void AddCounters(std::map<std::string, double>* counters) const {
    (void)counters;
  }

  using Clock = std::chrono::steady_clock;
  static double Since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  }

  const LineageFilterOptions& filter_options() const { return o_; }
  int particles() const { return static_cast<int>(logw_.size()); }
  const AncestryTree& tree() const { return tree_; }
  ParticleHistory& history() { return history_; }
  const ParticleHistory& history() const { return history_; }
  std::vector<double>& log_weights() { return logw_; }
  const std::vector<double>& log_weights() const { return logw_; }
  const NavigationState& nav() const { return nav_; }
  Rng& rng() { return rng_; }
  int threads() const { return threads_; }
  double resample_seconds() const { return resample_s_; }

 private:
  struct Step {
    Time t;
    double z;
    Eigen::Vector3f rpy;
    Eigen::Matrix3f cov;  // cloud covariance over [x, y, yaw]
  };
  void FindOwners(uint32_t step);
  // Tree listener: the map first (it reads the segments), then the history.
  void Merge(Node child, Node into) override;
  void Remove(Node node) override;
  void Settle() override;
  void Relabel(const std::vector<Node>& new_id) override;

  LineageFilterOptions o_;
  ResamplingScheme scheme_ = ResamplingScheme::kSystematic;
  bool headings_ = false;
  int threads_ = 1;
  Rng rng_{1};
  ParticleHistory history_;  // segments + the shared log (maps read it)
  std::unique_ptr<LineageMap> map_;
  AncestryTree tree_;
  std::vector<double> logw_;
  NavigationState nav_;
  std::vector<Step> steps_;
  size_t prior_steps_ = 0;
  Eigen::Matrix2d kernel_cov_ = Eigen::Matrix2d::Zero();
  std::vector<CloudSnapshot> clouds_;
  std::vector<std::array<double, 3>> ess_;  // BackendResult::ess_over_time
  std::vector<uint32_t> stamp_;             // FindOwners: node seen at serial_
  uint32_t serial_ = 0;
  std::vector<Owner> owners_;
  long resamplings_ = 0;
  long constraints_used_ = 0, constraints_rejected_ = 0,
       constraints_unplaced_ = 0;
  size_t peak_map_bytes_ = 0;
  double resample_s_ = 0, insert_s_ = 0;
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_LINEAGE_FILTER_H_
