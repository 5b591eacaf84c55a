#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "datasets/config_binder.h"
#include "datasets/random.h"
#include "datasets/sim/world2d.h"
#include "frontend/depth_grid.h"
#include "frontend/loop_closure.h"
#include "frontend/occupancy_grid.h"
#include "frontend/scan_matcher.h"

namespace auvslam {
namespace {

TEST(OccupancyGrid, LogOddsEqualHandComputedValues) {
  OccupancyGridOptions o;  // p_hit 0.7, p_miss 0.4, prior 0.5
  OccupancyGrid g(o, 0, 0, 10, 10);
  g.InsertRay(Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(1.1, 0.1),
              true);  // cells (0..4, 0), hit at (4, 0)
  const double lhit = std::log(0.7 / 0.3), lmiss = std::log(0.4 / 0.6);
  EXPECT_NEAR(g.LogOdds(4, 0), lhit, 1e-6);
  EXPECT_NEAR(g.LogOdds(2, 0), lmiss, 1e-6);
  EXPECT_NEAR(g.Probability(4, 0), 0.7, 1e-6);  // eq. (8)
  EXPECT_NEAR(g.LogOdds(5, 0), 0.0, 0);         // untouched: l_0 = 0
  g.InsertRay(Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(1.1, 0.1), true);
  EXPECT_NEAR(g.LogOdds(4, 0), 2 * lhit, 1e-6);
  g.InsertRay(Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(1.6, 0.1),
              true);  // now a miss at (4, 0)
  EXPECT_NEAR(g.LogOdds(4, 0), 2 * lhit + lmiss, 1e-6);
  // Clamping.
  for (int k = 0; k < 50; ++k)
    g.InsertRay(Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(0.1, 2.1), true);
  EXPECT_NEAR(g.LogOdds(0, 8), o.l_max, 1e-6);
}

// A wall seen from one side with returns quantised to 0.5 m range bins
// (reported at the bin centre, as an FLS does): with the bin as the hit band
// (Probabilistic Robotics Table 9.2) the occupied cells stay centred on the
// wall to within half a cell; with a hit on the return's cell alone,
// rays quantised long erase the near side of the band and the mapped wall
// moves further away from the sensor.
TEST(OccupancyGrid, RangeBinHitBandKeepsAWallWhereItIs) {
  const double wall_x = 20.0, bin = 0.5;
  auto mapped_wall_x = [&](double band) {
    OccupancyGridOptions o;
    o.resolution_m = 0.1;
    OccupancyGrid g(o, 0, -20, 300, 400);
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector2d origin(
          2.0 + 0.037 * k, -5.0 + 0.025 * k);  // the vehicle moves along
      for (int b = -30; b <= 30; ++b) {
        const double a = b * 0.01;
        const double r = (wall_x - origin.x()) / std::cos(a);
        const double r_q = (std::floor(r / bin) + 0.5) * bin;  // bin centre
        g.InsertRay(origin,
                    origin + r_q * Eigen::Vector2d(std::cos(a), std::sin(a)),
                    true, band);
      }
    }
    double sx = 0;
    int n = 0;
    for (int i = 0; i < g.nx(); ++i)
      for (int j = 0; j < g.ny(); ++j)
        if (g.Probability(i, j) > 0.6) {
          sx += g.CellCenter(i, j).x();
          ++n;
        }
    EXPECT_GT(n, 100);
    return sx / std::max(n, 1);
  };
  const double with_band = mapped_wall_x(bin), single_cell = mapped_wall_x(0);
  // Measured: 20.051 m and 20.139 m (the 0.05 m left are half a 0.1 m cell).
  EXPECT_LT(std::abs(with_band - wall_x), 0.07);
  EXPECT_GT(single_cell, wall_x + 0.12);
  EXPECT_LT(with_band, single_cell - 0.06);
}

TEST(OccupancyGrid, BresenhamCells) {
  std::vector<std::pair<int, int>> c;
  BresenhamLine(0, 0, 3, 1, &c);
  const std::vector<std::pair<int, int>> want = {
      {0, 0}, {1, 0}, {2, 1}, {3, 1}};
  EXPECT_EQ(c, want);
  BresenhamLine(2, 2, 2, -1, &c);
  EXPECT_EQ(c.size(), 4u);
  EXPECT_EQ(c.back(), std::make_pair(2, -1));
}

TEST(DepthGrid, InformationFilterPerCell) {
  DepthGrid g(0, 0, 1.0, 4, 4);
  ASSERT_TRUE(g.Update(1.5, 2.5, 10.0, 1.0));
  ASSERT_TRUE(g.Update(1.2, 2.9, 12.0, 4.0));
  EXPECT_FALSE(g.Update(9, 9, 1, 1));
  double d, v;
  ASSERT_TRUE(g.Get(1, 2, &d, &v));
  EXPECT_NEAR(d, (10.0 / 1 + 12.0 / 4) / (1 + 0.25), 1e-12);
  EXPECT_NEAR(v, 1 / 1.25, 1e-12);
  EXPECT_FALSE(g.Get(0, 0, &d, &v));
}

World2d TestWorld() {
  World2d w;
  w.AddPolygon({{0, 0}, {30, 0}, {30, 20}, {0, 20}});
  w.AddSegment({10, 0}, {10, 8});
  w.AddSegment({18, 20}, {18, 13});
  w.AddSegment({22, 6}, {27, 6});
  w.AddCircle({6, 14}, 0.8);
  w.AddCircle({24, 15}, 0.5);
  return w;
}

std::vector<Eigen::Vector2d> Scan(const World2d& w, const SE2& pose, double fov,
                                  int beams, double max_range, Rng* rng) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < beams; ++i) {
    const double b = -fov / 2 + fov * i / (beams - 1);
    double r, c;
    if (w.RayCast(pose.translation(), pose.yaw() + b, max_range, &r, &c)) {
      if (rng) r += rng->Gaussian(0, 0.02);
      pts.emplace_back(r * std::cos(b), r * std::sin(b));
    }
  }
  return pts;
}

