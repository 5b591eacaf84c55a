#include "backend/posegraph/marginalization.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <vector>

#include "datasets/random.h"

namespace auvslam {
namespace {

// Linear factors on 2-vectors: U (sum_i A_i x_i - z), A_i = +-I.
class LinearCost : public ceres::CostFunction {
 public:
  LinearCost(std::vector<double> signs, const Eigen::Vector2d& z,
             const Eigen::Matrix2d& u)
      : signs_(std::move(signs)), z_(z), u_(u) {
    set_num_residuals(2);
    for (size_t i = 0; i < signs_.size(); ++i)
      mutable_parameter_block_sizes()->push_back(2);
  }
  bool Evaluate(double const* const* x, double* residuals,
                double** jacobians) const override {
    Eigen::Vector2d s = -z_;
    for (size_t i = 0; i < signs_.size(); ++i)
      s += signs_[i] * Eigen::Map<const Eigen::Vector2d>(x[i]);
    Eigen::Map<Eigen::Vector2d> r(residuals);
    r = u_ * s;
    if (!jacobians) return true;
    for (size_t i = 0; i < signs_.size(); ++i) {
      if (!jacobians[i]) continue;
      Eigen::Map<Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> j(jacobians[i]);
      j = signs_[i] * u_;
    }
    return true;
  }

 private:
  std::vector<double> signs_;
  Eigen::Vector2d z_;
  Eigen::Matrix2d u_;
};

Eigen::Matrix2d RandomSqrtInformation(Rng* rng) {
  Eigen::Matrix2d u;
  u << 1 + rng->Uniform(0, 2), rng->Gaussian(0, 0.5), 0,
      1 + rng->Uniform(0, 2);  // upper triangular, full rank
  return u;
}

// One factor of the chain: nodes (kNone: none), the shared bias, z, U.
struct Spec {
  std::vector<int> nodes;
  std::vector<double> signs;  // per node, then the bias's (if used)
  bool bias = false;
  Eigen::Vector2d z;
  Eigen::Matrix2d u;
};

void SolveExactly(ceres::Problem* problem) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 100;
  o.initial_trust_region_radius = 1e16;  // the first step is Gauss-Newton's
  // Stop on the gradient once the Gauss-Newton step has reached the
  // optimum: there round-off makes further steps' model decrease <= 0,
  // which Ceres counts as invalid steps and, after 5, as a FAILURE whose
  // parameters it does not write back.
  o.function_tolerance = 1e-20;
  o.gradient_tolerance = 1e-10;
  o.parameter_tolerance = 1e-20;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary s;
  ceres::Solve(o, problem, &s);
  ASSERT_NE(s.termination_type, ceres::FAILURE) << s.message;
}

void AddSpec(const Spec& f, std::vector<std::array<double, 2>>* x,
             std::array<double, 2>* bias, ceres::Problem* problem) {
  std::vector<double*> blocks;
  for (int k : f.nodes) blocks.push_back((*x)[k].data());
  if (f.bias) blocks.push_back(bias->data());
  problem->AddResidualBlock(new LinearCost(f.signs, f.z, f.u), nullptr,
                            blocks);
}

// A linear-Gaussian chain with a shared bias block, absolute measurements
// and short loops inside the window: the window with the Schur prior gives,
// at every step, the batch optimum of the graph so far for the newest node
// and the bias (the causal estimate of full smoothing).
TEST(Marginalization, LinearChainWindowEqualsBatchAtEveryStep) {
  Rng rng(3);
  const int n = 60, window = 6;
  std::vector<Spec> specs;
  std::vector<std::array<double, 2>> xw(n, {0, 0});  // the window's state
  std::array<double, 2> bias_w = {0, 0};
  MarginalizationPrior prior;
  int lo = 0;  // first node not marginalised
  std::vector<bool> used(0);
  int steps_checked = 0;
  for (int t = 0; t < n; ++t) {
    auto add = [&](Spec s) {
      specs.push_back(std::move(s));
      used.push_back(false);
    };
    if (t == 0) {
      add({{0}, {1.0}, false, Eigen::Vector2d(1, 2),
           RandomSqrtInformation(&rng)});
    } else {
      add({{t - 1, t}, {-1.0, 1.0}, false,
           Eigen::Vector2d(rng.Gaussian(1, 0.3), rng.Gaussian(0, 0.3)),
           RandomSqrtInformation(&rng)});
      xw[t] = {xw[t - 1][0] + 1, xw[t - 1][1]};
    }
    if (t % 4 == 3 && t >= 3)
      add({{t - 3, t}, {-1.0, 1.0}, false,
           Eigen::Vector2d(rng.Gaussian(3, 0.3), rng.Gaussian(0, 0.3)),
           RandomSqrtInformation(&rng)});
    if (t % 5 == 2)  // x_t + b observed
      add({{t}, {1.0, 1.0}, true,
           Eigen::Vector2d(t + rng.Gaussian(0, 1), rng.Gaussian(0, 1)),
           RandomSqrtInformation(&rng)});
    if (t % 7 == 0)
      add({{t}, {1.0}, false,
           Eigen::Vector2d(t + rng.Gaussian(0, 1), rng.Gaussian(0, 1)),
           RandomSqrtInformation(&rng)});
    // The window: the prior and every factor not yet marginalised.
    ceres::Problem w;
    std::vector<std::pair<ceres::ResidualBlockId, size_t>> ids;
    if (!prior.empty())
      w.AddResidualBlock(prior.NewCost(), nullptr, prior.blocks());
    for (size_t i = 0; i < specs.size(); ++i) {
      if (used[i]) continue;
      for (int k : specs[i].nodes) ASSERT_GE(k, lo);  // never reaches back
      AddSpec(specs[i], &xw, &bias_w, &w);
    }
    SolveExactly(&w);
    // The batch over the graph so far, from zero.
    std::vector<std::array<double, 2>> xb(n, {0, 0});
    std::array<double, 2> bias_b = {0, 0};
    ceres::Problem b;
    for (const Spec& s : specs) AddSpec(s, &xb, &bias_b, &b);
    SolveExactly(&b);
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(xw[t][c], xb[t][c], 1e-9) << "step " << t;
      if (t >= 2) {
        EXPECT_NEAR(bias_w[c], bias_b[c], 1e-9) << "step " << t;
      }
    }
    ++steps_checked;
    // Marginalise the oldest node once the window is full.
    if (t - lo + 1 > window) {
      std::vector<ceres::ResidualBlockId> consumed;
      MarginalizationSummary ms;
      ASSERT_TRUE(Marginalize(&w, {xw[lo].data()}, MarginalizationOptions(),
                              &prior, &consumed, &ms)
                      .ok());
      EXPECT_EQ(ms.leaving_size, 2);
      EXPECT_EQ(ms.factors, static_cast<int>(consumed.size()));
      // Every factor on the node, and the old prior when it had one.
      int on_node = 0;
      for (size_t i = 0; i < specs.size(); ++i)
        if (!used[i] && specs[i].nodes.front() == lo) {
          used[i] = true;
          ++on_node;
        }
      EXPECT_EQ(ms.factors, on_node + (lo > 0 ? 1 : 0));
      // The prior is bounded: the next node, the loop's ends and the bias.
      EXPECT_LE(ms.kept_size, 2 * 5);
      ++lo;
    }
  }
  EXPECT_EQ(steps_checked, n);
  EXPECT_EQ(lo, n - window);
}

