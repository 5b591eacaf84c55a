#include "frontend/registration_error.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "datasets/config_binder.h"

namespace auvslam {
namespace {

// Gentle terrain: the depth changes by at most 0.15 m across a 1 m cell.
double Terrain(double x, double y) {
  return 100 + 0.05 * x + 0.5 * std::sin(y / 5.0);
}

// A straight pass along x at across-track offset y_c: one ping every 0.3 m,
// soundings every 0.5 m across [-20, 20] m; `dz` biases the depths.
void Pass(double t0, double y_c, double dz, std::vector<GeoPing>* pings) {
  for (int k = 0; k < 300; ++k) {
    GeoPing p;
    p.t = Time::FromSeconds(t0 + 0.2 * k);
    const double x = 0.3 * k + 0.05;
    for (double a = -20; a <= 20; a += 0.5)
      p.points.emplace_back(x, y_c + a + 0.13, Terrain(x, y_c + a + 0.13) + dz);
    pings->push_back(p);
  }
}

TEST(RegistrationError, ConsistentPassesScoreNearZeroAndOffsetsScoreTheOffset) {
  RegistrationErrorOptions o;  // 1 m cells
  o.statistic = "min";
  std::vector<GeoPing> good, biased;
  Pass(0, 0, 0, &good);
  Pass(200, 15.37, 0, &good);  // soundings between the first pass's
  Pass(0, 0, 0, &biased);
  Pass(200, 15.37, 0.5, &biased);
  RegistrationErrorResult rg, rb;
  ASSERT_TRUE(ComputeRegistrationError(good, o, &rg).ok());
  ASSERT_TRUE(ComputeRegistrationError(biased, o, &rb).ok());
  EXPECT_EQ(rg.submaps, 2);
  EXPECT_EQ(rb.submaps, 2);
  // Overlap band: y in [-5, 20], x in [0, 90] -> about 25 x 90 cells.
  EXPECT_GT(rg.cells_with_overlap, 1800);
  EXPECT_LT(rg.cells_with_overlap, 2600);
  // Noise-free, consistent: the closest soundings of two passes in a cell
  // differ by less than the terrain's change over a cell.
  EXPECT_LT(rg.mean_m, 0.05);
  EXPECT_GT(rg.mean_m, 0.0);
  // A 0.5 m depth offset of the second pass is what the metric reports,
  // less at most the within-cell relief (the minimum picks the closest pair).
  EXPECT_GT(rb.mean_m, 0.35);
  EXPECT_LE(rb.mean_m, 0.5);
  EXPECT_EQ(rb.errors_m.size(), static_cast<size_t>(rb.cells_with_overlap));
  // The mean statistic sees the offset too.
  o.statistic = "mean";
  ASSERT_TRUE(ComputeRegistrationError(biased, o, &rb).ok());
  EXPECT_NEAR(rb.mean_m, 0.5, 0.05);
  ASSERT_TRUE(ComputeRegistrationError(good, o, &rg).ok());
  EXPECT_LT(rg.mean_m, 0.05);
}

// The same track flown straight back: with revisit_min_s beyond the time
// between the passes it counts as one pass (the inside of a turn), with the
// default 60 s the return is a revisit and a second submap.
TEST(RegistrationError, RevisitNeedsTimeBetweenPasses) {
  std::vector<GeoPing> pings;
  Pass(0, 0, 0, &pings);
  Pass(100, 0, 0, &pings);
  RegistrationErrorOptions o;
  o.revisit_min_s = 200;
  RegistrationErrorResult r;
  ASSERT_TRUE(ComputeRegistrationError(pings, o, &r).ok());
  EXPECT_EQ(r.submaps, 1);
  EXPECT_EQ(r.cells_with_overlap, 0);
  EXPECT_EQ(r.mean_m, 0.0);
  o.revisit_min_s = 60;
  ASSERT_TRUE(ComputeRegistrationError(pings, o, &r).ok());
  EXPECT_EQ(r.submaps, 2);
  EXPECT_GT(r.cells_with_overlap, 3000);
}

// The computation as it was before it streamed, held here as the reference:
// every sounding tagged with its cell and submap, sorted, then per cell the
// per-submap depth sets, their pairwise differences, the maximum over pairs.
RegistrationErrorResult HeldRegistrationError(
    const std::vector<GeoPing>& pings, const RegistrationErrorOptions& o) {
  struct Tagged {
    uint32_t cell;
    int32_t submap;
    float z;
  };
  RegistrationErrorResult r;
  r.cell_m = o.cell_m;
  float xmin = std::numeric_limits<float>::max(), ymin = xmin, xmax = -xmin,
        ymax = -xmin;
  for (const GeoPing& p : pings)
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      xmin = std::min(xmin, s.x()), xmax = std::max(xmax, s.x());
      ymin = std::min(ymin, s.y()), ymax = std::max(ymax, s.y());
      ++r.soundings;
    }
  if (r.soundings == 0) return r;
  r.x0_m = std::floor(xmin / o.cell_m) * o.cell_m;
  r.y0_m = std::floor(ymin / o.cell_m) * o.cell_m;
  r.nx = static_cast<int>(std::floor((xmax - r.x0_m) / o.cell_m)) + 1;
  r.ny = static_cast<int>(std::floor((ymax - r.y0_m) / o.cell_m)) + 1;
  auto cell_of = [&](const Eigen::Vector3f& s) {
    const int i = std::clamp(
        static_cast<int>(std::floor((s.x() - r.x0_m) / o.cell_m)), 0, r.nx - 1);
    const int j = std::clamp(
        static_cast<int>(std::floor((s.y() - r.y0_m) / o.cell_m)), 0, r.ny - 1);
    return static_cast<uint32_t>(static_cast<size_t>(j) * r.nx + i);
  };
  const size_t ncells = static_cast<size_t>(r.nx) * r.ny;
  std::vector<double> first_seen(ncells,
                                 std::numeric_limits<double>::infinity());
  std::vector<Tagged> tagged;
  int submap = 0;
  bool overlapping = false;
  for (const GeoPing& p : pings) {
    std::vector<uint32_t> cells;
    int old_hits = 0;
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      cells.push_back(cell_of(s));
      if (first_seen[cells.back()] < p.t.seconds() - o.revisit_min_s)
        ++old_hits;
    }
    if (cells.empty()) continue;
    const bool now = old_hits >= o.overlap_fraction * cells.size();
    if (now && !overlapping) ++submap;
    overlapping = now;
    size_t k = 0;
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      const uint32_t c = cells[k++];
      first_seen[c] = std::min(first_seen[c], p.t.seconds());
      tagged.push_back({c, submap, s.z()});
    }
  }
  r.submaps = submap + 1;
  std::sort(tagged.begin(), tagged.end(), [](const Tagged& a, const Tagged& b) {
    if (a.cell != b.cell) return a.cell < b.cell;
    if (a.submap != b.submap) return a.submap < b.submap;
    return a.z < b.z;
  });
  r.cell_error_m.assign(ncells, std::numeric_limits<float>::quiet_NaN());
  r.depth_m.assign(ncells, std::numeric_limits<float>::quiet_NaN());
  struct Run {
    size_t begin, end;
    double mean;
  };
  double sum = 0;
  for (size_t a = 0; a < tagged.size();) {
    size_t b = a;
    while (b < tagged.size() && tagged[b].cell == tagged[a].cell) ++b;
    std::vector<Run> runs;
    double zsum = 0;
    for (size_t k = a; k < b; ++k) zsum += tagged[k].z;
    r.depth_m[tagged[a].cell] = static_cast<float>(zsum / (b - a));
    for (size_t k = a; k < b;) {
      size_t e = k;
      double m = 0;
      while (e < b && tagged[e].submap == tagged[k].submap) m += tagged[e++].z;
      runs.push_back({k, e, m / (e - k)});
      k = e;
    }
    if (runs.size() >= 2) {
      double cell_err = 0;
      for (size_t u = 0; u < runs.size(); ++u)
        for (size_t v = u + 1; v < runs.size(); ++v) {
          double d = std::fabs(runs[u].mean - runs[v].mean);
          if (o.statistic == "min") {
            d = std::numeric_limits<double>::infinity();
            for (size_t i = runs[u].begin; i < runs[u].end; ++i)
              for (size_t j = runs[v].begin; j < runs[v].end; ++j)
                d = std::min(d, static_cast<double>(
                                    std::fabs(tagged[i].z - tagged[j].z)));
          }
          cell_err = std::max(cell_err, d);
        }
      r.cell_error_m[tagged[a].cell] = static_cast<float>(cell_err);
      r.errors_m.push_back(cell_err);
      sum += cell_err;
      r.max_m = std::max(r.max_m, cell_err);
    }
    a = b;
  }
  r.cells_with_overlap = static_cast<long>(r.errors_m.size());
  r.mean_m = r.errors_m.empty() ? 0.0 : sum / r.errors_m.size();
  return r;
}

