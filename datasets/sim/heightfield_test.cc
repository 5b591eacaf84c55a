#include "datasets/sim/heightfield.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "datasets/random.h"
#include "datasets/sim/world2d.h"

namespace auvslam {
namespace {

HeightField Sampled(double x0, double y0, double cell, int nx, int ny,
                    const std::function<double(double, double)>& f) {
  std::vector<double> v(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      v[static_cast<size_t>(j) * nx + i] = f(x0 + i * cell, y0 + j * cell);
  return HeightField(x0, y0, cell, nx, ny, v);
}

TEST(HeightField, RayCastOnAPlaneIsExact) {
  // An inclined plane is exactly bilinear: every ray must hit it exactly.
  auto plane = [](double x, double y) { return 50.0 + 0.2 * x - 0.1 * y; };
  const HeightField f = Sampled(-100, -100, 2.5, 81, 81, plane);
  Rng rng(3);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d o(rng.Uniform(-40, 40), rng.Uniform(-40, 40),
                            rng.Uniform(0, 20));
    Eigen::Vector3d d(rng.Gaussian(), rng.Gaussian(),
                      std::abs(rng.Gaussian()) + 0.3);
    d.normalize();
    double r;
    // Analytic: o.z + r d.z = 50 + 0.2 (o.x + r d.x) - 0.1 (o.y + r d.y).
    const double analytic = (50 + 0.2 * o.x() - 0.1 * o.y() - o.z()) /
                            (d.z() - 0.2 * d.x() + 0.1 * d.y());
    const Eigen::Vector3d hit = o + analytic * d;
    if (analytic < 0 || !f.Contains(hit.x(), hit.y())) {
      EXPECT_FALSE(f.RayCast(o, d, 1e4, &r));  // leaves the grid first
      continue;
    }
    ASSERT_TRUE(f.RayCast(o, d, 1e4, &r));
    EXPECT_NEAR(r, analytic, 1e-9 * std::max(1.0, analytic));
  }
}

TEST(HeightField, RayCastOnASphereMatchesTheAnalyticSurface) {
  // Seabed = lower cap of a sphere (a bowl): z = c_z + sqrt(R^2 - dx^2 - dy^2).
  const double R = 60, cz = 40;
  auto bowl = [&](double x, double y) {
    return cz + std::sqrt(std::max(0.0, R * R - x * x - y * y));
  };
  const double cell = 0.05;
  const HeightField f = Sampled(-30, -30, cell, 1201, 1201, bowl);
  Rng rng(4);
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d o(rng.Uniform(-5, 5), rng.Uniform(-5, 5), 60.0);
    Eigen::Vector3d d(rng.Uniform(-0.4, 0.4), rng.Uniform(-0.4, 0.4), 1.0);
    d.normalize();
    double r;
    ASSERT_TRUE(f.RayCast(o, d, 1e3, &r));
    // Analytic ray-sphere intersection (far root: inside the sphere, going
    // down).
    const Eigen::Vector3d m = o - Eigen::Vector3d(0, 0, cz);
    const double b = m.dot(d), c = m.squaredNorm() - R * R;
    const double analytic = -b + std::sqrt(b * b - c);
    // Bilinear interpolation error of the sphere on this grid: < 1e-3 m.
    EXPECT_NEAR(r, analytic, 2e-3);
  }
}

TEST(HeightField, RayCastFromBelowFindsAKeel) {
  auto keel = [](double x, double y) { return 20.0 + 0.05 * x; };  // draft
  const HeightField f = Sampled(0, 0, 1.0, 101, 101, keel);
  double r;
  ASSERT_TRUE(f.RayCast(Eigen::Vector3d(50, 50, 70), Eigen::Vector3d(0, 0, -1),
                        1e3, &r));
  EXPECT_NEAR(r, 70 - 22.5, 1e-9);
  // Leaving the grid: no hit.
  EXPECT_FALSE(f.RayCast(Eigen::Vector3d(50, 50, 10), Eigen::Vector3d(1, 0, 0),
                         1e3, &r));
  // Max range respected.
  EXPECT_FALSE(f.RayCast(Eigen::Vector3d(50, 50, 70), Eigen::Vector3d(0, 0, -1),
                         10, &r));
}

TEST(HeightField, BilinearHeightAndGradient) {
  auto plane = [](double x, double y) { return 3.0 + 0.5 * x + 0.25 * y; };
  const HeightField f = Sampled(0, 0, 2.0, 11, 11, plane);
  double h;
  Eigen::Vector2d g;
  ASSERT_TRUE(f.HeightAndGradient(3.3, 7.7, &h, &g));
  EXPECT_NEAR(h, plane(3.3, 7.7), 1e-12);
  EXPECT_NEAR(g.x(), 0.5, 1e-12);
  EXPECT_NEAR(g.y(), 0.25, 1e-12);
  EXPECT_FALSE(f.Height(-1, 3, &h));
}

TEST(Dem, LoadsTheThreeFormats) {
  const std::string dir =
      std::string(AUVSLAM_SOURCE_DIR) + "/tests/data/terrain/";
  Dem asc, csv, xyz;
  ASSERT_TRUE(LoadDem(dir + "tiny.asc", &asc).ok());
  EXPECT_EQ(asc.nx, 4);
  EXPECT_EQ(asc.ny, 3);
  EXPECT_EQ(asc.z[0], 1);
  EXPECT_TRUE(std::isnan(asc.z[5]));  // NODATA
  ASSERT_TRUE(LoadDem(dir + "tiny.csv", &csv).ok());
  EXPECT_EQ(csv.nx, 4);
  EXPECT_EQ(csv.ny, 3);
  EXPECT_EQ(csv.z[11], 12);
  ASSERT_TRUE(LoadDem(dir + "tiny.xyz", &xyz).ok());
  EXPECT_EQ(xyz.nx, 3);
  EXPECT_EQ(xyz.ny, 2);
  // Row 0 is the northernmost (largest y) row.
  EXPECT_EQ(xyz.z[0], 4);
  EXPECT_EQ(xyz.z[5], 3);
  const Status bad = LoadDem(dir + "bad.csv", &csv);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("bad.csv:2:"), std::string::npos)
      << bad.message();
}

