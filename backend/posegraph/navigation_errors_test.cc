// The navigation-error factors of the `posegraph` backend (costs.h): their
// Jacobians, their zero at the truth of the error model, and a smoother
// that recovers a known heading bias, compass deviation and DVL scale from
// odometry corrupted by them and a few absolute fixes.
#include "frontend/navigation_errors.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>

#include "backend/posegraph/costs.h"
#include "backend/posegraph/pose_graph_solver.h"
#include "datasets/random.h"
#include "datasets/se2.h"

namespace auvslam {
namespace {

constexpr double kDeg = M_PI / 180;

bool Check(ceres::CostFunction* cost, std::vector<std::vector<double>>& p) {
  ceres::NumericDiffOptions nd;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(cost, no_manifolds, nd);
  std::vector<double*> ptrs;
  for (auto& v : p) ptrs.push_back(v.data());
  ceres::GradientChecker::ProbeResults results;
  const bool ok = checker.Probe(ptrs.data(), 1e-6, &results);
  if (!ok) ADD_FAILURE() << results.error_log;
  delete cost;
  return ok;
}

Eigen::Matrix3d RandomInformation(Rng* rng) {
  Eigen::Matrix3d A;
  for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = rng->Gaussian();
  return A * A.transpose() + Eigen::Matrix3d::Identity();
}

// The heading the sensor reads at true heading `yaw`: psi = yaw + b(psi).
double SensorHeading(const NavigationErrorDraw& e, double yaw) {
  double psi = yaw;
  for (int it = 0; it < 6; ++it)
    psi = yaw + e.HeadingError(NavigationErrorDraw::Basis(psi));
  return psi;
}

std::vector<double> Errors(const NavigationErrorDraw& e) {
  return {e.heading[0], e.heading[1], e.heading[2],
          e.heading[3], e.heading[4], e.scale};
}

TEST(NavigationErrorCosts, JacobiansMatchNumericDifferentiation) {
  Rng rng(4);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<double> pi = {rng.Gaussian(0, 5), rng.Gaussian(0, 5),
                              rng.Uniform(-3, 3)};
    std::vector<double> pj = {pi[0] + rng.Gaussian(0, 2),
                              pi[1] + rng.Gaussian(0, 2),
                              WrapAngle(pi[2] + rng.Gaussian(0, 0.3))};
    std::vector<double> e = {rng.Gaussian(0, 0.02), rng.Gaussian(0, 0.02),
                             rng.Gaussian(0, 0.02), rng.Gaussian(0, 0.02),
                             rng.Gaussian(0, 0.02), rng.Gaussian(0, 0.01)};
    const SE2 rel =
        SE2(pi[0], pi[1], pi[2]).inverse() * SE2(pj[0], pj[1], pj[2]);
    const Eigen::Vector3d delta(rel.x() + rng.Gaussian(0, 0.1),
                                rel.y() + rng.Gaussian(0, 0.1),
                                rel.yaw() + rng.Gaussian(0, 0.05));
    const auto hi = NavigationErrorDraw::Basis(rng.Uniform(-3, 3)),
               hj = NavigationErrorDraw::Basis(rng.Uniform(-3, 3));
    std::vector<std::vector<double>> p = {pi, pj, e};
    EXPECT_TRUE(Check(NewNavigationOdometry2dCost(
                          delta, RandomInformation(&rng), hi, hj, false),
                      p));
    std::vector<std::vector<double>> ps = {
        pi, pj, e, {rng.Gaussian(0, 0.01)}, {rng.Gaussian(0, 0.01)}};
    EXPECT_TRUE(Check(NewNavigationOdometry2dCost(
                          delta, RandomInformation(&rng), hi, hj, true),
                      ps));
    std::vector<std::vector<double>> ph = {pi, e};
    EXPECT_TRUE(Check(NewNavigationHeading2dCost(pi[2] + rng.Gaussian(0, 0.05),
                                                 0.01, hi, false),
                      ph));
    std::vector<std::vector<double>> phs = {pi, e, {rng.Gaussian(0, 0.01)}};
    EXPECT_TRUE(Check(NewNavigationHeading2dCost(pi[2] + rng.Gaussian(0, 0.05),
                                                 0.01, hi, true),
                      phs));
    std::vector<std::vector<double>> pg = {{rng.Gaussian()}, {rng.Gaussian()}};
    EXPECT_TRUE(Check(NewGaussMarkovCost(0.9, 0.3), pg));
  }
}

// Odometry measured as the error model says (the DVL displacement (1 + s)
// x the true one in the sensor-heading frame, the heading readings
// psi = yaw + b(psi)) has zero residuals at the true poses and errors; a
// wrong scale or bias does not.
TEST(NavigationErrorCosts, ZeroAtTheTruthOfTheErrorModel) {
  Rng rng(6);
  NavigationErrorDraw truth;
  truth.heading = {0.01, -0.004, 0.006, 0.003, -0.002};
  truth.slow = 0.003;
  truth.scale = 0.02;
  for (int trial = 0; trial < 20; ++trial) {
    const double yi = rng.Uniform(-3, 3),
                 yj = WrapAngle(yi + rng.Gaussian(0, 0.5));
    const Eigen::Vector2d ti(rng.Gaussian(0, 9), rng.Gaussian(0, 9)),
        tj = ti + Eigen::Vector2d(rng.Gaussian(0, 3), rng.Gaussian(0, 3));
    const double psi_i = SensorHeading(truth, yi),
                 psi_j = SensorHeading(truth, yj);
    const Eigen::Vector2d body =
        (1 + truth.scale) * (Eigen::Rotation2Dd(-yi) * (tj - ti));
    const Eigen::Vector3d delta(body.x(), body.y(), WrapAngle(psi_j - psi_i));
    std::vector<double> e = Errors(truth), g = {truth.slow};
    const double pi[3] = {ti.x(), ti.y(), yi}, pj[3] = {tj.x(), tj.y(), yj};
    const double* blocks[5] = {pi, pj, e.data(), g.data(), g.data()};
    std::unique_ptr<ceres::CostFunction> odo(NewNavigationOdometry2dCost(
        delta, Eigen::Matrix3d::Identity(), NavigationErrorDraw::Basis(psi_i),
        NavigationErrorDraw::Basis(psi_j), true));
    double r[3];
    ASSERT_TRUE(odo->Evaluate(blocks, r, nullptr));
    EXPECT_LT(Eigen::Vector3d(r[0], r[1], r[2]).norm(), 1e-9);
    std::unique_ptr<ceres::CostFunction> heading(NewNavigationHeading2dCost(
        psi_j, 0.01, NavigationErrorDraw::Basis(psi_j), true));
    const double* hb[3] = {pj, e.data(), g.data()};
    ASSERT_TRUE(heading->Evaluate(hb, r, nullptr));
    EXPECT_LT(std::abs(r[0]), 1e-9);
    std::vector<double> wrong = e;
    wrong[5] = 0;  // no scale
    const double* wb[5] = {pi, pj, wrong.data(), g.data(), g.data()};
    ASSERT_TRUE(odo->Evaluate(wb, r, nullptr));
    EXPECT_GT(Eigen::Vector2d(r[0], r[1]).norm(), 0.01 * body.norm() / 2);
  }
}

// A lawnmower survey (legs of 200 m east and west 30 m apart, turns of 30
// s; a node a second), odometry and heading readings corrupted by a known
// bias A = 0.8 deg, deviation C = 0.4 deg and DVL scale s = 1.5 %, absolute
// position fixes every 50 s (std 1 m). With the error block the smoother
// recovers what the survey observes (the heading error on the legs, the
// scale) within 3 sigma of the marginal covariance, and its position error
// is lower than the same graph's without them.
struct Survey {
  std::vector<Eigen::Vector3d> truth;
  std::vector<double> psi;           // heading readings
  std::vector<Eigen::Vector3d> odo;  // increment k -> k + 1
  std::vector<std::pair<int, Eigen::Vector2d>> fixes;
};

Survey MakeSurvey(const NavigationErrorDraw& e, Rng* rng) {
  Survey s;
  Eigen::Vector3d p(0, 0, 0);
  std::vector<double> rates;
  for (int leg = 0; leg < 5; ++leg) {
    rates.insert(rates.end(), 200, 0.0);
    rates.insert(rates.end(), 30, (leg % 2 ? -M_PI : M_PI) / 30);
  }
  const double sread = 0.05 * kDeg;
  s.truth.push_back(p);
  s.psi.push_back(SensorHeading(e, 0) + rng->Gaussian(0, sread));
  for (size_t k = 0; k < rates.size(); ++k) {
    const double w = rates[k], v = w == 0 ? 1.0 : 30 / M_PI * std::abs(w);
    Eigen::Vector3d q = p;
    q.head<2>() +=
        v * Eigen::Vector2d(std::cos(p(2) + w / 2), std::sin(p(2) + w / 2));
    q(2) = WrapAngle(p(2) + w);
    const Eigen::Vector2d body =
        (1 + e.scale) * (Eigen::Rotation2Dd(-p(2)) * (q - p).head<2>());
    s.odo.emplace_back(
        body.x() + rng->Gaussian(0, 0.01), body.y() + rng->Gaussian(0, 0.01),
        WrapAngle(SensorHeading(e, q(2)) - SensorHeading(e, p(2))) +
            rng->Gaussian(0, 0.001));
    s.truth.push_back(q);
    s.psi.push_back(SensorHeading(e, q(2)) + rng->Gaussian(0, sread));
    if ((k + 1) % 50 == 0)
      s.fixes.emplace_back(
          static_cast<int>(k + 1),
          q.head<2>() + Eigen::Vector2d(rng->Gaussian(), rng->Gaussian()));
    p = q;
  }
  return s;
}

struct SurveyFit {
  std::vector<std::array<double, 3>> x;
  std::array<double, 6> e = {};
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  double ate_m = 0;
};

SurveyFit Fit(const Survey& s, bool with_errors) {
  SurveyFit f;
  f.x.push_back({0, 0, s.psi[0]});
  for (const Eigen::Vector3d& d : s.odo) {  // DR from the start
    const auto& a = f.x.back();
    const SE2 b = SE2(a[0], a[1], a[2]) * SE2(d(0), d(1), d(2));
    f.x.push_back({b.x(), b.y(), b.yaw()});
  }
  FactorGraph g;
  const Eigen::Matrix3d info =
      Eigen::Vector3d(1e4, 1e4, 1e6).asDiagonal();  // the noise above
  const double sread = 0.05 * kDeg;
  for (size_t k = 0; k < s.odo.size(); ++k) {
    const auto hi = NavigationErrorDraw::Basis(s.psi[k]),
               hj = NavigationErrorDraw::Basis(s.psi[k + 1]);
    if (with_errors)
      g.Add(NewNavigationOdometry2dCost(s.odo[k], info, hi, hj, false), nullptr,
            {f.x[k].data(), f.x[k + 1].data(), f.e.data()});
    else
      g.Add(NewGeodesic2dCost(s.odo[k], info), nullptr,
            {f.x[k].data(), f.x[k + 1].data()});
  }
  for (size_t k = 1; k < f.x.size(); ++k) {
    if (with_errors)
      g.Add(NewNavigationHeading2dCost(
                s.psi[k], sread, NavigationErrorDraw::Basis(s.psi[k]), false),
            nullptr, {f.x[k].data(), f.e.data()});
    else
      g.Add(NewHeadingPrior2dCost(s.psi[k], sread), nullptr, {f.x[k].data()});
  }
  for (const auto& [k, z] : s.fixes)
    g.Add(NewPositionPrior2dCost(z, Eigen::Matrix2d::Identity()), nullptr,
          {f.x[k].data()});
  if (with_errors)
    g.Add(NewNavigationErrorPrior(
              {1 * kDeg, 0.5 * kDeg, 0.5 * kDeg, 0.5 * kDeg, 0.5 * kDeg, 0.02}),
          nullptr, {f.e.data()});
  g.SetManifold(f.x[0].data(), g.Own(std::make_unique<ceres::SubsetManifold>(
                                   3, std::vector<int>{0, 1})));
  PoseGraphSolver::Options o;
  o.max_iterations = 100;
  PoseGraphSolver::Summary summary;
  PoseGraphSolver(o).Solve(&g, &summary);
  double sum = 0;
  for (size_t k = 0; k < f.x.size(); ++k)
    sum += (Eigen::Vector2d(f.x[k][0], f.x[k][1]) - s.truth[k].head<2>())
               .squaredNorm();
  f.ate_m = std::sqrt(sum / f.x.size());
  if (with_errors) {
    ceres::Covariance::Options co;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> b = {
        {f.e.data(), f.e.data()}};
    EXPECT_TRUE(cov.Compute(b, g.problem()));
    cov.GetCovarianceBlock(f.e.data(), f.e.data(), f.cov.data());
  }
  return f;
}

TEST(NavigationErrorCosts, SmootherRecoversBiasDeviationAndScale) {
  NavigationErrorDraw truth;
  truth.heading = {0.8 * kDeg, 0, 0.4 * kDeg, 0, 0};
  truth.scale = 0.015;
  Rng rng(9);
  const Survey s = MakeSurvey(truth, &rng);
  const SurveyFit with = Fit(s, true), without = Fit(s, false);
  // On the legs (east and west) b = A + E +- C is observed; A and E apart
  // only through the turns, so the test is on b at the legs' headings.
  for (double psi : {0.0, M_PI}) {
    const auto h = NavigationErrorDraw::Basis(psi);
    Eigen::Matrix<double, 6, 1> w = Eigen::Matrix<double, 6, 1>::Zero();
    double b = 0, b_true = 0;
    for (int k = 0; k < 5; ++k) {
      w(k) = h[k];
      b += h[k] * with.e[k];
      b_true += h[k] * truth.heading[k];
    }
    // The prior std of b there: the RSS of the priors below.
    const double sigma = std::sqrt(w.dot(with.cov * w)),
                 prior = std::sqrt(1 + 2 * 0.5 * 0.5) * kDeg;
    EXPECT_LT(std::abs(b - b_true), 3 * sigma) << "heading " << psi;
    EXPECT_LT(sigma, 0.25 * prior) << "heading " << psi;
  }
  const double sigma_s = std::sqrt(with.cov(5, 5));
  EXPECT_LT(std::abs(with.e[5] - truth.scale), 3 * sigma_s);
  EXPECT_LT(sigma_s, 0.3 * truth.scale);
  EXPECT_LT(with.ate_m, 0.5 * without.ate_m)
      << with.ate_m << " vs " << without.ate_m;
}

// The range factor with the beacon's errors: Jacobians against numeric
// differentiation (pose, range model, survey error, range error), and the
// 2-vector prior's.
TEST(BeaconErrorCosts, JacobiansMatchNumericDifferentiation) {
  Rng rng(21);
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::Vector2d b(rng.Gaussian(0, 5), rng.Gaussian(0, 5));
    std::vector<std::vector<double>> p = {
        {b.x() + rng.Gaussian(0, 20), b.y() + rng.Gaussian(0, 20),
         rng.Uniform(-3, 3)},
        {1 + rng.Gaussian(0, 0.02), rng.Gaussian(0, 1)},
        {rng.Gaussian(0, 2), rng.Gaussian(0, 2)},
        {rng.Gaussian(0, 1)}};
    EXPECT_TRUE(Check(NewRangeWithBeaconErrors2dCost(
                          b, rng.Uniform(0, 10), rng.Uniform(10, 40),
                          rng.Uniform(0.1, 2)),
                      p));
    std::vector<std::vector<double>> q = {{rng.Gaussian(), rng.Gaussian()}};
    EXPECT_TRUE(Check(NewZeroMeanPrior2Cost(rng.Uniform(0.5, 3)), q));
  }
}