TEST(ScanMatchers, RecoverAKnownOffsetFromPerturbedStarts) {
  const World2d world = TestWorld();
  OccupancyGridOptions go;
  go.resolution_m = 0.2;
  OccupancyGrid grid(go, -1, -1, 165, 115);
  Rng rng(5);
  // Map from a few known poses (full turns of a 2D sonar).
  for (const SE2& p : {SE2(5, 5, 0), SE2(15, 10, 1), SE2(25, 10, 2),
                       SE2(6, 17, -1), SE2(20, 4, 3)}) {
    grid.InsertScan(p, Scan(world, p, 2 * M_PI * 0.999, 720, 40, &rng));
  }
  const ScanMatcherOptions defaults;
  int trial = 0;
  for (const SE2& truth :
       {SE2(8, 12, 0.3), SE2(20, 8, 2.0), SE2(14, 15, -1.2)}) {
    // A forward-looking 130 deg scan, as Mu et al. 2022's sonar.
    const std::vector<Eigen::Vector2d> scan =
        Scan(world, truth, 130 * M_PI / 180, 256, 40, &rng);
    std::vector<Eigen::Vector2d> world_pts;
    for (const auto& p : scan) world_pts.push_back(truth * p);
    const BinaryGrid submap = grid.Binarize(0.6, world_pts, 3.0);
    // Plain bnb is exact but picks any of the tied best cells; with the
    // Ceres refinement it is held to the same tolerance.
    for (const char* method :
         {"exhaustive", "ga", "pso-ga", "bnb+refine", "pso-ga+refine"}) {
      ScanMatcherOptions o = defaults;
      o.method = std::string(method).substr(0, std::string(method).find('+'));
      o.refine = std::string(method).find("+refine") != std::string::npos;
      auto matcher = ScanMatcher::Create(o);
      ScanMatchRequest req;
      req.points_body = &scan;
      req.prior = truth * SE2(0.6, -0.5, 0.06);
      req.window = Eigen::Vector3d(1.2, 1.2, 0.12);
      req.seed = 7 + trial;
      const ScanMatchResult res = matcher->Match(submap, req);
      SCOPED_TRACE(std::string(method) + " trial " + std::to_string(trial));
      EXPECT_TRUE(res.success) << res.score;
      EXPECT_LT((res.pose.translation() - truth.translation()).norm(), 0.3);
      EXPECT_LT(std::abs(WrapAngle(res.pose.yaw() - truth.yaw())), 0.03);
      EXPECT_GT(res.summary.evaluations, 0);
      // Covariance symmetric positive definite.
      EXPECT_LT((res.covariance - res.covariance.transpose()).norm(), 1e-15);
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(res.covariance)
                    .eigenvalues()
                    .minCoeff(),
                0.0);
    }
    ++trial;
  }
}

