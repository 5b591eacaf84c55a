// BPSLAM's trajectory map (Barkby et al. 2012 §3.2-3.5): a particle's map is
// its trajectory (segments of it and its ancestors, ParticleHistory) linked to
// the one shared log of swaths; nothing else is stored per particle. Depths
// are predicted by GP regression (§3.4, the sparse kernel of eq. 3) on the
// particle's own past soundings near the new ones, and a sounding is
// scored by eq. (5).
//
// How the work is shared between particles without changing the answer
// beyond a stated tolerance:
// - Training data are old soundings (at least loop_min_age_s older than the
//   ping: weighting is a loop closure, §3.5) within tau_train * l of the
//   test locations. They are gathered per square tile of side l, from the
//   soundings within tau_train * l of the tile, so every test point in the
//   tile has at least the paper's training subset (a point that the
//   translation between runs moves off its tile, by at most
//   tau_train * l / 2, keeps at least half of that reach).
// - A particle's old soundings sit where its trajectory put them. Over a
//   run of consecutive old pings, particles whose positions differ from the
//   dead-reckoned ones by one translation (within rigid_tolerance_m) see
//   the same training set up to that translation, and a GP is translation
//   invariant: they share one fit, each evaluating it at its test points
//   minus its translation. Lineages that coalesced before the old pings
//   (the usual case after resampling) agree exactly. Particles whose old
//   positions do not fit a translation get a fit of their own.
// - Training soundings are averaged into cells of train_cell_fraction * l
//   (information-weighted depth, mean position) before the fit, so the
//   fit's size is bounded by the area, not by the ping rate.
// - A fit is cached by its content (tile, l, pings and their positions), so
//   consecutive pings over the same old terrain reuse it.
// - The predictive mean is exact at each particle's test point, except in
//   fits shared by 8 or more particles, where it is bilinear on a lattice
//   of l / 16 (a few mm on terrain that varies at the scale l); the
//   predictive variance is bilinear on a lattice of spacing
//   variance_lattice_fraction * l over the tile.
#ifndef AUVSLAM_BACKEND_RBPF_TRAJECTORY_MAP_H_
#define AUVSLAM_BACKEND_RBPF_TRAJECTORY_MAP_H_

#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "backend/rbpf/particle_history.h"
#include "backend/rbpf/particle_map.h"
#include "filters/gp.h"