// A leaving block seen only through a relative factor leaves nothing; one
// with a single-coordinate observation leaves a rank-1 prior on the other
// block, which does not constrain the unobserved direction.
TEST(Marginalization, RankDeficientInformationIsKeptToItsObservedDirections) {
  std::array<double, 2> a = {0.3, -0.2}, b = {1.1, 0.4};
  {
    ceres::Problem p;
    p.AddResidualBlock(new LinearCost({-1, 1}, Eigen::Vector2d(1, 0),
                                      Eigen::Matrix2d::Identity()),
                       nullptr, {a.data(), b.data()});
    MarginalizationPrior prior;
    MarginalizationSummary ms;
    ASSERT_TRUE(
        Marginalize(&p, {a.data()}, MarginalizationOptions(), &prior, nullptr,
                    &ms)
            .ok());
    EXPECT_EQ(ms.rank, 0);
    EXPECT_TRUE(prior.empty());
  }
  ceres::Problem p;
  p.AddResidualBlock(new LinearCost({-1, 1}, Eigen::Vector2d(1, 0),
                                    Eigen::Matrix2d::Identity()),
                     nullptr, {a.data(), b.data()});
  Eigen::Matrix2d u = Eigen::Matrix2d::Zero();
  u(0, 0) = 2;  // observes a's first coordinate only
  p.AddResidualBlock(new LinearCost({1}, Eigen::Vector2d(0.5, 0), u), nullptr,
                     {a.data()});
  MarginalizationPrior prior;
  MarginalizationSummary ms;
  ASSERT_TRUE(Marginalize(&p, {a.data()}, MarginalizationOptions(), &prior,
                          nullptr, &ms)
                  .ok());
  EXPECT_EQ(ms.leaving_rank, 2);
  EXPECT_EQ(ms.rank, 1);
  ASSERT_EQ(prior.S().rows(), 1);
  EXPECT_NEAR(prior.S()(0, 1), 0, 1e-12);  // nothing on b's second coordinate
  // Information 1/(1/4 + 1) on b_x: the relative factor's unit variance
  // plus the observation's 1/4.
  EXPECT_NEAR(prior.S()(0, 0) * prior.S()(0, 0), 1 / 1.25, 1e-12);
  // Minimising the prior alone gives b_x = a's observation + the offset.
  std::array<double, 2> bb = b;
  ceres::Problem q;
  q.AddResidualBlock(prior.NewCost(), nullptr, {b.data()});
  SolveExactly(&q);
  EXPECT_NEAR(b[0], 0.5 + 1, 1e-9);
  EXPECT_NEAR(b[1], bb[1], 1e-12);
}