TEST(ScanMatchers, BranchAndBoundEqualsExhaustiveSearch) {
  // Same translation/yaw grid, exact search: the same best score.
  const World2d world = TestWorld();
  OccupancyGridOptions go;
  go.resolution_m = 0.2;
  OccupancyGrid grid(go, -1, -1, 165, 115);
  Rng rng(8);
  for (const SE2& p : {SE2(5, 5, 0), SE2(15, 10, 1), SE2(25, 10, 2)})
    grid.InsertScan(p, Scan(world, p, 6.27, 720, 40, &rng));
  const std::vector<Eigen::Vector2d> scan =
      Scan(world, SE2(14, 9, 0.7), 2.3, 256, 40, &rng);
  const BinaryGrid map = grid.Binarize(0.6);
  ScanMatchRequest req;
  req.points_body = &scan;
  req.prior = SE2(14.5, 8.6, 0.75);
  req.window = Eigen::Vector3d(1.0, 1.0, 0.1);
  ScanMatcherOptions ex, bb;
  ex.method = "exhaustive";
  bb.method = "bnb";
  const ScanMatchResult a = ScanMatcher::Create(ex)->Match(map, req),
                        b = ScanMatcher::Create(bb)->Match(map, req);
  EXPECT_NEAR(a.score, b.score, 1e-12);
  EXPECT_LT(b.summary.evaluations, a.summary.evaluations);
}

// The exhaustive search within an evaluation budget (Mu et al. 2022 §3.3: its
// candidates are set up in advance): it never evaluates more poses than
// allowed, a generous budget still recovers the pose, and a small one
// finds a worse fit than the full grid at the map's resolution.
TEST(ScanMatchers, ExhaustiveSearchKeepsToItsEvaluationBudget) {
  const World2d world = TestWorld();
  OccupancyGridOptions go;
  go.resolution_m = 0.1;
  OccupancyGrid grid(go, -1, -1, 330, 230);
  Rng rng(9);
  for (const SE2& p :
       {SE2(5, 5, 0), SE2(15, 10, 1), SE2(25, 10, 2), SE2(6, 17, -1)})
    grid.InsertScan(p, Scan(world, p, 6.27, 1440, 40, &rng));
  const BinaryGrid map = grid.Binarize(0.6);
  const SE2 truth(14.03, 9.07, 0.7013);
  const std::vector<Eigen::Vector2d> scan =
      Scan(world, truth, 2.3, 256, 40, nullptr);
  ScanMatchRequest req;
  req.points_body = &scan;
  req.prior = truth * SE2(0.42, -0.37, 0.04);
  req.window = Eigen::Vector3d(0.8, 0.8, 0.08);
  ScanMatcherOptions o;
  o.method = "exhaustive";
  const ScanMatchResult full = ScanMatcher::Create(o)->Match(map, req);
  EXPECT_GT(full.summary.evaluations, 8000);
  EXPECT_TRUE(full.success);
  EXPECT_LT((full.pose.translation() - truth.translation()).norm(), 0.15);
  EXPECT_LT(std::abs(WrapAngle(full.pose.yaw() - truth.yaw())), 0.005);
  std::vector<ScanMatchResult> within;
  for (long budget : {4000L, 1500L, 600L}) {
    o.exhaustive_max_evaluations = budget;
    within.push_back(ScanMatcher::Create(o)->Match(map, req));
    SCOPED_TRACE(budget);
    EXPECT_LE(within.back().summary.evaluations, budget);
    EXPECT_GT(within.back().summary.evaluations,
              budget / 3);  // coarsened in small steps, not to nothing
    EXPECT_LE(within.back().score, full.score + 1e-12);
  }
  EXPECT_TRUE(within[0].success);
  EXPECT_LT((within[0].pose.translation() - truth.translation()).norm(), 0.3);
  EXPECT_LT(std::abs(WrapAngle(within[0].pose.yaw() - truth.yaw())), 0.02);
  EXPECT_LT(within[2].score,
            full.score - 0.05);  // 600 poses: steps of ~0.3 m and 0.02 rad
}

// The scan-matcher options refuse, when read, an evaluation budget below
// what the covariance alone takes (245 poses), with the key's file and line;
// 0 (no limit) and 300 are accepted.
TEST(ScanMatcherOptions, RefuseAnExhaustiveBudgetBelowTheCovariance) {
  for (const char* bad : {"-1", "200"}) {
    YamlMap map;
    ASSERT_TRUE(YamlMap::LoadString(
                    std::string("exhaustive_max_evaluations: ") + bad + "\n",
                    "sm.yaml", &map)
                    .ok());
    ScanMatcherOptions o;
    const Status s = LoadOptions(map, &o);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.message().find("sm.yaml:1"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("exhaustive_max_evaluations"), std::string::npos)
        << s.message();
  }
  for (const char* good : {"0", "300"}) {
    YamlMap map;
    ASSERT_TRUE(YamlMap::LoadString(
                    std::string("exhaustive_max_evaluations: ") + good + "\n",
                    "sm.yaml", &map)
                    .ok());
    ScanMatcherOptions o;
    EXPECT_TRUE(LoadOptions(map, &o).ok()) << good;
    EXPECT_EQ(o.exhaustive_max_evaluations, std::stol(good));
  }
}

