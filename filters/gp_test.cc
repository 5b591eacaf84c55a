#include "filters/gp.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "datasets/random.h"

namespace auvslam {
namespace {

TEST(SparseKernel, ExactlyZeroBeyondTheLengthScaleAndSmoothInside) {
  const double l = 5, s0 = 2;
  EXPECT_DOUBLE_EQ(SparseKernel(0, l, s0), s0);
  EXPECT_EQ(SparseKernel(l, l, s0), 0.0);
  EXPECT_EQ(SparseKernel(l + 1e-9, l, s0), 0.0);
  EXPECT_EQ(SparseKernel(100, l, s0), 0.0);
  EXPECT_NEAR(SparseKernel(l - 1e-6, l, s0), 0.0, 1e-12);  // continuous at l
  double prev = s0;
  for (double d = 0.05; d < l; d += 0.05) {
    const double k = SparseKernel(d, l, s0);
    EXPECT_LT(k, prev + 1e-15);  // decreasing
    EXPECT_GE(k, -1e-15);
    prev = k;
    // d/dl against central differences
    const double h = 1e-6;
    EXPECT_NEAR(
        SparseKernelDl(d, l, s0),
        (SparseKernel(d, l + h, s0) - SparseKernel(d, l - h, s0)) / (2 * h),
        1e-6);
  }
}

struct Data {
  std::vector<Eigen::Vector2d> X;
  Eigen::VectorXd z, var;
};
Data Sample(int n, double extent, uint64_t seed) {
  Rng rng(seed);
  Data d;
  d.z.resize(n);
  d.var.resize(n);
  for (int i = 0; i < n; ++i) {
    d.X.emplace_back(rng.Uniform(0, extent), rng.Uniform(0, extent));
    d.z(i) = 100 + std::sin(d.X[i].x() / 4) + 0.5 * std::cos(d.X[i].y() / 3) +
             rng.Gaussian(0, 0.05);
    d.var(i) = 0.0025 * (1 + rng.Uniform());
  }
  return d;
}

// The GP (dense and CHOLMOD) equals a dense reference written from the
// textbook formulas with an explicit inverse.
TEST(GaussianProcess2d, DenseAndSparseEqualTheReference) {
  const Data d = Sample(150, 30, 3);
  GpHyperparameters h;
  h.length_m = 6;
  h.sigma0 = 0.8;
  h.noise_std_m = 0.05;
  const int n = static_cast<int>(d.X.size());
  Eigen::MatrixXd K(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      K(i, j) = SparseKernel((d.X[i] - d.X[j]).norm(), h.length_m, h.sigma0) +
                (i == j ? h.noise_std_m * h.noise_std_m + d.var(i) : 0.0);
  const Eigen::MatrixXd Kinv = K.fullPivLu().inverse();
  const double m = d.z.mean();
  const Eigen::VectorXd y = d.z.array() - m;
  const double lml_ref = -0.5 * y.dot(Kinv * y) -
                         0.5 * std::log(K.determinant()) -
                         0.5 * n * std::log(2 * M_PI);
  GaussianProcess2d dense, sparse;
  ASSERT_TRUE(
      dense.Fit(d.X, d.z, d.var, h, GaussianProcess2d::Solver::kDense).ok());
  ASSERT_TRUE(
      sparse.Fit(d.X, d.z, d.var, h, GaussianProcess2d::Solver::kSparseCholmod)
          .ok());
  EXPECT_LT(sparse.nonzeros(),
            static_cast<size_t>(n) * n / 4);  // compact support: sparse
  EXPECT_NEAR(dense.LogMarginalLikelihood(), lml_ref,
              1e-6 * std::fabs(lml_ref));
  EXPECT_NEAR(sparse.LogMarginalLikelihood(), lml_ref,
              1e-6 * std::fabs(lml_ref));
  Rng rng(9);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector2d x(rng.Uniform(0, 30), rng.Uniform(0, 30));
    Eigen::VectorXd ks(n);
    for (int i = 0; i < n; ++i)
      ks(i) = SparseKernel((d.X[i] - x).norm(), h.length_m, h.sigma0);
    const double mean_ref = m + ks.dot(Kinv * y),
                 var_ref = h.sigma0 - ks.dot(Kinv * ks);
    double md, vd, ms, vs;
    dense.Predict(x, &md, &vd);
    sparse.Predict(x, &ms, &vs);
    EXPECT_NEAR(md, mean_ref, 1e-8);
    EXPECT_NEAR(ms, mean_ref, 1e-8);
    EXPECT_NEAR(vd, var_ref, 1e-8);
    EXPECT_NEAR(vs, var_ref, 1e-8);
    EXPECT_GE(vd, -1e-12);
  }
  // Far from all training points the prediction is the training mean with the
  // prior variance.
  double mf, vf;
  dense.Predict(Eigen::Vector2d(200, 200), &mf, &vf);
  EXPECT_NEAR(mf, m, 1e-12);
  EXPECT_NEAR(vf, h.sigma0, 1e-12);
}

// The marginal-likelihood gradient against numeric differentiation.
TEST(GaussianProcess2d, MarginalLikelihoodGradientMatchesNumeric) {
  const Data d = Sample(80, 20, 5);
  GpHyperparameters h;
  h.length_m = 5;
  h.sigma0 = 0.6;
  h.noise_std_m = 0.08;
  GaussianProcess2d gp;
  ASSERT_TRUE(
      gp.Fit(d.X, d.z, d.var, h, GaussianProcess2d::Solver::kDense).ok());
  Eigen::Vector3d g;
  gp.LogMarginalLikelihood(&g);
  for (int k = 0; k < 3; ++k) {
    const double step = 1e-5;
    GpHyperparameters a = h, b = h;
    double* pa = k == 0 ? &a.length_m : k == 1 ? &a.sigma0 : &a.noise_std_m;
    double* pb = k == 0 ? &b.length_m : k == 1 ? &b.sigma0 : &b.noise_std_m;
    *pa += step, *pb -= step;
    GaussianProcess2d ga, gb;
    ASSERT_TRUE(
        ga.Fit(d.X, d.z, d.var, a, GaussianProcess2d::Solver::kDense).ok());
    ASSERT_TRUE(
        gb.Fit(d.X, d.z, d.var, b, GaussianProcess2d::Solver::kDense).ok());
    const double numeric =
        (ga.LogMarginalLikelihood() - gb.LogMarginalLikelihood()) / (2 * step);
    EXPECT_NEAR(g(k), numeric, 1e-4 * std::max(1.0, std::fabs(numeric)))
        << "hyperparameter " << k;
  }
}

// Regression recovers a smooth surface between its samples, and the
// marginal likelihood prefers the length scale that does.
TEST(GaussianProcess2d, InterpolatesASmoothSurface) {
  const Data d = Sample(400, 20, 7);
  GpHyperparameters h;
  h.length_m = 15;
  h.sigma0 = 0.5;
  h.noise_std_m = 0.05;
  GaussianProcess2d gp, narrow;
  ASSERT_TRUE(
      gp.Fit(d.X, d.z, d.var, h, GaussianProcess2d::Solver::kSparseCholmod)
          .ok());
  GpHyperparameters hn = h;
  hn.length_m =
      4;  // too short for wavelengths of 19-25 m: worse fit between samples
  ASSERT_TRUE(
      narrow.Fit(d.X, d.z, d.var, hn, GaussianProcess2d::Solver::kSparseCholmod)
          .ok());
  EXPECT_GT(gp.LogMarginalLikelihood(), narrow.LogMarginalLikelihood());
  double worst = 0;
  for (double x = 3; x <= 17; x += 1.7)
    for (double y = 3; y <= 17; y += 1.3) {
      double m, v;
      gp.Predict(Eigen::Vector2d(x, y), &m, &v);
      worst = std::max(worst, std::fabs(m - (100 + std::sin(x / 4) +
                                             0.5 * std::cos(y / 3))));
    }
  EXPECT_LT(worst, 0.06);  // noise std 0.05 on the samples
}

// Learning recovers the hyperparameters of data drawn from a GP with
// known ones, from a distant start, and ends at a (local) optimum.
TEST(GaussianProcess2d, LearningRecoversKnownHyperparameters) {
  const int n = 300;
  Rng rng(11);
  std::vector<Eigen::Vector2d> X;
  for (int i = 0; i < n; ++i)
    X.emplace_back(rng.Uniform(0, 30), rng.Uniform(0, 30));
  GpHyperparameters truth;
  truth.length_m = 6, truth.sigma0 = 1.0, truth.noise_std_m = 0.1;
  Eigen::MatrixXd K(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      K(i, j) =
          SparseKernel((X[i] - X[j]).norm(), truth.length_m, truth.sigma0) +
          (i == j ? 0.01 : 0.0);
  const Eigen::MatrixXd L = K.llt().matrixL();
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) w(i) = rng.Gaussian();
  const Eigen::VectorXd z = (L * w).array() + 50.0;
  GpHyperparameters start;
  start.length_m = 20, start.sigma0 = 0.1, start.noise_std_m = 0.5;
  GpLearnResult r;
  ASSERT_TRUE(LearnGpHyperparameters(X, z, Eigen::VectorXd(), start,
                                     GpLearnOptions(), &r)
                  .ok());
  EXPECT_NEAR(r.h.length_m, truth.length_m, 0.3 * truth.length_m);
  EXPECT_NEAR(r.h.sigma0, truth.sigma0, 0.6 * truth.sigma0);
  EXPECT_NEAR(r.h.noise_std_m, truth.noise_std_m, 0.04);
  GaussianProcess2d at_truth, at_start;
  ASSERT_TRUE(at_truth
                  .Fit(X, z, Eigen::VectorXd(), truth,
                       GaussianProcess2d::Solver::kDense)
                  .ok());
  ASSERT_TRUE(at_start
                  .Fit(X, z, Eigen::VectorXd(), start,
                       GaussianProcess2d::Solver::kDense)
                  .ok());
  EXPECT_GE(r.log_marginal_likelihood, at_truth.LogMarginalLikelihood() - 1e-6);
  EXPECT_GT(r.log_marginal_likelihood, at_start.LogMarginalLikelihood() + 10);
}

TEST(SparseKernel, TabulatedMatchesTheFormula) {
  double worst = 0;
  for (double d = 0; d < 12; d += 0.00123)
    worst = std::max(worst, std::fabs(SparseKernelTabulated(d, 10, 2) -
                                      SparseKernel(d, 10, 2)));
  EXPECT_LT(worst, 2 * 3e-7);
  EXPECT_EQ(SparseKernelTabulated(10, 10, 2), 0.0);
}

TEST(GaussianProcess2d, PredictManyEqualsPredict) {
  const Data d = Sample(120, 20, 9);
  GpHyperparameters h;
  h.length_m = 6;
  for (auto solver : {GaussianProcess2d::Solver::kDense,
                      GaussianProcess2d::Solver::kSparseCholmod}) {
    GaussianProcess2d gp;
    ASSERT_TRUE(gp.Fit(d.X, d.z, d.var, h, solver).ok());
    std::vector<Eigen::Vector2d> x;
    for (int k = 0; k < 30; ++k) x.emplace_back(0.7 * k, 20 - 0.6 * k);
    Eigen::VectorXd m, v;
    gp.PredictMany(x, &m, &v);
    for (int k = 0; k < 30; ++k) {
      double mk, vk;
      gp.Predict(x[k], &mk, &vk);
      EXPECT_NEAR(m(k), mk, 1e-9);
      EXPECT_NEAR(v(k), vk, 1e-9);
    }
  }
}

// Fit and PredictMany skip pairs beyond the support before the kernel:
// pairs a rounding error either side of d = l keep exactly the entries the
// kernel gives them (formula and table), in K and in the predictions.
TEST(GaussianProcess2d, PairsAtTheSupportEdgeKeepTheKernelsValue) {
  const double l = 3.0;
  std::vector<Eigen::Vector2d> X;
  for (double f : {1 - 1e-6, 1 - 1e-12, 1.0, 1 + 1e-15, 1 + 1e-12, 1.1})
    X.emplace_back(0.37 + 7 * X.size(), 1.3),
        X.emplace_back(X.back().x() + l * f, 1.3);
  const int n = static_cast<int>(X.size());
  Eigen::VectorXd z(n), var = Eigen::VectorXd::Constant(n, 0.01);
  for (int i = 0; i < n; ++i) z(i) = std::sin(X[i].x());
  GpHyperparameters h;
  h.length_m = l;
  for (bool tabulated : {false, true}) {
    auto k = [&](double d) {
      return tabulated ? SparseKernelTabulated(d, l, h.sigma0)
                       : SparseKernel(d, l, h.sigma0);
    };
    size_t nonzeros = n;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        nonzeros += 2 * (k((X[i] - X[j]).norm()) != 0);
    EXPECT_GT(nonzeros, static_cast<size_t>(n) + 2);  // some edge pairs count
    for (auto solver : {GaussianProcess2d::Solver::kDense,
                        GaussianProcess2d::Solver::kSparseCholmod}) {
      GaussianProcess2d gp;
      gp.set_tabulated_kernel(tabulated);
      ASSERT_TRUE(gp.Fit(X, z, var, h, solver).ok());
      EXPECT_EQ(gp.nonzeros(), nonzeros);
      // The mean from the kernel values directly, at test points on the
      // same edges.
      Eigen::VectorXd m, v;
      gp.PredictMany(X, &m, &v);
      for (int j = 0; j < n; ++j) {
        double expect = gp.training_mean();
        for (int i = 0; i < n; ++i)
          expect += k((X[i] - X[j]).norm()) * gp.alpha()(i);
        EXPECT_NEAR(m(j), expect, 1e-12);
      }
    }
  }
}

}  // namespace
}  // namespace auvslam