namespace auvslam {

struct TrajectoryMapOptions {
  // Algorithm 3 line 4: no weighting while the learned length scale
  // exceeds l_max (flat terrain). §4.1: "the maximum log length scale
  // allowed for loop closing is set to (l_max = 7)", i.e. log(l / 1 m) <= 7,
  // l <= 1097 m. (§4.3.2's "minimum proximity of 2.1 m" = 0.3 x 7 reads it
  // in metres instead; the paper is ambiguous, the issue asks for the log.)
  double log_l_max = 7.0;
  // With the soundings' own variances in the GP, flat terrain also shows up
  // as a learned signal std sqrt(s0) below the noise: no weighting then.
  double min_signal_std_m = 0.05;
  // Line 9: a sounding is predicted only within tau_lc * l of the particle's
  // map (0.3 as §4.3.2); never closer than observed_radius_m, so tau_lc = 0
  // means interpolation only (inside the observed footprint).
  double tau_lc = 0.3;
  double observed_radius_m = 1.0;
  double tau_train = 1.0;  // line 10: training subset within tau_train * l
  double loop_min_age_s = 60.0;
  // §3.4 relearning: every tau_relearn seconds, on the soundings of the
  // last relearn_window_s seconds (DR-georeferenced) inside a square of
  // relearn_patch_m around the DR position, thinned to relearn_max_points.
  double relearn_interval_s = 300.0;
  double relearn_window_s = 60.0;
  double relearn_patch_m = 40.0;
  int relearn_max_points = 300;
  GpHyperparameters initial = {5.0, 1.0, 0.05};  // start of the first learning
  bool learn = true;  // false: keep `initial` for the whole mission
  double train_cell_fraction = 0.25;
  // Shared fits place a particle's old soundings within about 3x this of
  // where its own trajectory puts them (a depth error of slope x that).
  double rigid_tolerance_m = 0.05;
  double rigid_run_s = 10.0;  // old pings per translation: blocks of this long
  double variance_lattice_fraction = 0.25;
  double cache_mb = 64;
  // Error between passes that neither the soundings' variance nor the GP
  // explains (attitude, heave and sound-speed errors that differ between
  // passes), added to eq. (5)'s variance as a std, m.
  double model_std_m = 0.1;
  // Robust likelihood: eq. (5) mixed with a uniform density over
  // outlier_window_m with this probability.
  double outlier_prob = 0.01;
  double outlier_window_m = 20.0;
  template <class B>
  void Bind(B& b) {
    b.Field("log_l_max", &log_l_max);
    b.Field("min_signal_std_m", &min_signal_std_m);
    b.Field("tau_lc", &tau_lc);
    b.Field("observed_radius_m", &observed_radius_m);
    b.Field("tau_train", &tau_train);
    b.Field("loop_min_age_s", &loop_min_age_s);
    b.Field("relearn_interval_s", &relearn_interval_s);
    b.Field("relearn_window_s", &relearn_window_s);
    b.Field("relearn_patch_m", &relearn_patch_m);
    b.Field("relearn_max_points", &relearn_max_points);
    b.Field("learn", &learn);
    b.Field("initial_length_m", &initial.length_m);
    b.Field("initial_sigma0", &initial.sigma0);
    b.Field("initial_noise_std_m", &initial.noise_std_m);
    b.Field("train_cell_fraction", &train_cell_fraction);
    b.Field("rigid_tolerance_m", &rigid_tolerance_m);
    b.Field("rigid_run_s", &rigid_run_s);
    b.Field("variance_lattice_fraction", &variance_lattice_fraction);
    b.Field("cache_mb", &cache_mb);
    b.Field("model_std_m", &model_std_m);
    b.Field("outlier_prob", &outlier_prob);
    b.Check(min_signal_std_m >= 0, "min_signal_std_m", "must be >= 0");
    b.Check(tau_lc >= 0, "tau_lc", "must be >= 0");
    b.Check(observed_radius_m > 0, "observed_radius_m", "must be > 0");
    b.Check(tau_train > 0, "tau_train", "must be > 0");
    b.Check(loop_min_age_s >= 0, "loop_min_age_s", "must be >= 0");
    b.Check(relearn_interval_s > 0, "relearn_interval_s", "must be > 0");
    b.Check(relearn_window_s > 0, "relearn_window_s", "must be > 0");
    b.Check(relearn_patch_m > 0, "relearn_patch_m", "must be > 0");
    b.Check(relearn_max_points >= 20, "relearn_max_points", "must be >= 20");
    b.Check(initial.length_m > 0, "initial_length_m", "must be > 0");
    b.Check(initial.sigma0 > 0, "initial_sigma0", "must be > 0");
    b.Check(initial.noise_std_m >= 0, "initial_noise_std_m", "must be >= 0");
    b.Check(train_cell_fraction > 0 && train_cell_fraction <= 1,
            "train_cell_fraction", "must be in (0, 1]");
    b.Check(rigid_tolerance_m > 0, "rigid_tolerance_m", "must be > 0");
    b.Check(rigid_run_s > 0, "rigid_run_s", "must be > 0");
    b.Check(variance_lattice_fraction > 0 && variance_lattice_fraction <= 1,
            "variance_lattice_fraction", "must be in (0, 1]");
    b.Check(cache_mb > 0, "cache_mb", "must be > 0");
    b.Check(model_std_m >= 0, "model_std_m", "must be >= 0");
    b.Check(outlier_prob >= 0 && outlier_prob < 1, "outlier_prob",
            "must be in [0, 1)");
  }
};

class TrajectoryMap : public ParticleMap {
 public:
  TrajectoryMap(const TrajectoryMapOptions& options,
                const ParticleHistory* history)
      : o_(options), history_(history) {}
  ~TrajectoryMap() override;

  bool Prepare(const AncestryTree& tree, const std::vector<Eigen::Vector2d>& xy,
               const PingGeometry& ping, int threads) override;
  int Score(const AncestryTree& tree, AncestryTree::Node leaf,
            const Eigen::Vector2d& xy, const PingGeometry& ping, float* loglik,
            float* diff, const char* active = nullptr) const override;
  // The map is the history: inserting a ping only indexes it (the ping
  // being inserted is history->inserted()).
  void Insert(AncestryTree::Node leaf, const Eigen::Vector2d& xy,
              const PingGeometry& ping) override;
  void InsertMany(
      const std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>>& owners,
      const PingGeometry& ping, int threads) override;
  GridMap Render(const AncestryTree& tree,
                 AncestryTree::Node leaf) const override;
  size_t MemoryBytes() const override;
  size_t Entries() const override { return soundings_; }
  // Per-node data is the history's; nothing to do here.
  void Merge(AncestryTree::Node, AncestryTree::Node) override {}
  void Remove(AncestryTree::Node) override {}
  void Relabel(const std::vector<AncestryTree::Node>&) override {}