// A nonlinear factor joining blocks of sizes 2, 2 and 3.
struct Nonlinear {
  template <class T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    r[0] = sin(a[0]) * b[0] + c[0] * c[2] - 0.3;
    r[1] = a[1] * a[1] + cos(b[1]) * c[1] + c[2];
    r[2] = a[0] * c[0] + b[1] - 2.0 * c[2] * c[2];
    return true;
  }
};

// The prior's Jacobian against numeric differentiation, on a Euclidean
// block and a subset-manifold block (Minus over the free coordinates),
// away from the linearisation point.
TEST(Marginalization, PriorJacobianMatchesNumericDifferentiation) {
  Rng rng(5);
  std::array<double, 2> a = {0.1, 0.2}, b = {1.0, -0.5};
  std::array<double, 3> c = {0.3, 0.7, -0.4};
  ceres::SubsetManifold subset(3, {1});  // c[1] held
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem p(po);
  p.AddResidualBlock(
      new ceres::AutoDiffCostFunction<Nonlinear, 3, 2, 2, 3>(new Nonlinear),
      nullptr, {a.data(), b.data(), c.data()});
  p.AddResidualBlock(new LinearCost({1}, Eigen::Vector2d(0, 0),
                                    Eigen::Matrix2d::Identity()),
                     nullptr, {a.data()});
  p.SetManifold(c.data(), &subset);
  MarginalizationPrior prior;
  MarginalizationSummary ms;
  ASSERT_TRUE(Marginalize(&p, {a.data()}, MarginalizationOptions(), &prior,
                          nullptr, &ms)
                  .ok());
  EXPECT_EQ(ms.kept_size, 2 + 2);  // b, and c's two free coordinates
  ASSERT_FALSE(prior.empty());
  ASSERT_EQ(prior.blocks().size(), 2u);
  std::unique_ptr<ceres::CostFunction> cost(prior.NewCost());
  // At x0 the residual is e.
  {
    std::vector<double> r(prior.S().rows());
    const double* x[] = {b.data(), c.data()};
    ASSERT_TRUE(cost->Evaluate(x, r.data(), nullptr));
    for (size_t i = 0; i < r.size(); ++i)
      EXPECT_NEAR(r[i], prior.e()(i), 1e-15);
  }
  std::vector<const ceres::Manifold*> manifolds = {nullptr, &subset};
  ceres::NumericDiffOptions nd;
  ceres::GradientChecker checker(cost.get(), &manifolds, nd);
  for (int trial = 0; trial < 20; ++trial) {
    std::array<double, 2> bt = {b[0] + rng.Gaussian(0, 0.5),
                                b[1] + rng.Gaussian(0, 0.5)};
    std::array<double, 3> ct = {c[0] + rng.Gaussian(0, 0.5), c[1],
                                c[2] + rng.Gaussian(0, 0.5)};
    const double* x[] = {bt.data(), ct.data()};
    ceres::GradientChecker::ProbeResults res;
    EXPECT_TRUE(checker.Probe(x, 1e-7, &res)) << res.error_log;
  }
}

// A held block's uncertainty inflates the factor's covariance:
// L L^T = I + J C J^T, and the whitened cost is L^-1 times the inner one.
TEST(Marginalization, HeldBlockWhiteningInflatesTheCovariance) {
  std::array<double, 2> a = {0.1, 0.2}, b = {1.0, -0.5};
  Eigen::Matrix2d u;
  u << 2, 0.3, 0, 1.5;
  LinearCost inner({-1, 1}, Eigen::Vector2d(1, 0), u);
  Eigen::Matrix2d c;
  c << 0.5, 0.1, 0.1, 0.2;
  const Eigen::MatrixXd w = HeldBlockWhitening(inner, {a.data(), b.data()}, 0, c);
  ASSERT_EQ(w.rows(), 2);
  const Eigen::Matrix2d expect =
      Eigen::Matrix2d::Identity() + u * c * u.transpose();
  // (L^-1)^T L^-1 = (I + J C J^T)^-1.
  EXPECT_LT(((w.transpose() * w) - expect.inverse()).norm(), 1e-12);
  std::unique_ptr<ceres::CostFunction> wc(
      NewWhitenedCost(new LinearCost({-1, 1}, Eigen::Vector2d(1, 0), u), w));
  double r[2], ri[2], j0[4], j1[4];
  double* jac[] = {j0, j1};
  const double* x[] = {a.data(), b.data()};
  ASSERT_TRUE(wc->Evaluate(x, r, jac));
  ASSERT_TRUE(inner.Evaluate(x, ri, nullptr));
  const Eigen::Vector2d rw = w * Eigen::Map<Eigen::Vector2d>(ri);
  EXPECT_NEAR(r[0], rw(0), 1e-12);
  EXPECT_NEAR(r[1], rw(1), 1e-12);
  const Eigen::Matrix2d jw = w * u;
  EXPECT_NEAR(j1[0], jw(0, 0), 1e-12);
  EXPECT_NEAR(j1[3], jw(1, 1), 1e-12);
}

}  // namespace
}  // namespace auvslam
