#include "backend/rbpf/trajectory_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "datasets/random.h"
#include "filters/particles.h"

namespace auvslam {
namespace {

// Forwards tree changes to the history (the trajectory map keeps no
// per-node data of its own).
class Forward : public AncestryTree::Listener {
 public:
  explicit Forward(ParticleHistory* history) : history_(history) {}
  void Merge(AncestryTree::Node c, AncestryTree::Node into) override {
    history_->Merge(c, into);
  }
  void Remove(AncestryTree::Node n) override { history_->Remove(n); }
  void Relabel(const std::vector<AncestryTree::Node>& new_id) override {
    history_->Relabel(new_id);
    ++relabels;
  }
  int relabels = 0;

 private:
  ParticleHistory* history_;
};

// A particle's trajectory reconstructed by backtracing its lineage (Fig. 1)
// equals the poses it was given, stored brute force per particle and
// copied on every resampling.
TEST(TrajectoryMap, ReconstructedTrajectoryEqualsStoredPoses) {
  const int n = 8;
  ParticleHistory history;
  AncestryTree tree(n);
  Forward forward(&history);
  std::vector<std::vector<Eigen::Vector2f>> brute(n);
  Rng rng(5);
  for (int step = 0; step < 2000; ++step) {
    history.AddStep();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2f xy(rng.Uniform(-50, 50), rng.Uniform(-50, 50));
      history.Record(tree.leaf(k), xy);
      brute[k].push_back(xy);
    }
    if (step % 7 == 3) {
      std::vector<double> w(n);
      for (double& x : w) x = rng.Uniform(0.01, 1.0);
      double s = 0;
      for (double x : w) s += x;
      for (double& x : w) x /= s;
      const std::vector<int> parents =
          Resample(w, n, ResamplingScheme::kMultinomial, &rng);
      std::vector<std::vector<Eigen::Vector2f>> copy(n);
      for (int k = 0; k < n; ++k) copy[k] = brute[parents[k]];
      brute = std::move(copy);
      tree.Resample(parents, &forward);
    }
  }
  EXPECT_GT(forward.relabels, 0);
  std::vector<uint32_t> some;
  for (uint32_t s = 0; s < history.steps(); s += 37) some.push_back(s);
  for (int k = 0; k < n; ++k) {
    const std::vector<Eigen::Vector2f> path = history.Path(tree, tree.leaf(k));
    ASSERT_EQ(path.size(), brute[k].size());
    for (size_t s = 0; s < path.size(); ++s)
      ASSERT_EQ(path[s], brute[k][s]) << "particle " << k << " step " << s;
    std::vector<Eigen::Vector2f> at(some.size());
    history.PositionsAt(tree, tree.leaf(k), some, at.data());
    for (size_t j = 0; j < some.size(); ++j)
      ASSERT_EQ(at[j], brute[k][some[j]]);
  }
}

// Lineages through the same settled ancestor at a step have the same
// positions at every step up to it (PositionsAt, and the poses stored brute
// force), including when a resampled child records its parent's last step
// again.
TEST(TrajectoryMap, SettledAncestorsShareTheirPositions) {
  const int n = 8;
  ParticleHistory history;
  AncestryTree tree(n);
  Forward forward(&history);
  std::vector<std::vector<Eigen::Vector2f>> brute(n);
  Rng rng(11);
  for (int step = 0; step < 600; ++step) {
    history.AddStep();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2f xy(rng.Uniform(-50, 50), rng.Uniform(-50, 50));
      history.Record(tree.leaf(k), xy);
      brute[k].push_back(xy);
    }
    if (step % 5 == 2) {
      std::vector<double> w(n, 1.0 / n);
      w[step % n] = 4.0 / n;  // some lineages die
      double s = 0;
      for (double x : w) s += x;
      for (double& x : w) x /= s;
      const std::vector<int> parents =
          Resample(w, n, ResamplingScheme::kMultinomial, &rng);
      std::vector<std::vector<Eigen::Vector2f>> copy(n);
      for (int k = 0; k < n; ++k) copy[k] = brute[parents[k]];
      brute = std::move(copy);
      tree.Resample(parents, &forward);
      if (step % 10 == 2)  // the same step recorded anew after resampling
        for (int k = 0; k < n; ++k) {
          const Eigen::Vector2f xy(rng.Uniform(-50, 50), rng.Uniform(-50, 50));
          history.Record(tree.leaf(k), xy);
          brute[k].back() = xy;
        }
    }
  }
  int shared = 0, apart = 0;
  for (uint32_t last : {3u, 150u, 302u, 447u, 560u, 597u}) {
    std::vector<uint32_t> steps;
    for (uint32_t s = 0; s <= last; s += 3) steps.push_back(s);
    steps.push_back(last);
    std::vector<std::vector<Eigen::Vector2f>> at(
        n, std::vector<Eigen::Vector2f>(steps.size()));
    for (int k = 0; k < n; ++k)
      history.PositionsAt(tree, tree.leaf(k), steps, at[k].data());
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b) {
        if (history.SettledAncestor(tree, tree.leaf(a), last) !=
            history.SettledAncestor(tree, tree.leaf(b), last)) {
          ++apart;
          continue;
        }
        ++shared;
        EXPECT_EQ(at[a], at[b]) << "particles " << a << ", " << b;
        for (size_t j = 0; j < steps.size(); ++j)
          ASSERT_EQ(brute[a][steps[j]], brute[b][steps[j]]);
      }
  }
  EXPECT_GT(shared, 0);
  EXPECT_GT(apart, 0);
}