// Bitwise equality of two float grids (NaN where a cell has no value).
bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// A random survey: passes in random directions over one patch, some
// revisiting it soon (the same pass) and some late, with depth noise,
// per-pass offsets and dropped (non-finite) soundings.
std::vector<GeoPing> RandomSurvey(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<GeoPing> pings;
  double t = 0;
  const int passes = 2 + static_cast<int>(u(*rng) * 5);
  for (int k = 0; k < passes; ++k) {
    const double heading = u(*rng) * 2 * M_PI, dz = noise(*rng);
    const Eigen::Vector2d start(u(*rng) * 30 - 15, u(*rng) * 30 - 15);
    const Eigen::Vector2d along(std::cos(heading), std::sin(heading));
    const Eigen::Vector2d across(-along.y(), along.x());
    t += u(*rng) < 0.3 ? 5 : 90;  // a short gap is the same pass
    for (int i = 0; i < 60; ++i, t += 0.5) {
      GeoPing p;
      p.t = Time::FromSeconds(t);
      for (int b = -20; b <= 20; ++b) {
        const Eigen::Vector2d xy =
            start + 0.7 * i * along + (0.6 * b + 0.1 * u(*rng)) * across;
        float z = static_cast<float>(Terrain(xy.x(), xy.y()) + dz +
                                     0.05 * noise(*rng));
        if (u(*rng) < 0.01) z = std::numeric_limits<float>::quiet_NaN();
        p.points.emplace_back(xy.x(), xy.y(), z);
      }
      pings.push_back(std::move(p));
    }
  }
  return pings;
}