TEST(Dem, TheBundledRealDemsLoadAndResample) {
  const std::string dir =
      std::string(AUVSLAM_SOURCE_DIR) + "/datasets/terrains/";
  Dem volcano, topo;
  ASSERT_TRUE(LoadDem(dir + "volcano.csv", &volcano).ok());
  EXPECT_EQ(volcano.nx, 61);
  EXPECT_EQ(volcano.ny, 87);
  ASSERT_TRUE(LoadDem(dir + "topobathy_lonlat_z.xyz", &topo).ok());
  EXPECT_EQ(topo.nx, 120);
  EXPECT_EQ(topo.ny, 91);
  const HeightField f = ResampleDem(volcano, 200, 100, 1.0, 110, 90);
  EXPECT_EQ(f.nx(), 201);
  EXPECT_EQ(f.ny(), 101);
  // Range mapping within the bicubic overshoot.
  EXPECT_GT(f.MinValue(), 89.0);
  EXPECT_LT(f.MaxValue(), 111.0);
}

TEST(Fractal, SeededAndBounded) {
  HeightField a(0, 0, 1, 50, 50, std::vector<double>(2500, 10.0)), b = a, c = a;
  AddFractalDetail(7, 0.5, 8, 3, &a);
  AddFractalDetail(7, 0.5, 8, 3, &b);
  AddFractalDetail(8, 0.5, 8, 3, &c);
  EXPECT_EQ(a.values(), b.values());
  EXPECT_NE(a.values(), c.values());
  EXPECT_LE(a.MaxValue(), 10.0 + 0.5 * (1 + 0.5 + 0.25));
  EXPECT_GT(a.MaxValue() - a.MinValue(), 0.1);
}

TEST(Pockmarks, BowlsOfTheConfiguredDepthAndDiameter) {
  const HeightField flat(0, 0, 0.5, 201, 201,
                         std::vector<double>(201 * 201, 50.0));
  HeightField a = flat, b = flat, c = flat;
  AddPockmarks(3, 1, 30, 3, &a);
  AddPockmarks(3, 1, 30, 3, &b);
  AddPockmarks(4, 1, 30, 3, &c);
  EXPECT_EQ(a.values(), b.values());
  EXPECT_NE(a.values(), c.values());
  // Deepest node: at most 3 m below the seabed, and within half a cell
  // diagonal of the centre, so at least 3 (1 + cos(pi 0.36 / 15)) / 2.
  int bi = 0, bj = 0;
  for (int j = 0; j < a.ny(); ++j)
    for (int i = 0; i < a.nx(); ++i)
      if (a.node(i, j) > a.node(bi, bj)) bi = i, bj = j;
  EXPECT_LE(a.node(bi, bj), 53.0 + 1e-12);
  EXPECT_GE(a.node(bi, bj), 50.0 + 3 * 0.5 * (1 + std::cos(M_PI * 0.36 / 15)));
  // Untouched beyond the rim (15 m from the deepest node plus a cell), and
  // the depression is rotationally symmetric: equal at equal distances.
  for (int j = 0; j < a.ny(); ++j)
    for (int i = 0; i < a.nx(); ++i) {
      const double r = 0.5 * std::hypot(i - bi, j - bj);
      if (r > 15.5) {
        EXPECT_EQ(a.node(i, j), 50.0) << i << "," << j;
      }
      if (r < 14) {
        EXPECT_GT(a.node(i, j), 50.0) << i << "," << j;
      }
    }
  // Two pockmarks never make the seabed shallower.
  HeightField two = flat;
  AddPockmarks(5, 2, 30, 3, &two);
  EXPECT_GE(two.MinValue(), 50.0);
}

TEST(World2d, RayCastSegmentsAndCircles) {
  World2d w;
  w.AddSegment({10, -5}, {10, 5});
  w.AddCircle({5, 0}, 1.0);
  double r, c;
  ASSERT_TRUE(w.RayCast({0, 0}, 0.0, 100, &r, &c));
  EXPECT_NEAR(r, 4.0, 1e-12);  // the circle in front of the wall
  EXPECT_NEAR(c, 1.0, 1e-12);
  ASSERT_TRUE(w.RayCast({0, 3}, 0.0, 100, &r, &c));
  EXPECT_NEAR(r, 10.0, 1e-12);
  ASSERT_TRUE(w.RayCast({0, 0}, std::atan2(4, 10), 100, &r, &c));
  EXPECT_NEAR(r, std::hypot(10, 4), 1e-9);
  EXPECT_NEAR(c, 10 / std::hypot(10, 4), 1e-9);
  EXPECT_FALSE(w.RayCast({0, 0}, M_PI, 100, &r, &c));
}

}  // namespace
}  // namespace auvslam