double Terrain(double x, double y) {
  return 50 + 2 * std::sin(x / 6) + 1.5 * std::cos(y / 5) +
         0.3 * std::sin((x + y) / 3);
}

// Two passes over the terrain: pass 1 along x at y = 0 (t = 0..59 s),
// pass 2 along x at y = 30 (t = 200 s on), swaths +-20 m across, so the
// strip 10 < y < 20 is seen twice. Every particle is given its own
// positions; soundings are taken from the true positions.
struct TwoPasses {
  TrajectoryMapOptions o;
  ParticleHistory history;
  AncestryTree tree;
  std::unique_ptr<TrajectoryMap> map;
  explicit TwoPasses(int n) : tree(n) {
    o.learn = false;
    o.initial = {8.0, 2.0, 0.02};
    map = std::make_unique<TrajectoryMap>(o, &history);
  }
  static PingGeometry Swath(Time t, const Eigen::Vector2d& truth) {
    PingGeometry g;
    g.t = t;
    for (int b = -40; b <= 40; ++b) {
      const Eigen::Vector2f off(0.0f, 0.5f * b);
      g.offset.push_back(off);
      g.depth.push_back(static_cast<float>(
          Terrain(truth.x() + off.x(), truth.y() + off.y())));
      g.var.push_back(0.0004f);
    }
    return g;
  }
  // One step: every particle at truth + offset(k); logs and indexes a ping.
  void Step(double t, const Eigen::Vector2d& truth,
            const std::function<Eigen::Vector2d(int)>& offset) {
    history.AddStep();
    const int n = tree.particles();
    PingPlace place;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d x = truth + offset(k);
      history.Record(tree.leaf(k), x.cast<float>());
      mean += x / n;
    }
    float r = 0;
    for (int k = 0; k < n; ++k)
      r = std::max(r, static_cast<float>((truth + offset(k) - mean).norm()));
    place.cloud_mean = mean.cast<float>();
    place.cloud_radius_m = r + 1e-3f;
    place.dr = truth.cast<float>();
    history.AddPing(
        std::make_shared<PingGeometry>(Swath(Time::FromSeconds(t), truth)),
        place);
  }
  void InsertAll() {
    while (history.inserted() < history.pings()) {
      map->InsertMany({}, history.ping(history.inserted()), 1);
      history.SetInserted(history.inserted() + 1);
    }
  }
  // Pass 1: particle k at truth + offset(k, step).
  void Pass1(const std::function<Eigen::Vector2d(int, int)>& offset) {
    for (int s = 0; s < 60; ++s)
      Step(s, Eigen::Vector2d(s, 0), [&](int k) { return offset(k, s); });
  }
};