// The streamed computation gives the held one's numbers bit for bit, with
// either statistic and cell size, on random surveys.
TEST(RegistrationError, StreamedEqualsHeldBitForBit) {
  std::mt19937 rng(7);
  int with_overlap = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const std::vector<GeoPing> pings = RandomSurvey(&rng);
    for (const char* statistic : {"mean", "min"})
      for (double cell_m : {1.0, 2.5}) {
        RegistrationErrorOptions o;
        o.statistic = statistic;
        o.cell_m = cell_m;
        const RegistrationErrorResult want = HeldRegistrationError(pings, o);
        RegistrationErrorResult got;
        ASSERT_TRUE(ComputeRegistrationError(pings, o, &got).ok());
        SCOPED_TRACE(::testing::Message() << "trial " << trial << " "
                                          << statistic << " " << cell_m);
        EXPECT_EQ(got.soundings, want.soundings);
        EXPECT_EQ(got.submaps, want.submaps);
        EXPECT_EQ(got.cells_with_overlap, want.cells_with_overlap);
        EXPECT_EQ(got.x0_m, want.x0_m);
        EXPECT_EQ(got.y0_m, want.y0_m);
        EXPECT_EQ(got.nx, want.nx);
        EXPECT_EQ(got.ny, want.ny);
        EXPECT_EQ(got.mean_m, want.mean_m);
        EXPECT_EQ(got.max_m, want.max_m);
        EXPECT_EQ(got.errors_m, want.errors_m);
        EXPECT_TRUE(SameBits(got.cell_error_m, want.cell_error_m));
        EXPECT_TRUE(SameBits(got.depth_m, want.depth_m));
        with_overlap += want.cells_with_overlap > 0 && want.submaps > 2;
      }
  }
  // The surveys exercise cells seen by three or more submaps.
  EXPECT_GT(with_overlap, 40);
}