// A wall band 0.5 m thick and a scan of points on a line parallel to it:
// every pose that puts the line inside the band scores 1. The matchers
// return the middle of that plateau (x = 5.25, y and yaw as the prior),
// not its first pose in their search order (exhaustive: x = 5.0 and the
// most negative y and yaw).
TEST(ScanMatchers, FlatOptimumGivesItsCentre) {
  BinaryGrid map;
  map.x0_m = 0;
  map.y0_m = -10;
  map.resolution_m = 0.1;
  map.nx = 200;
  map.ny = 200;
  map.occupied.assign(static_cast<size_t>(map.nx) * map.ny, 0);
  for (int j = 0; j < map.ny; ++j)
    for (int i = 100; i < 105; ++i)
      map.occupied[static_cast<size_t>(j) * map.nx + i] = 1;  // x in [10, 10.5)
  std::vector<Eigen::Vector2d> line;
  for (int k = -20; k <= 20; ++k) line.emplace_back(5.0, 0.1 * k);
  ScanMatchRequest req;
  req.points_body = &line;
  req.prior = SE2(5.0, 0.0, 0.0);
  req.window = Eigen::Vector3d(0.8, 0.8, 0.02);
  for (const char* method : {"exhaustive", "pso-ga"}) {
    ScanMatcherOptions o;
    o.method = method;
    const ScanMatchResult m = ScanMatcher::Create(o)->Match(map, req);
    EXPECT_EQ(m.score, 1.0) << method;
    EXPECT_NEAR(m.pose.x(), 5.25, 0.1) << method;
    EXPECT_NEAR(m.pose.y(), 0.0, 0.25) << method;
    EXPECT_NEAR(m.pose.yaw(), 0.0, 0.01) << method;
  }
}

TEST(ScanMatchers, SameSeedSameResult) {
  const World2d world = TestWorld();
  OccupancyGridOptions go;
  go.resolution_m = 0.2;
  OccupancyGrid grid(go, -1, -1, 165, 115);
  grid.InsertScan(SE2(15, 10, 0), Scan(world, SE2(15, 10, 0), 2 * M_PI * 0.999,
                                       720, 40, nullptr));
  const std::vector<Eigen::Vector2d> scan =
      Scan(world, SE2(15, 10, 0.1), 2.2, 200, 40, nullptr);
  ScanMatcherOptions o;
  auto m = ScanMatcher::Create(o);
  ScanMatchRequest req;
  req.points_body = &scan;
  req.prior = SE2(15.3, 9.8, 0.05);
  const BinaryGrid map = grid.Binarize(0.6);
  const ScanMatchResult a = m->Match(map, req), b = m->Match(map, req);
  EXPECT_EQ(a.pose.x(), b.pose.x());
  EXPECT_EQ(a.pose.yaw(), b.pose.yaw());
  req.seed = 99;
  EXPECT_TRUE(m->Match(map, req).success);
}

}  // namespace
}  // namespace auvslam

#include "frontend/icp.h"
#include "frontend/kdtree.h"