TEST(TrajectoryMap, PredictsTheTerrainAndPrefersTheTruePosition) {
  const std::vector<double> dy = {0.0, 0.5, 1.0, 2.0};
  TwoPasses w(static_cast<int>(dy.size()));
  w.Pass1(
      [](int, int) { return Eigen::Vector2d::Zero(); });  // one shared old map
  w.InsertAll();
  const Eigen::Vector2d truth(30, 30);
  w.Step(200, truth, [&](int k) { return Eigen::Vector2d(0, dy[k]); });
  const PingGeometry& ping = w.history.ping(w.history.pings() - 1);
  std::vector<Eigen::Vector2d> xy;
  for (double d : dy) xy.push_back(truth + Eigen::Vector2d(0, d));
  ASSERT_TRUE(w.map->Prepare(w.tree, xy, ping, 2));
  std::vector<double> score;
  for (size_t k = 0; k < dy.size(); ++k) {
    std::vector<float> ll(ping.size()), diff(ping.size());
    const int n = w.map->Score(w.tree, w.tree.leaf(k), xy[k], ping, ll.data(),
                               diff.data());
    // Beams over the old swath (y < 20) within tau_lc * l of it: about
    // 20 of the 81.
    EXPECT_GT(n, 15) << k;
    EXPECT_LT(n, 35) << k;
    if (k == 0) {
      // At the true position the GP predicts the terrain the old pass saw.
      for (size_t b = 0; b < ping.size(); ++b)
        if (!std::isnan(diff[b]) && 30 + ping.offset[b].y() < 18) {
          EXPECT_LT(diff[b], 0.05) << b;
        }
    }
    // Compare on the beams every particle scored (those within reach of
    // the old swath for all four).
    score.push_back(0);
    for (size_t b = 0; b < ping.size(); ++b)
      if (30 + dy.back() + ping.offset[b].y() < 18 && !std::isnan(ll[b]))
        score.back() += ll[b];
  }
  for (size_t k = 1; k < dy.size(); ++k)
    EXPECT_GT(score[k - 1], score[k]) << "offset " << dy[k];
}