// The block averages of a full-resolution grid, cell by cell.
BlockAverages BlocksOf(const std::vector<float>& grid, int nx, int ny,
                       int max_blocks) {
  BlockAverages b;
  b.Reset(nx, ny, max_blocks);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) b.Add(i, j, grid[static_cast<size_t>(j) * nx + i]);
  return b;
}

// Scoring in bands of rows (a pass over the pings per band) and keeping
// block averages instead of the grids changes no number: the same result
// as one pass with full grids, on random surveys, for bands of one row up
// to the whole grid.
TEST(RegistrationError, BandsAndBlockAveragesEqualOnePass) {
  std::mt19937 rng(11);
  int banded = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<GeoPing> pings = RandomSurvey(&rng);
    for (double cell_m : {1.0, 2.5}) {
      RegistrationErrorOptions o;
      o.cell_m = cell_m;
      RegistrationErrorResult one;
      ASSERT_TRUE(ComputeRegistrationError(pings, o, &one).ok());
      ASSERT_GT(one.nx, 4);
      for (size_t rows : {1, 3, 7, 1000}) {
        for (int max_blocks : {0, 5}) {
          RegistrationErrorLayout layout;
          layout.max_cells_per_pass = rows * one.nx;
          layout.max_blocks = max_blocks;
          int reads = 0;
          RegistrationErrorResult got;
          ASSERT_TRUE(ComputeRegistrationError(
                          [&](const GeoPingVisitor& visit) {
                            ++reads;
                            for (const GeoPing& p : pings) visit(p);
                            return Status::Ok();
                          },
                          o, &got, layout)
                          .ok());
          SCOPED_TRACE(::testing::Message() << "trial " << trial << " cell "
                                            << cell_m << " rows " << rows
                                            << " blocks " << max_blocks);
          const int bands =
              static_cast<int>((one.ny + rows - 1) / rows);
          EXPECT_EQ(reads, bands > 1 ? 2 + bands : 2);
          banded += bands > 1;
          EXPECT_EQ(got.soundings, one.soundings);
          EXPECT_EQ(got.submaps, one.submaps);
          EXPECT_EQ(got.cells_with_overlap, one.cells_with_overlap);
          EXPECT_EQ(got.mean_m, one.mean_m);
          EXPECT_EQ(got.max_m, one.max_m);
          EXPECT_EQ(got.errors_m, one.errors_m);
          if (max_blocks == 0) {
            EXPECT_TRUE(SameBits(got.cell_error_m, one.cell_error_m));
            EXPECT_TRUE(SameBits(got.depth_m, one.depth_m));
            EXPECT_EQ(got.depth_blocks.nx, 0);
          } else {
            EXPECT_TRUE(got.cell_error_m.empty());
            EXPECT_TRUE(got.depth_m.empty());
            const BlockAverages e =
                BlocksOf(one.cell_error_m, one.nx, one.ny, max_blocks);
            const BlockAverages d =
                BlocksOf(one.depth_m, one.nx, one.ny, max_blocks);
            EXPECT_EQ(got.cell_error_blocks.factor, e.factor);
            EXPECT_EQ(got.cell_error_blocks.nx, e.nx);
            EXPECT_EQ(got.cell_error_blocks.ny, e.ny);
            EXPECT_LE(std::max(e.nx, e.ny), max_blocks);
            EXPECT_EQ(got.cell_error_blocks.sum, e.sum);
            EXPECT_EQ(got.cell_error_blocks.count, e.count);
            EXPECT_EQ(got.depth_blocks.sum, d.sum);
            EXPECT_EQ(got.depth_blocks.count, d.count);
          }
        }
      }
    }
  }
  EXPECT_GT(banded, 100);
}

