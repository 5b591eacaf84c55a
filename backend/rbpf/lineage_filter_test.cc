#include "backend/rbpf/lineage_filter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace auvslam {
namespace {

// A map without data: it only counts the tree's callbacks.
class CountingMap : public LineageMap {
 public:
  GridMap Render(const AncestryTree&, AncestryTree::Node) const override {
    GridMap g;
    g.kind = "occupancy";
    return g;
  }
  size_t MemoryBytes() const override { return 0; }
  size_t Entries() const override { return 0; }
  void Merge(AncestryTree::Node, AncestryTree::Node) override { ++merges; }
  void Remove(AncestryTree::Node) override { ++removals; }
  void Relabel(const std::vector<AncestryTree::Node>&) override {}
  int merges = 0, removals = 0;
};

// A plug-in whose particles are placed by the test.
class ToyFilter : public LineageParticleFilter {
 public:
  explicit ToyFilter(bool headings) : headings_(headings) {}
  Status Start(const BackendContext& c) override {
    LineageFilterOptions o;
    o.particles = 3;
    o.snapshot_interval_s = 0;
    auto map = std::make_unique<CountingMap>();
    map_ = map.get();
    StartLineages(c, o, 1, std::move(map), headings_);
    return Status::Ok();
  }
  void Process(const FrontendEvent&) override {}
  using LineageParticleFilter::ForEachOwner;
  using LineageParticleFilter::log_weights;
  using LineageParticleFilter::RecordStep;
  using LineageParticleFilter::ResampleIfDegenerate;
  using LineageParticleFilter::WeightByConstraint;
  CountingMap* map_ = nullptr;