// Particles whose whole trajectory is translated see the same map up to
// the translation: their scores equal the untranslated particle's, though
// they share one fit (and so does a particle whose old pass wobbles within
// the rigid tolerance); a particle that wobbles more gets a fit of its own,
// and a fit's cache key depends on its content only.
TEST(TrajectoryMap, TranslatedParticlesShareOneFitAndScoreTheSame) {
  const int n = 4;
  // Shifts exact in float, so that every test point lands in the same tile
  // as particle 0's (tile edges are where fits change).
  const std::vector<Eigen::Vector2d> shift = {
      {0, 0}, {1.25, -0.75}, {-2.125, 0.375}, {0.5, 1.875}};
  TwoPasses w(n);
  w.Pass1([&](int k, int) { return shift[k]; });
  w.InsertAll();
  const Eigen::Vector2d truth(30, 30);
  w.Step(200, truth, [&](int k) { return shift[k]; });
  const PingGeometry& ping = w.history.ping(w.history.pings() - 1);
  std::vector<Eigen::Vector2d> xy;
  for (int k = 0; k < n; ++k) xy.push_back(truth + shift[k]);
  ASSERT_TRUE(w.map->Prepare(w.tree, xy, ping, 1));
  EXPECT_EQ(w.map->counters().groups, 1);
  EXPECT_EQ(w.map->counters().own_fits, 0);
  std::vector<std::vector<float>> ll(n, std::vector<float>(ping.size()));
  std::vector<float> diff(ping.size());
  for (int k = 0; k < n; ++k)
    EXPECT_GT(w.map->Score(w.tree, w.tree.leaf(k), xy[k], ping, ll[k].data(),
                           diff.data()),
              15);
  for (int k = 1; k < n; ++k)
    for (size_t b = 0; b < ping.size(); ++b) {
      ASSERT_EQ(std::isnan(ll[k][b]), std::isnan(ll[0][b])) << k << " " << b;
      if (!std::isnan(ll[0][b])) {
        EXPECT_NEAR(ll[k][b], ll[0][b], 1e-5) << k << " " << b;
      }
    }
  // The same ping again: every fit comes from the cache.
  const long fits = w.map->counters().fits;
  ASSERT_TRUE(w.map->Prepare(w.tree, xy, ping, 2));
  EXPECT_EQ(w.map->counters().fits, fits);
  EXPECT_GT(w.map->counters().cache_hits, 0);

  // Old passes that are not one translation of the straight one: particle
  // 1 jumps by 0.8 m where a run of pings starts (t = 20 s, runs of 10 s) (one
  // translation per run, different between runs: a group of its own, still
  // shared-fit machinery), particle 2 zigzags by 0.3 m from ping to ping (no
  // translation fits: a fit of its own). Near the test ping particle 1's
  // old map is 0.8 m off, so it scores worse than the straight one.
  TwoPasses v(3);
  v.Pass1([](int k, int s) {
    if (k == 1) return Eigen::Vector2d(0, s >= 20 ? 0.8 : 0.0);
    if (k == 2) return Eigen::Vector2d(0, s % 2 ? 0.3 : -0.3);
    return Eigen::Vector2d(0, 0);
  });
  v.InsertAll();
  v.Step(200, truth, [](int) { return Eigen::Vector2d::Zero(); });
  const PingGeometry& p2 = v.history.ping(v.history.pings() - 1);
  const std::vector<Eigen::Vector2d> xy2 = {truth, truth, truth};
  ASSERT_TRUE(v.map->Prepare(v.tree, xy2, p2, 1));
  EXPECT_EQ(v.map->counters().groups, 3);
  EXPECT_GE(v.map->counters().own_fits, 1);  // particle 2's tiles only
  EXPECT_LT(v.map->counters().own_fits, v.map->counters().fits);
  std::vector<float> a(p2.size()), c(p2.size());
  EXPECT_GT(
      v.map->Score(v.tree, v.tree.leaf(0), truth, p2, a.data(), diff.data()),
      15);
  EXPECT_GT(
      v.map->Score(v.tree, v.tree.leaf(1), truth, p2, c.data(), diff.data()),
      15);
  double sa = 0, sc = 0;
  for (size_t b = 0; b < p2.size(); ++b)
    if (!std::isnan(a[b]) && !std::isnan(c[b])) sa += a[b], sc += c[b];
  EXPECT_GT(sa, sc + 5);
}

// No weighting while the learned length scale exceeds l_max (Algorithm 3
// line 4), and none from soundings younger than loop_min_age_s.
TEST(TrajectoryMap, GatesOnTheLengthScaleAndOnAge) {
  TwoPasses w(1);
  w.o.log_l_max = std::log(5.0);  // below the fixed l = 8 m
  w.map = std::make_unique<TrajectoryMap>(w.o, &w.history);
  w.Pass1([](int, int) { return Eigen::Vector2d::Zero(); });
  w.InsertAll();
  w.Step(200, Eigen::Vector2d(30, 30),
         [](int) { return Eigen::Vector2d::Zero(); });
  const PingGeometry& ping = w.history.ping(w.history.pings() - 1);
  EXPECT_FALSE(w.map->Prepare(w.tree, {Eigen::Vector2d(30, 30)}, ping, 1));

  TwoPasses y(1);  // pass 2 right after pass 1: only its first pings are old
                   // enough, far away
  y.Pass1([](int, int) { return Eigen::Vector2d::Zero(); });
  y.InsertAll();
  y.Step(61, Eigen::Vector2d(30, 30),
         [](int) { return Eigen::Vector2d::Zero(); });
  const PingGeometry& p = y.history.ping(y.history.pings() - 1);
  ASSERT_TRUE(y.map->Prepare(y.tree, {Eigen::Vector2d(30, 30)}, p, 1));
  std::vector<float> ll(p.size()), diff(p.size());
  EXPECT_EQ(y.map->Score(y.tree, y.tree.leaf(0), Eigen::Vector2d(30, 30), p,
                         ll.data(), diff.data()),
            0);
}

}  // namespace
}  // namespace auvslam