// A known case: a flat seabed at 100 m seen by two passes, the second's
// depths 0.5 m deeper. Every cell the passes share has error 0.5 m exactly,
// in one pass or in bands of one row, and so has every error block.
TEST(RegistrationError, OffsetSubmapsScoreTheirOffsetInBands) {
  std::vector<GeoPing> pings;
  for (int pass = 0; pass < 2; ++pass)
    for (int k = 0; k < 100; ++k) {
      GeoPing p;
      p.t = Time::FromSeconds(200.0 * pass + 0.5 * k);
      for (double a = -10; a <= 10; a += 0.5)
        p.points.emplace_back(0.4 * k + 0.05, 8.0 * pass + a + 0.13,
                              100.0f + 0.5f * pass);
      pings.push_back(p);
    }
  RegistrationErrorOptions o;
  RegistrationErrorResult one, banded;
  ASSERT_TRUE(ComputeRegistrationError(pings, o, &one).ok());
  RegistrationErrorLayout layout;
  layout.max_cells_per_pass = 1;  // one row a pass
  layout.max_blocks = 4;
  ASSERT_TRUE(ComputeRegistrationError(pings, o, &banded, layout).ok());
  for (const RegistrationErrorResult* r : {&one, &banded}) {
    EXPECT_EQ(r->submaps, 2);
    // Overlap: y in [-1.87, 10.13] of the first pass's [-9.87, 10.13],
    // x in [0, 39.65]: 12 or 13 rows of 40 cells.
    EXPECT_GE(r->cells_with_overlap, 12 * 40);
    EXPECT_LE(r->cells_with_overlap, 13 * 40);
    EXPECT_EQ(r->mean_m, 0.5);
    EXPECT_EQ(r->max_m, 0.5);
  }
  EXPECT_EQ(banded.cells_with_overlap, one.cells_with_overlap);
  const BlockAverages& e = banded.cell_error_blocks;
  int with_error = 0;
  for (size_t k = 0; k < e.sum.size(); ++k)
    if (e.count[k] > 0) {
      EXPECT_EQ(e.sum[k] / e.count[k], 0.5);
      ++with_error;
    }
  EXPECT_GT(with_error, 0);
  // The depth blocks average the depths of every cell with soundings
  // (between 100 and 100.5 m).
  const BlockAverages& d = banded.depth_blocks;
  long cells = 0, want = 0;
  for (size_t k = 0; k < d.sum.size(); ++k)
    if (d.count[k] > 0) {
      cells += d.count[k];
      EXPECT_GE(d.sum[k] / d.count[k], 100.0);
      EXPECT_LE(d.sum[k] / d.count[k], 100.5);
    }
  for (float z : one.depth_m) want += std::isfinite(z);
  EXPECT_EQ(cells, want);
  EXPECT_GT(want, one.cells_with_overlap);
}