// The odometry edge with the DVL's slow velocity error (with and without
// the slow heading error): Jacobians against numeric differentiation, and
// its zero where the increment is the true displacement plus dt v over
// (1 + s); the 2-vector Gauss-Markov step's Jacobians.
TEST(DvlVelocityErrorCosts, JacobiansMatchNumericDifferentiationAndZeroAtTruth) {
  Rng rng(31);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> pi = {rng.Gaussian(0, 5), rng.Gaussian(0, 5),
                              rng.Uniform(-3, 3)};
    std::vector<double> pj = {pi[0] + rng.Gaussian(0, 2),
                              pi[1] + rng.Gaussian(0, 2),
                              WrapAngle(pi[2] + rng.Gaussian(0, 0.3))};
    std::vector<double> e = {0, 0, 0, 0, 0, rng.Gaussian(0, 0.01)};
    std::vector<double> v = {rng.Gaussian(0, 0.01), rng.Gaussian(0, 0.01)};
    const double dt = rng.Uniform(0.5, 5);
    const SE2 rel =
        SE2(pi[0], pi[1], pi[2]).inverse() * SE2(pj[0], pj[1], pj[2]);
    // The increment a DVL with these errors measures (no heading error).
    const Eigen::Vector3d exact((1 + e[5]) * rel.x() + dt * v[0],
                                (1 + e[5]) * rel.y() + dt * v[1], rel.yaw());
    const auto h = NavigationErrorDraw::Basis(0);
    std::unique_ptr<ceres::CostFunction> at_truth(NewNavigationOdometry2dCost(
        exact, Eigen::Matrix3d::Identity(), h, h, false, dt));
    const double* params[] = {pi.data(), pj.data(), e.data(), v.data()};
    double r[3];
    ASSERT_TRUE(at_truth->Evaluate(params, r, nullptr));
    EXPECT_LT(Eigen::Vector3d(r[0], r[1], r[2]).norm(), 1e-9);
    const Eigen::Vector3d delta = exact + Eigen::Vector3d(rng.Gaussian(0, 0.1),
                                                         rng.Gaussian(0, 0.1),
                                                         rng.Gaussian(0, 0.05));
    const auto hi = NavigationErrorDraw::Basis(rng.Uniform(-3, 3)),
               hj = NavigationErrorDraw::Basis(rng.Uniform(-3, 3));
    std::vector<std::vector<double>> p = {pi, pj, e, v};
    EXPECT_TRUE(Check(NewNavigationOdometry2dCost(
                          delta, RandomInformation(&rng), hi, hj, false, dt),
                      p));
    std::vector<std::vector<double>> ps = {
        pi, pj, e, {rng.Gaussian(0, 0.01)}, {rng.Gaussian(0, 0.01)}, v};
    EXPECT_TRUE(Check(NewNavigationOdometry2dCost(
                          delta, RandomInformation(&rng), hi, hj, true, dt),
                      ps));
    std::vector<std::vector<double>> q = {v, {rng.Gaussian(0, 0.01),
                                              rng.Gaussian(0, 0.01)}};
    EXPECT_TRUE(Check(NewGaussMarkov2Cost(rng.Uniform(0.5, 0.99), 0.003), q));
  }
}