  // Frees the fit cache and the current ping's fits (weighting only; the
  // map's peak stays recorded by its owner). The next Prepare rebuilds.
  void ReleaseFits();

  const GpHyperparameters& hyperparameters() const { return h_; }
  bool learned() const { return learned_; }
  struct Counters {
    long relearns = 0, fits = 0, cache_hits = 0, own_fits = 0, groups = 0,
         prepared = 0;
  };
  const Counters& counters() const { return c_; }

  struct Fit;  // one GP over one tile's training soundings

 private:
  struct OldPings;
  // A (group, tile)'s training pings with their tile-frame positions.
  struct Need {
    int group;
    int64_t tx, ty;
    std::vector<int> pings;
    std::vector<Eigen::Vector2f> pos;  // tile frame
    Eigen::Vector2d offset;            // group frame -> tile frame
    uint64_t key;
    int members = 0;
  };
  // Prepare's steps.
  bool UpdateHyperparameters(Time t_ping);
  std::vector<int> OldPingsInView(const std::vector<Eigen::Vector2d>& xy,
                                  const PingGeometry& ping) const;
  void SplitIntoRuns(OldPings* o) const;
  void PositionsAtOldPings(const AncestryTree& tree, int n, int threads,
                           OldPings* o) const;
  void GroupParticles(int n, int threads, OldPings* o);
  std::vector<Need> TilesNeeded(const std::vector<Eigen::Vector2d>& xy,
                                const PingGeometry& ping,
                                const OldPings& o) const;
  bool TileTraining(const OldPings& o, const Eigen::Vector2f* pos,
                    const Eigen::Vector2f* d, Need* need) const;
  void FetchFits(const OldPings& o, int threads, std::vector<Need>* needs);
  void EvictFits();
  void Relearn(Time t);
  std::shared_ptr<const Fit> BuildFit(int64_t tile_x, int64_t tile_y,
                                      const std::vector<int>& pings,
                                      const std::vector<Eigen::Vector2f>& pos,
                                      bool lattice) const;
  void Index(int ping);
  void AverageTraining(const std::vector<int>& pings,
                       const std::vector<Eigen::Vector2f>& pos, double wx0,
                       double wy0, double side, const Fit& fit,
                       std::vector<char>* covered,
                       std::vector<Eigen::Vector2d>* X, std::vector<double>* z,
                       std::vector<double>* var) const;

  TrajectoryMapOptions o_;
  const ParticleHistory* history_;
  GpHyperparameters h_;
  bool learned_ = false;
  double last_learn_s_ = -1e300;
  // Coarse index of the logged pings by where their soundings fell under
  // the cloud's mean: cell -> pings (ascending).
  double index_cell_m_ = 16.0;
  std::unordered_map<uint64_t, std::vector<int>> index_;
  std::vector<Eigen::Vector4f>
      footprint_;  // per ping: min x, min y, max x, max y (cloud-mean frame)
  float max_radius_ = 0;
  size_t soundings_ = 0;
  // Fit cache (content key -> fit), least recently used evicted.
  struct Cached {
    std::shared_ptr<const Fit> fit;
    uint64_t used = 0;
  };
  std::unordered_map<uint64_t, Cached> cache_;
  size_t cache_bytes_ = 0;
  uint64_t clock_ = 0;
  // Prepared for the current ping (read by Score).
  struct TileFit {
    std::shared_ptr<const Fit> fit;
    Eigen::Vector2d offset;  // group frame -> the fit's frame
  };
  struct Group {
    std::unordered_map<uint64_t, TileFit> tiles;
  };
  std::vector<Group> groups_;
  std::vector<int> group_of_;  // per particle
  std::vector<Eigen::Vector2d>
      shift_;  // per particle: test point -> group frame
  std::unordered_map<AncestryTree::Node, int> particle_of_leaf_;
  bool have_training_ = false;
  Counters c_;
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_TRAJECTORY_MAP_H_