namespace auvslam {
namespace {

TEST(KdTree, KnnAndRadiusMatchBruteForce) {
  Rng rng(11);
  std::vector<Eigen::Vector3d> pts(500);
  for (auto& p : pts)
    p = Eigen::Vector3d(rng.Uniform(0, 10), rng.Uniform(0, 10),
                        rng.Uniform(0, 10));
  const KdTree<3> tree(pts);
  const Eigen::Vector3d q(5, 5, 5);
  std::vector<size_t> idx;
  std::vector<double> d2;
  tree.Knn(q, 5, &idx, &d2);
  std::vector<double> all;
  for (const auto& p : pts) all.push_back((p - q).squaredNorm());
  std::sort(all.begin(), all.end());
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(d2[k], all[k], 1e-12);
  std::vector<std::pair<size_t, double>> in;
  tree.Radius(q, 2.0, &in);
  EXPECT_EQ(in.size(),
            static_cast<size_t>(std::count_if(
                all.begin(), all.end(), [](double v) { return v <= 4.0; })));
}

TEST(Icp, RecoversAKnownSubmapOffset) {
  // Two overlapping patches of a smooth seabed; the source is displaced by a
  // known (x, y, z, yaw) and carries sounding noise.
  auto seabed = [](double x, double y) {
    return 50 + 2 * std::sin(x / 7) * std::cos(y / 5) + 0.05 * x;
  };
  Rng rng(12);
  std::vector<Eigen::Vector3d> target, source;
  for (double x = 0; x < 40; x += 0.5)
    for (double y = 0; y < 30; y += 0.5)
      target.emplace_back(x, y, seabed(x, y) + rng.Gaussian(0, 0.02));
  const PlanarPose truth{1.2, -0.8, 0.3, 0.05};  // maps source into target
  const double c = std::cos(truth.yaw_rad), s = std::sin(truth.yaw_rad);
  for (double x = 8; x < 32; x += 0.6)
    for (double y = 6; y < 24; y += 0.6) {
      const Eigen::Vector3d q(
          x, y, seabed(x, y) + rng.Gaussian(0, 0.02));  // in the target frame
      // p = T^-1 q
      const double dx = q.x() - truth.x_m, dy = q.y() - truth.y_m;
      source.emplace_back(c * dx + s * dy, -s * dx + c * dy, q.z() - truth.z_m);
    }
  const IcpResult r =
      PointToPlaneIcp(source, target, PlanarPose(), IcpOptions{});
  ASSERT_TRUE(r.converged);
  EXPECT_LT((r.delta.xyz_m() - truth.xyz_m()).norm(), 0.05)
      << r.delta.ToVector().transpose();
  EXPECT_NEAR(r.delta.yaw_rad, truth.yaw_rad, 0.005);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(r.covariance)
                .eigenvalues()
                .minCoeff(),
            0.0);
  EXPECT_LT(r.rmse_m, 0.05);
}

// A low-relief seabed (a 1.5 m mound and 0.3 m undulations, as on
// butts-survey) with sounding noise of 0.3 m (1.5 % of a 20 m range): normals
// fitted to 8 neighbours follow the noise, and the stated covariance is 7-28x
// too small in std (the error's squared Mahalanobis distance 53-790). The default
// neighbourhood keeps every trial's error inside the 99.9 % ellipse of the
// stated covariance with its std doubled (chi-square 4 dof: 4 x 18.47).
TEST(Icp, NoisyLowReliefSeabedCovarianceNotOverconfident) {
  auto seabed = [](double x, double y) {
    const double r2 = (x - 22) * (x - 22) + (y - 18) * (y - 18);
    return 80 + 1.5 * std::exp(-r2 / (2 * 6.0 * 6.0)) +
           0.3 * std::sin(x / 2.5) * std::cos(y / 3.0);
  };
  const PlanarPose truth{1.0, -0.7, 0.2, 0.02};  // maps source into target
  const double c = std::cos(truth.yaw_rad), s = std::sin(truth.yaw_rad);
  for (int trial = 0; trial < 5; ++trial) {
    Rng rng(40 + trial);
    std::vector<Eigen::Vector3d> target, source;
    for (double x = 0; x < 45; x += 0.7)
      for (double y = 0; y < 36; y += 0.7)
        target.emplace_back(x, y, seabed(x, y) + rng.Gaussian(0, 0.3));
    for (double x = 8; x < 36; x += 0.7)
      for (double y = 4; y < 32; y += 0.7) {
        const Eigen::Vector3d q(x, y, seabed(x, y) + rng.Gaussian(0, 0.3));
        const double dx = q.x() - truth.x_m, dy = q.y() - truth.y_m;
        source.emplace_back(c * dx + s * dy, -s * dx + c * dy,
                            q.z() - truth.z_m);
      }
    const IcpResult r =
        PointToPlaneIcp(source, target, PlanarPose(), IcpOptions{});
    const Eigen::Vector4d e = r.delta.ToVector() - truth.ToVector();
    EXPECT_LT(e.dot(r.covariance.ldlt().solve(e)), 4 * 18.47)
        << "trial " << trial << ": error " << e.transpose();
  }
}

// The loop-closure options refuse, with the key's file and line, a gyro bias
// without a chained heading (an absolute heading replaces the chained one).
TEST(LoopClosureOptions, GyroBiasNeedsAChainedHeading) {
  YamlMap map;
  ASSERT_TRUE(
      YamlMap::LoadString("gyro_bias_std_degph: 100\n", "lc.yaml", &map).ok());
  LoopClosureOptions o;
  const Status s = LoadOptions(map, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("lc.yaml:1"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("heading: increments"), std::string::npos);
  ASSERT_TRUE(
      YamlMap::LoadString("gyro_bias_std_degph: 100\nheading: increments\n",
                          "lc.yaml", &map)
          .ok());
  EXPECT_TRUE(LoadOptions(map, &o).ok());
}

}  // namespace
}  // namespace auvslam