// A stream is read twice (extent, then statistics), one ping held at a
// time, and its failure is the computation's.
TEST(RegistrationError, StreamIsReadTwiceAndItsErrorPropagates) {
  std::vector<GeoPing> pings;
  Pass(0, 0, 0, &pings);
  Pass(200, 15.37, 0.5, &pings);
  int reads = 0;
  RegistrationErrorOptions o;
  RegistrationErrorResult streamed, held;
  ASSERT_TRUE(ComputeRegistrationError(
                  [&](const GeoPingVisitor& visit) {
                    ++reads;
                    GeoPing one;
                    for (const GeoPing& p : pings) {
                      one = p;
                      visit(one);
                      one.points.assign(one.points.size(),
                                        Eigen::Vector3f::Constant(-1e6f));
                    }
                    return Status::Ok();
                  },
                  o, &streamed)
                  .ok());
  EXPECT_EQ(reads, 2);
  ASSERT_TRUE(ComputeRegistrationError(pings, o, &held).ok());
  EXPECT_EQ(streamed.mean_m, held.mean_m);
  EXPECT_NEAR(streamed.mean_m, 0.5, 0.05);
  const Status s = ComputeRegistrationError(
      [](const GeoPingVisitor&) {
        return Status::InvalidInput("pings.bin: truncated");
      },
      o, &streamed);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("pings.bin: truncated"), std::string::npos);
}

// Bad options are refused when read, with the key's file and line.
TEST(RegistrationError, RejectsBadOptions) {
  YamlMap map;
  ASSERT_TRUE(
      YamlMap::LoadString("statistic: median\n", "reg.yaml", &map).ok());
  RegistrationErrorOptions o;
  const Status s = LoadOptions(map, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("reg.yaml:1"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("must be min or mean"), std::string::npos);
  ASSERT_TRUE(YamlMap::LoadString("statistic: min\n", "reg.yaml", &map).ok());
  EXPECT_TRUE(LoadOptions(map, &o).ok());
}

TEST(RegistrationError, GeoreferenceUsesAttitudeMountAndBeamAngles) {
  MultibeamPing ping;
  ping.beams.push_back({20.0f, 0.0f, 0.0f, 1.0f});  // nadir
  ping.beams.push_back({20.0f, static_cast<float>(M_PI / 4), 0.0f,
                        1.0f});                     // 45 deg to starboard
  ping.beams.push_back({20.0f, 0.0f, 0.0f, 0.0f});  // rejected (quality)
  SensorMount mount;
  mount.lever_arm_m = Eigen::Vector3d(1, 0, 0);
  // Heading east (yaw 90 deg), at depth 80.
  const SE3 body =
      SE3::FromRollPitchYaw(Eigen::Vector3d(10, 5, 80), 0, 0, M_PI / 2);
  std::vector<Eigen::Vector3f> pts;
  GeoreferencePing(ping, body, mount, &pts);
  ASSERT_EQ(pts.size(), 2u);
  // Lever arm 1 m forward = 1 m east.
  EXPECT_NEAR(pts[0].x(), 10, 1e-4);
  EXPECT_NEAR(pts[0].y(), 6, 1e-4);
  EXPECT_NEAR(pts[0].z(), 100, 1e-4);
  // Starboard of an east-heading vehicle is south (-x in NED).
  EXPECT_NEAR(pts[1].x(), 10 - 20 / std::sqrt(2.0), 1e-4);
  EXPECT_NEAR(pts[1].y(), 6, 1e-4);
  EXPECT_NEAR(pts[1].z(), 80 + 20 / std::sqrt(2.0), 1e-4);
}

TEST(RegistrationError, InterpolatesBetweenPosesAndNotOutside) {
  std::vector<std::pair<Time, SE3>> traj = {
      {Time::FromSeconds(0),
       SE3::FromRollPitchYaw(Eigen::Vector3d(0, 0, 0), 0, 0, 0)},
      {Time::FromSeconds(2),
       SE3::FromRollPitchYaw(Eigen::Vector3d(2, 4, 0), 0, 0, 1.0)}};
  const PoseAt at = InterpolatingPoseAt(&traj);
  const auto p = at(Time::FromSeconds(0.5));
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(p->translation().y(), 1.0, 1e-12);
  EXPECT_NEAR(RollPitchYawFromQuaternion(p->quaternion())(2), 0.25, 1e-9);
  EXPECT_FALSE(at(Time::FromSeconds(2.1)).has_value());
  EXPECT_FALSE(at(Time::FromSeconds(-0.1)).has_value());
}

}  // namespace
}  // namespace auvslam