 private:
  bool headings_;
};

BackendContext Context() {
  BackendContext c;
  c.start.t = Time::FromSeconds(0);
  return c;
}

TEST(LineageParticleFilter, ReturnsTheBestParticlesPathAndTheCloudSpread) {
  ToyFilter f(/*headings=*/false);
  ASSERT_TRUE(f.Start(Context()).ok());
  f.RecordStep(Time::FromSeconds(1), {{0, 0}, {1, 0}, {2, 0}});
  f.RecordStep(Time::FromSeconds(2), {{0, 1}, {1, 2}, {2, 3}});
  f.log_weights() = {-1, 0, -2};
  BackendResult r;
  ASSERT_TRUE(f.Finish(&r).ok());
  ASSERT_EQ(r.trajectory.size(), 2u);
  EXPECT_DOUBLE_EQ(r.trajectory[0].pose.translation().x(), 1);
  EXPECT_DOUBLE_EQ(r.trajectory[1].pose.translation().y(), 2);
  // Sample covariance of x = {0, 1, 2}: 1; of y = {1, 2, 3} with x: 1.
  const auto& cov = *r.trajectory[1].covariance;
  EXPECT_NEAR(cov(0, 0), 1, 1e-6);
  EXPECT_NEAR(cov(0, 1), 1, 1e-6);
  EXPECT_NEAR(cov(1, 1), 1, 1e-6);
  EXPECT_EQ(r.summary.counters["selected_particle"], 1);
  EXPECT_EQ(r.summary.counters["resamplings"], 0);
}

TEST(LineageParticleFilter, HeadingsEnterThePathAndTheCovariance) {
  ToyFilter f(/*headings=*/true);
  ASSERT_TRUE(f.Start(Context()).ok());
  // Headings either side of +-pi, taken relative to the first particle's
  // (wrapped): deviations 0, 0.2 and 0.1, not 2 pi apart.
  f.RecordStep(Time::FromSeconds(1), {SE2(0, 0, M_PI - 0.1),
                                      SE2(0, 0, -M_PI + 0.1), SE2(0, 0, M_PI)});
  BackendResult r;
  ASSERT_TRUE(f.Finish(&r).ok());
  ASSERT_EQ(r.trajectory.size(), 1u);
  EXPECT_NEAR((*r.trajectory[0].covariance)(5, 5), (0.04 + 0.01) / 2, 1e-6);
  EXPECT_NEAR(r.trajectory[0].pose.translation().x(), 0, 1e-12);
}

TEST(LineageParticleFilter, ResamplesOnlyADegenerateSetAndSharesLineages) {
  ToyFilter f(/*headings=*/false);
  ASSERT_TRUE(f.Start(Context()).ok());
  f.RecordStep(Time::FromSeconds(1), {{0, 0}, {1, 0}, {2, 0}});
  std::vector<int> parents;
  EXPECT_FALSE(f.ResampleIfDegenerate(&parents));  // equal weights
  f.log_weights() = {-100, 0, -100};
  ASSERT_TRUE(f.ResampleIfDegenerate(&parents));
  EXPECT_EQ(parents, (std::vector<int>{1, 1, 1}));
  EXPECT_EQ(f.log_weights(), (std::vector<double>{0, 0, 0}));
  EXPECT_GT(f.map_->removals, 0);
  // Step 0 now has one owner for the three particles; a new step three.
  f.RecordStep(Time::FromSeconds(2), {{1, 1}, {1, 2}, {1, 3}});
  std::vector<AncestryTree::Node> owners1, owners2;
  f.ForEachOwner(0, [&](const auto& owners) {
    for (const auto& o : owners) owners1.push_back(o.node);
    EXPECT_EQ(owners[0].particle, 0);
  });
  f.ForEachOwner(1, [&](const auto& owners) {
    for (const auto& o : owners) owners2.push_back(o.node);
  });
  EXPECT_EQ(owners1.size(), 1u);
  ASSERT_EQ(owners2.size(), 3u);
  EXPECT_TRUE(std::is_sorted(owners2.begin(), owners2.end()));
  // Each decision is recorded at its step's time with ESS / N: 1 for equal
  // weights; weights (1, e^-1, e^-1) give ESS = (1 + 2/e)^2 / (1 + 2/e^2).
  f.log_weights() = {0, -1, -1};
  EXPECT_FALSE(f.ResampleIfDegenerate(&parents));
  BackendResult r;
  ASSERT_TRUE(f.Finish(&r).ok());
  ASSERT_EQ(r.ess_over_time.size(), 3u);
  EXPECT_EQ(r.ess_over_time[0], (std::array<double, 3>{1, 1, 0}));
  EXPECT_EQ(r.ess_over_time[1][2], 1);
  EXPECT_NEAR(r.ess_over_time[1][1], 1.0 / 3, 1e-12);
  const double e = std::exp(-1.0);
  EXPECT_EQ(r.ess_over_time[2][0], 2);
  EXPECT_NEAR(r.ess_over_time[2][1],
              (1 + 2 * e) * (1 + 2 * e) / (1 + 2 * e * e) / 3, 1e-12);
  EXPECT_EQ(r.ess_over_time[2][2], 0);
}

// A step recorded again at the same time after resampling (a measurement
// weighted the particles between an increment and a scan at one instant)
// replaces the resampled lineages' positions at that step; when the
// lineages later merge, the trajectory keeps one position per step, also
// through a second resampling before the next step (lineages without
// records).
TEST(LineageParticleFilter, AStepRecordedAgainAfterResamplingStaysOneStep) {
  ToyFilter f(/*headings=*/false);
  ASSERT_TRUE(f.Start(Context()).ok());
  f.RecordStep(Time::FromSeconds(1), {{0, 0}, {1, 0}, {2, 0}});
  std::vector<int> parents;
  f.log_weights() = {-100, 0, -100};
  ASSERT_TRUE(f.ResampleIfDegenerate(&parents));
  f.RecordStep(Time::FromSeconds(1), {{5, 0}, {5, 1}, {5, 2}});
  f.RecordStep(Time::FromSeconds(2), {{6, 0}, {6, 1}, {6, 2}});
  // Particle 0 alone: its lineage merges into the common parent.
  f.log_weights() = {0, -100, -100};
  ASSERT_TRUE(f.ResampleIfDegenerate(&parents));
  f.log_weights() = {0, -100, -100};
  ASSERT_TRUE(f.ResampleIfDegenerate(&parents));
  f.RecordStep(Time::FromSeconds(3), {{7, 0}, {7, 0}, {7, 0}});
  BackendResult r;
  ASSERT_TRUE(f.Finish(&r).ok());
  ASSERT_EQ(r.trajectory.size(), 3u);
  EXPECT_DOUBLE_EQ(r.trajectory[0].pose.translation().x(), 5);
  EXPECT_DOUBLE_EQ(r.trajectory[0].pose.translation().y(), 0);
  EXPECT_DOUBLE_EQ(r.trajectory[1].pose.translation().x(), 6);
  EXPECT_DOUBLE_EQ(r.trajectory[2].pose.translation().x(), 7);
}

// A loop-closure constraint weights each particle by its own displacement
// since t_from, in the frame of its heading then: the particles head north
// (pi/2) and moved 1.95, 2 and 3 m north, and the constraint says 2 m
// ahead: the second keeps its weight, the first is 0.5 sigma off, the third
// falls to the outlier floor; two of three inliers: used. A constraint whose
// t_from is on no step is unplaced, one without a positive-definite
// covariance rejected; the summary counts them.
TEST(LineageParticleFilter, ConstraintsWeighParticlesByTheirOwnDisplacement) {
  ToyFilter f(/*headings=*/true);
  ASSERT_TRUE(f.Start(Context()).ok());
  const double north = M_PI / 2;
  f.RecordStep(Time::FromSeconds(1), std::vector<SE2>(3, SE2(0, 0, north)));
  const std::vector<SE2> now = {SE2(0, 1.95, north), SE2(0, 2, north),
                                SE2(0, 3, north)};
  f.RecordStep(Time::FromSeconds(5), now);
  std::vector<Eigen::Vector2d> xy;
  for (const SE2& p : now) xy.push_back(p.translation());
  LoopConstraint lc;
  lc.t_from = Time::FromSeconds(1);
  lc.t_to = Time::FromSeconds(5);
  lc.relative.setZero();
  lc.relative(0) = 2;  // ahead, in the frame of the heading at t_from
  lc.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  ConstraintWeightingOptions o;
  ASSERT_TRUE(f.WeightByConstraint(lc, o, xy));
  const std::vector<double>& w = f.log_weights();
  EXPECT_EQ(w[1], 0);
  // 1 m off at 0.1 m std: the outlier floor, log(eps / W^2) below the
  // inlier's log((1 - eps) / (2 pi 0.01)).
  const double floor = std::log(0.1 / 1e4) - std::log(0.9 / (2 * M_PI * 0.01));
  EXPECT_NEAR(w[0], -0.5 * 0.5 * 0.5, 1e-4);
  EXPECT_NEAR(w[2], floor, 1e-4);
  LoopConstraint early = lc;
  early.t_from = Time::FromSeconds(3);
  EXPECT_FALSE(f.WeightByConstraint(early, o, xy));
  LoopConstraint singular = lc;
  singular.covariance.setZero();
  EXPECT_FALSE(f.WeightByConstraint(singular, o, xy));
  BackendResult r;
  ASSERT_TRUE(f.Finish(&r).ok());
  EXPECT_EQ(r.summary.counters["loop_closures_used"], 1);
  EXPECT_EQ(r.summary.counters["loop_closures_unplaced"], 1);
  EXPECT_EQ(r.summary.counters["loop_closures_rejected"], 1);
}

}  // namespace
}  // namespace auvslam