// A survey with good odometry and heading, no fixes, and ranges every 10 s
// to three beacons that stand 1.5-3 m from their surveyed positions: the
// smoother with the survey errors as variables (prior 2 m) recovers each
// within 3 sigma, where sigma is well below the prior, and its ATE is less
// than half that of the smoother that takes the surveyed positions as
// true.
TEST(BeaconErrorCosts, SmootherRecoversBeaconSurveyErrors) {
  Rng rng(23);
  const Survey s = MakeSurvey(NavigationErrorDraw{}, &rng);
  const Eigen::Vector2d surveyed[3] = {{-150, 200}, {600, -150}, {1100, 250}};
  const Eigen::Vector2d offset[3] = {{2.0, -1.5}, {-2.5, 1.0}, {1.0, 2.5}};
  const double sr = 0.3, sb = 2.0, sread = 0.05 * kDeg;
  std::vector<std::pair<int, std::array<double, 2>>> ranges;  // node, (beacon, r)
  for (size_t k = 10; k < s.truth.size(); k += 10)
    for (int j = 0; j < 3; ++j)
      ranges.push_back(
          {static_cast<int>(k),
           {static_cast<double>(j),
            (s.truth[k].head<2>() - surveyed[j] - offset[j]).norm() +
                rng.Gaussian(0, sr)}});
  auto fit = [&](bool with, std::array<std::array<double, 2>, 3>* d,
                 Eigen::Matrix2d* cov0) {
    std::vector<std::array<double, 3>> x = {{0, 0, s.psi[0]}};
    for (const Eigen::Vector3d& o : s.odo) {
      const auto& a = x.back();
      const SE2 b = SE2(a[0], a[1], a[2]) * SE2(o(0), o(1), o(2));
      x.push_back({b.x(), b.y(), b.yaw()});
    }
    std::array<double, 2> model = {1.0, 0.0};
    double zero = 0;
    *d = {};
    FactorGraph g;
    const Eigen::Matrix3d info = Eigen::Vector3d(1e4, 1e4, 1e6).asDiagonal();
    for (size_t k = 0; k < s.odo.size(); ++k)
      g.Add(NewGeodesic2dCost(s.odo[k], info), nullptr,
            {x[k].data(), x[k + 1].data()});
    for (size_t k = 1; k < x.size(); ++k)
      g.Add(NewHeadingPrior2dCost(s.psi[k], sread), nullptr, {x[k].data()});
    for (const auto& [k, br] : ranges) {
      const int j = static_cast<int>(br[0]);
      if (with)
        g.Add(NewRangeWithBeaconErrors2dCost(surveyed[j], 0, br[1], sr),
              nullptr, {x[k].data(), model.data(), (*d)[j].data(), &zero});
      else
        g.Add(NewRange2dCost(surveyed[j], 0, br[1], sr), nullptr,
              {x[k].data(), model.data()});
    }
    g.SetConstant(model.data());
    if (with) {
      g.SetConstant(&zero);
      for (auto& dj : *d) g.Add(NewZeroMeanPrior2Cost(sb), nullptr, {dj.data()});
    }
    g.SetConstant(x[0].data());
    PoseGraphSolver::Options o;
    o.max_iterations = 100;
    PoseGraphSolver::Summary summary;
    PoseGraphSolver(o).Solve(&g, &summary);
    if (with) {
      ceres::Covariance::Options co;
      ceres::Covariance cov(co);
      std::vector<std::pair<const double*, const double*>> b;
      for (auto& dj : *d) b.push_back({dj.data(), dj.data()});
      EXPECT_TRUE(cov.Compute(b, g.problem()));
      for (int j = 0; j < 3; ++j)
        cov.GetCovarianceBlock((*d)[j].data(), (*d)[j].data(),
                               cov0[j].data());
    }
    double sum = 0;
    for (size_t k = 0; k < x.size(); ++k)
      sum += (Eigen::Vector2d(x[k][0], x[k][1]) - s.truth[k].head<2>())
                 .squaredNorm();
    return std::sqrt(sum / x.size());
  };
  std::array<std::array<double, 2>, 3> d, unused;
  Eigen::Matrix2d cov[3], cov_unused[3];
  const double ate_with = fit(true, &d, cov),
               ate_without = fit(false, &unused, cov_unused);
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector2d e = Eigen::Vector2d(d[j][0], d[j][1]) - offset[j];
    EXPECT_LT(e.dot(cov[j].ldlt().solve(e)), 11.8) << j;  // chi2_0.997(2)
    EXPECT_LT(std::sqrt(cov[j].trace() / 2), 0.5 * sb) << j;
  }
  EXPECT_LT(ate_with, 0.5 * ate_without) << ate_with << " vs " << ate_without;
}

}  // namespace
}  // namespace auvslam
