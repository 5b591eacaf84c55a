#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <filesystem>
#include <fstream>
#include <memory>

#include "backend/posegraph/costs.h"
#include "backend/posegraph/initialization.h"
#include "backend/posegraph/pose_graph_solver.h"
#include "datasets/random.h"

namespace auvslam {
namespace {

SE3 RandomPose(Rng* rng, int d, double scale = 5) {
  if (d == 2)
    return FromSE2(rng->Gaussian(0, scale), rng->Gaussian(0, scale),
                   rng->Uniform(-3, 3));
  Eigen::Quaterniond q(rng->Gaussian(), rng->Gaussian(), rng->Gaussian(),
                       rng->Gaussian());
  return SE3(q,
             Eigen::Vector3d(rng->Gaussian(0, scale), rng->Gaussian(0, scale),
                             rng->Gaussian(0, scale)));
}

Eigen::MatrixXd RandomInformation(Rng* rng, int n) {
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n * n; ++i) A(i / n, i % n) = rng->Gaussian();
  return A * A.transpose() +
         Eigen::MatrixXd::Identity(n, n);  // off-diagonal terms on purpose
}

bool Check(ceres::CostFunction* cost,
           std::vector<const ceres::Manifold*> manifolds,
           std::vector<std::vector<double>>& params) {
  ceres::NumericDiffOptions nd;
  ceres::GradientChecker checker(cost, &manifolds, nd);
  std::vector<double*> ptrs;
  for (auto& p : params) ptrs.push_back(p.data());
  ceres::GradientChecker::ProbeResults results;
  const bool ok = checker.Probe(ptrs.data(), 1e-6, &results);
  if (!ok) ADD_FAILURE() << results.error_log;
  delete cost;
  return ok;
}

std::vector<double> RowMajor(const Eigen::MatrixXd& R) {
  std::vector<double> v;
  for (int a = 0; a < R.rows(); ++a)
    for (int b = 0; b < R.cols(); ++b) v.push_back(R(a, b));
  return v;
}

TEST(PoseGraphCosts, AnalyticJacobiansMatchNumericDifferentiation) {
  Rng rng(1);
  RotationMatrixManifold so2(2), so3(3);
  for (int trial = 0; trial < 50; ++trial) {
    for (int d : {2, 3}) {
      const SE3 a = RandomPose(&rng, d), b = RandomPose(&rng, d),
                m = RandomPose(&rng, d, 1);
      const Eigen::MatrixXd Ra =
          d == 2 ? Eigen::MatrixXd(a.rotation().topLeftCorner<2, 2>())
                 : Eigen::MatrixXd(a.rotation());
      const Eigen::MatrixXd Rb =
          d == 2 ? Eigen::MatrixXd(b.rotation().topLeftCorner<2, 2>())
                 : Eigen::MatrixXd(b.rotation());
      const Eigen::MatrixXd Rm =
          d == 2 ? Eigen::MatrixXd(m.rotation().topLeftCorner<2, 2>())
                 : Eigen::MatrixXd(m.rotation());
      const ceres::Manifold* so =
          d == 2 ? static_cast<const ceres::Manifold*>(&so2) : &so3;
      std::vector<std::vector<double>> p1 = {RowMajor(Ra), RowMajor(Rb)};
      EXPECT_TRUE(Check(NewChordalRotationCost(d, Rm, 3.7), {so, so}, p1));
      std::vector<std::vector<double>> p2 = {
          std::vector<double>(a.translation().data(),
                              a.translation().data() + d),
          std::vector<double>(b.translation().data(),
                              b.translation().data() + d),
          RowMajor(Ra)};
      EXPECT_TRUE(
          Check(NewChordalTranslationCost(d, m.translation().head(d), 2.1),
                {nullptr, nullptr, so}, p2));
    }
    // Measurement near the relative pose, so the wrapped angle error stays
    // away from +-pi (where numeric differences jump by 2 pi).
    const SE3 a = RandomPose(&rng, 2), b = RandomPose(&rng, 2);
    const SE3 m =
        Between(a, b) * FromSE2(rng.Gaussian(0, 0.5), rng.Gaussian(0, 0.5),
                                rng.Gaussian(0, 0.3));
    std::vector<std::vector<double>> p3 = {
        {a.translation().x(), a.translation().y(), Yaw(a)},
        {b.translation().x(), b.translation().y(), Yaw(b)}};
    EXPECT_TRUE(Check(
        NewGeodesic2dCost(
            Eigen::Vector3d(m.translation().x(), m.translation().y(), Yaw(m)),
            RandomInformation(&rng, 3)),
        {nullptr, nullptr}, p3));
    std::vector<std::vector<double>> p4 = {
        p3[0], {rng.Gaussian(0, 5), rng.Gaussian(0, 5)}};
    EXPECT_TRUE(
        Check(NewLandmark2dCost(Eigen::Vector2d(rng.Gaussian(), rng.Gaussian()),
                                RandomInformation(&rng, 2)),
              {nullptr, nullptr}, p4));
    std::vector<std::vector<double>> p5 = {
        p3[0], {1.0 + rng.Gaussian(0, 0.01), rng.Gaussian()}};
    EXPECT_TRUE(Check(
        NewRange2dCost(Eigen::Vector2d(rng.Gaussian(0, 9), rng.Gaussian(0, 9)),
                       3.0, 20.0, 0.5),
        {nullptr, nullptr}, p5));
    std::vector<std::vector<double>> p6 = {p3[0]};
    EXPECT_TRUE(
        Check(NewHeadingPrior2dCost(Yaw(a) + rng.Gaussian(0, 0.5), 0.01),
              {nullptr}, p6));
  }
}

// The 3-D geodesic edge (g2o EDGE_SE3:QUAT) on the quaternion manifold, and
// the position and range-model priors: analytic Jacobians against numeric
// differentiation.
TEST(PoseGraphCosts, Geodesic3dAndPriorJacobiansMatchNumericDifferentiation) {
  Rng rng(3);
  ceres::EigenQuaternionManifold quat;
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 a = RandomPose(&rng, 3), b = RandomPose(&rng, 3);
    // A measurement near the relative pose: the error quaternion keeps
    // w > 0, away from the sign flip at w = 0.
    Eigen::Quaterniond dq(1, rng.Gaussian(0, 0.2), rng.Gaussian(0, 0.2),
                          rng.Gaussian(0, 0.2));
    dq.normalize();
    const SE3 m = Between(a, b) *
                  SE3(dq, Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(),
                                          rng.Gaussian()));
    auto vec = [](const auto& v) {
      return std::vector<double>(v.data(), v.data() + v.size());
    };
    std::vector<std::vector<double>> p = {
        vec(a.translation()), vec(a.quaternion().coeffs()),
        vec(b.translation()), vec(b.quaternion().coeffs())};
    EXPECT_TRUE(Check(NewGeodesic3dCost(m, RandomInformation(&rng, 6)),
                      {nullptr, &quat, nullptr, &quat}, p));
    std::vector<std::vector<double>> pose = {
        {rng.Gaussian(0, 5), rng.Gaussian(0, 5), rng.Uniform(-3, 3)}};
    EXPECT_TRUE(Check(NewPositionPrior2dCost(
                          Eigen::Vector2d(rng.Gaussian(0, 5), rng.Gaussian(0, 5)),
                          RandomInformation(&rng, 2)),
                      {nullptr}, pose));
    std::vector<std::vector<double>> model = {
        {1 + rng.Gaussian(0, 0.01), rng.Gaussian(0, 0.5)}};
    EXPECT_TRUE(Check(NewRangeModelPrior(0.01, 0.5), {nullptr}, model));
  }
}

// The 3-D geodesic residual is g2o's error: zero at the measured relative
// pose, and U [t(E); vec(q(E))] for E = Z^-1 X_i^-1 X_j when X_j is off by E.
TEST(PoseGraphCosts, Geodesic3dResidualIsTheG2oError) {
  Rng rng(4);
  const Eigen::Matrix<double, 6, 6> info = RandomInformation(&rng, 6);
  const Eigen::Matrix<double, 6, 6> U = info.llt().matrixU();
  const SE3 a = RandomPose(&rng, 3), z = RandomPose(&rng, 3, 1);
  const Eigen::Quaterniond qe =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Vector3d te(0.3, -0.2, 0.5);
  for (const SE3& e : {SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()),
                       SE3(qe, te)}) {
    const SE3 b = a * z * e;
    ceres::CostFunction* cost = NewGeodesic3dCost(z, info);
    const Eigen::Vector3d ta = a.translation(), tb = b.translation();
    const Eigen::Quaterniond qa = a.quaternion(), qb = b.quaternion();
    const double* params[4] = {ta.data(), qa.coeffs().data(), tb.data(),
                               qb.coeffs().data()};
    Eigen::Matrix<double, 6, 1> r;
    ASSERT_TRUE(cost->Evaluate(params, r.data(), nullptr));
    Eigen::Matrix<double, 6, 1> expected;
    expected << e.translation(), e.quaternion().vec();
    EXPECT_LT((r - U * expected).norm(), 1e-9);
    delete cost;
  }
}

TEST(PoseGraphCosts, HeadingPriorWrapsTheAngle) {
  auto* cost = NewHeadingPrior2dCost(M_PI - 0.01, 0.1);
  const double x[3] = {0, 0, -M_PI + 0.01};
  const double* p[1] = {x};
  double r;
  cost->Evaluate(p, &r, nullptr);
  EXPECT_NEAR(r, 0.02 / 0.1,
              1e-9);  // 0.02 rad across the wrap, not 2 pi - 0.02
  delete cost;
}

// The g2o pose prior: analytic Jacobians, and |r|^2 = e^T Omega e also for
// a positive semi-definite Omega (heading-only, position-only).
TEST(PoseGraphCosts, PosePriorJacobiansAndSemiDefiniteInformation) {
  Rng rng(3);
  Eigen::Matrix3d heading = Eigen::Matrix3d::Zero(), position = heading;
  heading(2, 2) = 25;
  position.topLeftCorner<2, 2>() << 4, 1, 1, 2;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d m(rng.Gaussian(0, 5), rng.Gaussian(0, 5),
                            rng.Uniform(-3, 3));
    // |theta - theta_m| < 1.5: the numeric derivative's steps then stay
    // clear of the wrap at +-pi (theta itself may pass it).
    std::vector<std::vector<double>> x = {{rng.Gaussian(0, 5),
                                           rng.Gaussian(0, 5),
                                           m(2) + rng.Uniform(-1.5, 1.5)}};
    const Eigen::Matrix3d full = RandomInformation(&rng, 3);
    for (const Eigen::Matrix3d& info : {full, heading, position}) {
      EXPECT_TRUE(Check(NewPosePrior2dCost(m, info), {nullptr}, x));
      std::unique_ptr<ceres::CostFunction> cost(NewPosePrior2dCost(m, info));
      const double* p[1] = {x[0].data()};
      Eigen::Vector3d r;
      cost->Evaluate(p, r.data(), nullptr);
      const Eigen::Vector3d e =
          PosePrior2dError(Eigen::Vector3d(x[0][0], x[0][1], x[0][2]), m);
      EXPECT_NEAR(r.squaredNorm(), e.dot(info * e),
                  1e-9 * (1 + e.dot(info * e)));
    }
  }
  // The error is in the prior's frame: 1 m along its heading is e_x = 1.
  const Eigen::Vector3d e = PosePrior2dError(
      Eigen::Vector3d(std::cos(0.5), std::sin(0.5), 0.5),
      Eigen::Vector3d(0, 0, 0.5));
  EXPECT_NEAR(e(0), 1, 1e-12);
  EXPECT_NEAR(e(1), 0, 1e-12);
}

// The g2o SE(3) prior and edge: analytic Jacobians (on the quaternion
// manifold, measurements within ~0.5 rad of the poses: numeric differences
// of the error quaternion are unreliable far from them); for the prior
// |r|^2 = e^T Omega e also for a depth-only and a roll-and-pitch-only
// Omega, and e = Z^-1 X: its z row is the depth error for Z at the origin.
TEST(PoseGraphCosts, PosePrior3dJacobiansAndSemiDefiniteInformation) {
  Rng rng(4);
  ceres::EigenQuaternionManifold quaternion;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  Mat6 depth = Mat6::Zero(), attitude = Mat6::Zero();
  depth(2, 2) = 400;
  attitude(3, 3) = attitude(4, 4) = 1e4;
  attitude(3, 4) = attitude(4, 3) = 10;
  for (int trial = 0; trial < 20; ++trial) {
    auto near = [&] {
      return SE3::FromRollPitchYaw(
          Eigen::Vector3d(rng.Gaussian(0, 0.5), rng.Gaussian(0, 0.5),
                          rng.Gaussian(0, 0.5)),
          rng.Gaussian(0, 0.2), rng.Gaussian(0, 0.2), rng.Gaussian(0, 0.2));
    };
    const SE3 x = RandomPose(&rng, 3);
    const SE3 m = x * near();
    const Eigen::Quaterniond& q = x.quaternion();
    std::vector<std::vector<double>> p = {
        {x.translation().x(), x.translation().y(), x.translation().z()},
        {q.x(), q.y(), q.z(), q.w()}};
    const Mat6 full = RandomInformation(&rng, 6);
    {
      const SE3 a = RandomPose(&rng, 3);
      const Eigen::Quaterniond& qa = a.quaternion();
      std::vector<std::vector<double>> pe = {
          {a.translation().x(), a.translation().y(), a.translation().z()},
          {qa.x(), qa.y(), qa.z(), qa.w()}, p[0], p[1]};
      EXPECT_TRUE(Check(NewGeodesic3dCost(Between(a, x) * near(), full),
                        {nullptr, &quaternion, nullptr, &quaternion}, pe));
    }
    for (const Mat6& info : {full, depth, attitude}) {
      EXPECT_TRUE(Check(NewPosePrior3dCost(m, info), {nullptr, &quaternion}, p));
      std::unique_ptr<ceres::CostFunction> cost(NewPosePrior3dCost(m, info));
      const double* blocks[2] = {p[0].data(), p[1].data()};
      Eigen::Matrix<double, 6, 1> r;
      cost->Evaluate(blocks, r.data(), nullptr);
      const Eigen::Matrix<double, 6, 1> e = PosePrior3dError(x, m);
      EXPECT_NEAR(r.squaredNorm(), e.dot(info * e),
                  1e-9 * (1 + e.dot(info * e)));
    }
  }
  const SE3 z(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 80));
  const SE3 x = SE3::FromRollPitchYaw(Eigen::Vector3d(3, -4, 80.5), 0.1, -0.05,
                                      2.0);
  EXPECT_NEAR(PosePrior3dError(x, z)(2), 0.5, 1e-12);
}

TEST(PoseGraphCosts, ManifoldPlusMinusRoundTrip) {
  Rng rng(2);
  RotationMatrixManifold so3(3);
  for (int k = 0; k < 100; ++k) {
    const std::vector<double> x = RowMajor(RandomPose(&rng, 3).rotation());
    const double delta[3] = {rng.Gaussian(0, 0.3), rng.Gaussian(0, 0.3),
                             rng.Gaussian(0, 0.3)};
    double y[9], back[3];
    so3.Plus(x.data(), delta, y);
    so3.Minus(y, x.data(), back);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], delta[i], 1e-10);
  }
}

TEST(PoseGraphCosts, UpperCholeskyGivesTheG2oChi2WithCorrelatedInformation) {
  // r^T r of the whitened residual must equal e^T Omega e for a full Omega
  // (the lower factor would not, see issue note on Ceres' example).
  Rng rng(3);
  for (int k = 0; k < 50; ++k) {
    const SE3 a = RandomPose(&rng, 2), b = RandomPose(&rng, 2),
              m = RandomPose(&rng, 2, 1);
    const Eigen::Matrix3d info = RandomInformation(&rng, 3);
    const Eigen::Vector3d pa(a.translation().x(), a.translation().y(), Yaw(a)),
        pb(b.translation().x(), b.translation().y(), Yaw(b));
    const Eigen::Vector3d mm(m.translation().x(), m.translation().y(), Yaw(m));
    std::unique_ptr<ceres::CostFunction> c(NewGeodesic2dCost(mm, info));
    const double* params[2] = {pa.data(), pb.data()};
    Eigen::Vector3d r;
    c->Evaluate(params, r.data(), nullptr);
    const Eigen::Vector3d e = Geodesic2dError(pa, pb, mm);
    EXPECT_NEAR(r.squaredNorm(), e.dot(info * e), 1e-8 * (1 + e.dot(info * e)));
  }
}

PoseGraph SyntheticGraph(int d, int n, double noise, uint64_t seed,
                         PoseGraph* truth) {
  Rng rng(seed);
  PoseGraph g;
  g.dimension = d;
  g.poses.push_back(SE3());
  for (int k = 1; k < n; ++k)
    g.poses.push_back(g.poses.back() * RandomPose(&rng, d, 1.0));
  *truth = g;
  const int dof = d == 2 ? 3 : 6;
  auto add = [&](int i, int j) {
    PoseGraphEdge e;
    e.i = i;
    e.j = j;
    SE3 m = Between(truth->poses[i], truth->poses[j]);
    if (noise > 0) {
      if (d == 2)
        m = m * FromSE2(rng.Gaussian(0, noise), rng.Gaussian(0, noise),
                        rng.Gaussian(0, noise / 5));
      else {
        SE3::Tangent xi;
        for (int q = 0; q < 6; ++q)
          xi(q) = rng.Gaussian(0, q < 3 ? noise : noise / 5);
        m = m * SE3::Exp(xi);
      }
    }
    e.measurement = m;
    e.information = Eigen::MatrixXd::Identity(dof, dof) * 100;
    g.edges.push_back(e);
  };
  for (int k = 1; k < n; ++k) add(k - 1, k);
  for (int k = 5; k < n; k += 3)
    add(static_cast<int>(rng.UniformInt(k - 2)), k);
  g.has_vertex.assign(n, true);
  return g;
}

TEST(ChordalInitialization, RecoversANoiselessGraphExactly) {
  for (int d : {2, 3}) {
    PoseGraph truth;
    PoseGraph g = SyntheticGraph(d, 60, 0.0, 4 + d, &truth);
    for (auto& p : g.poses) p = SE3();  // forget the guess
    ASSERT_TRUE(ChordalInitialize(&g).ok());
    for (int k = 0; k < g.num_poses(); ++k) {
      EXPECT_LT(
          (g.poses[k].translation() - truth.poses[k].translation()).norm(),
          1e-8)
          << d << "D pose " << k;
      EXPECT_LT(
          LogSO3(g.poses[k].rotation().transpose() * truth.poses[k].rotation())
              .norm(),
          1e-8);
    }
    EXPECT_NEAR(SESyncObjective(g), 0.0, 1e-12);
  }
}

TEST(PoseGraphSolver, ReachesAtLeastTheTruthsCostFromChordalInit) {
  for (int d : {2, 3}) {
    for (const char* cost : {"geodesic", "chordal"}) {
      PoseGraph truth;
      PoseGraph g = SyntheticGraph(d, 80, 0.05, 10 + d, &truth);
      truth.edges = g.edges;
      PoseGraphSolver::Options o;
      o.init = "chordal";
      o.cost = cost;
      PoseGraphSolver::Summary sum;
      ASSERT_TRUE(PoseGraphSolver(o).Solve(&g, &sum).ok());
      EXPECT_EQ(sum.termination, "CONVERGENCE") << sum.message;
      const double truth_cost = std::string(cost) == "chordal"
                                    ? SESyncObjective(truth)
                                    : GeodesicChi2(truth);
      EXPECT_LE(sum.final_cost, truth_cost * (1 + 1e-9)) << d << "D " << cost;
      EXPECT_LT(sum.final_cost, sum.initial_cost + 1e-9);
    }
  }
}

// The chordal cost's Newton solver (chordal_solver newton, the default)
// reaches the optimum Ceres' Levenberg-Marquardt reaches with tight
// tolerances, to 1e-9 relative, in fewer iterations, converging
// quadratically (its Hessian has the rotations' second-order term,
// Gauss-Newton's does not), and the result is certified; also with loop closures stated from the later pose (i > j,
// the Hessian's blocks above the diagonal).
TEST(PoseGraphSolver, ChordalNewtonReachesTheLevenbergMarquardtOptimum) {
  for (int d : {2, 3}) {
    for (bool reversed : {false, true}) {
      PoseGraph truth;
      PoseGraph g = SyntheticGraph(d, 80, 0.2, 30 + d, &truth);
      if (reversed)
        for (PoseGraphEdge& e : g.edges)
          if (!e.is_odometry()) {
            std::swap(e.i, e.j);
            e.measurement = e.measurement.inverse();
          }
      PoseGraphSolver::Options o;
      o.init = "chordal";
      o.cost = "chordal";
      o.chordal_solver = "lm";
      o.function_tolerance = 1e-15;
      o.max_iterations = 2000;
      PoseGraph lm = g, newton = g;
      PoseGraphSolver::Summary lm_sum, newton_sum;
      ASSERT_TRUE(PoseGraphSolver(o).Solve(&lm, &lm_sum).ok());
      EXPECT_EQ(lm_sum.solver, "ceres-lm");
      o = PoseGraphSolver::Options();
      o.init = "chordal";
      o.cost = "chordal";
      ASSERT_TRUE(PoseGraphSolver(o).Solve(&newton, &newton_sum).ok());
      EXPECT_EQ(newton_sum.solver, "newton");
      // Quadratic convergence: six more digits of the cost take at most two
      // more iterations (Gauss-Newton's linear rate takes many more).
      PoseGraph tight = g;
      PoseGraphSolver::Summary tight_sum;
      o.function_tolerance = 1e-15;
      ASSERT_TRUE(PoseGraphSolver(o).Solve(&tight, &tight_sum).ok());
      EXPECT_EQ(tight_sum.termination, "CONVERGENCE") << tight_sum.message;
      EXPECT_LE(tight_sum.iterations, newton_sum.iterations + 2)
          << d << "D reversed " << reversed;
      EXPECT_EQ(newton_sum.termination, "CONVERGENCE") << newton_sum.message;
      EXPECT_NEAR(newton_sum.sesync_cost, lm_sum.sesync_cost,
                  1e-9 * lm_sum.sesync_cost)
          << d << "D reversed " << reversed;
      EXPECT_LT(newton_sum.sesync_cost, 0.99 * newton_sum.initial_cost);
      EXPECT_LT(newton_sum.iterations, lm_sum.iterations)
          << d << "D reversed " << reversed;
      for (int k = 0; k < g.num_poses(); ++k)
        EXPECT_LT((newton.poses[k].translation() - lm.poses[k].translation())
                      .norm(),
                  1e-5)
            << d << "D pose " << k;
      OptimalityCertificate c;
      ASSERT_TRUE(CertifyGlobalOptimum(newton, {}, &c).ok());
      EXPECT_TRUE(c.certified) << d << "D bound " << c.suboptimality_bound;
    }
  }
}

// Rosen et al. 2019's certificate: the data matrix gives the SE-Sync
// objective exactly; a chordal optimum (a noisy graph solved from the
// chordal start) is certified; the same graph moved off the optimum is
// not, and its bound covers its true suboptimality (f(X) - f*, with f*
// the certified optimum's cost).
TEST(OptimalityCertificate, CertifiesTheOptimumAndBoundsAPerturbedEstimate) {
  for (int d : {2, 3}) {
    PoseGraph truth;
    PoseGraph g = SyntheticGraph(d, 80, 0.05, 20 + d, &truth);
    PoseGraphSolver::Options o;
    o.init = "chordal";
    o.cost = "chordal";
    PoseGraphSolver::Summary sum;
    ASSERT_TRUE(PoseGraphSolver(o).Solve(&g, &sum).ok());
    OptimalityCertificate c;
    ASSERT_TRUE(CertifyGlobalOptimum(g, {}, &c).ok());
    EXPECT_NEAR(c.objective, SESyncObjective(g), 1e-9 * SESyncObjective(g));
    EXPECT_TRUE(c.certified) << d << "D bound " << c.suboptimality_bound;
    EXPECT_LT(c.suboptimality_bound, 1e-4 * c.objective);
    EXPECT_GE(c.suboptimality_bound, 0);
    const double optimum = c.objective;
    // Off the optimum: rotate the second half of the poses about pose 40.
    PoseGraph off = g;
    const SE3 turn = off.poses[40] * FromSE2(0, 0, 0.6) * off.poses[40].inverse();
    for (int k = 40; k < off.num_poses(); ++k) off.poses[k] = turn * off.poses[k];
    ASSERT_TRUE(CertifyGlobalOptimum(off, {}, &c).ok());
    EXPECT_FALSE(c.certified) << d << "D";
    EXPECT_GT(c.objective, 1.5 * optimum);
    EXPECT_GE(c.suboptimality_bound, c.objective - optimum) << d << "D";
    EXPECT_TRUE(std::isfinite(c.suboptimality_bound));
  }
  // Priors are not part of the SE-Sync objective: refused.
  PoseGraph truth;
  PoseGraph g = SyntheticGraph(2, 10, 0.0, 3, &truth);
  PoseGraphPrior p;
  p.i = 1;
  p.information = Eigen::Matrix3d::Identity();
  g.priors.push_back(p);
  OptimalityCertificate c;
  EXPECT_FALSE(CertifyGlobalOptimum(g, {}, &c).ok());
}

// Incremental smoothing (SolveIncremental): without a window it is full
// incremental smoothing, whose last solve is the batch optimum; with a
// window of K poses each solve's size is bounded by the window whatever the
// graph's length, and every loop closure that reaches a marginalised pose
// is used (or, on request, dropped).
TEST(PoseGraphSolver, IncrementalWindowIsBoundedAndFullEndsAtTheBatchOptimum) {
  PoseGraph truth;
  const PoseGraph g = SyntheticGraph(2, 150, 0.05, 21, &truth);
  PoseGraphSolver::Options o;
  PoseGraph batch = g;
  PoseGraphSolver::Summary bs;
  ASSERT_TRUE(PoseGraphSolver(o).Solve(&batch, &bs).ok());
  IncrementalOptions full;
  full.every = 5;
  IncrementalResult rf;
  ASSERT_TRUE(SolveIncremental(g, o, full, &rf).ok());
  EXPECT_EQ(rf.solves, 30);
  EXPECT_EQ(rf.max_parameter_blocks, 150);
  EXPECT_EQ(rf.late_edges + rf.dropped_edges, 0);
  // The same optimum (to the solver's stopping rule, relative cost change
  // 1e-9).
  PoseGraph fs = g;
  fs.poses = rf.smoothed;
  EXPECT_NEAR(GeodesicChi2(fs), GeodesicChi2(batch),
              1e-6 * GeodesicChi2(batch));
  for (int k = 0; k < g.num_poses(); ++k)
    EXPECT_LT((rf.smoothed[k].translation() - batch.poses[k].translation())
                  .norm(),
              1e-3)
        << k;
  // The causal estimate of the last pose is its final one; earlier poses'
  // differ (they were estimated before the later loop closures).
  EXPECT_LT((rf.causal.back().translation() - rf.smoothed.back().translation())
                .norm(),
            1e-12);
  EXPECT_GT((rf.causal[60].translation() - rf.smoothed[60].translation())
                .norm(),
            1e-6);
  const int window = 20, every = 5;
  for (int n : {150, 450}) {
    PoseGraph t;
    const PoseGraph h = SyntheticGraph(2, n, 0.05, 22, &t);
    int loops = 0, far = 0;
    for (const PoseGraphEdge& e : h.edges) {
      if (e.is_odometry()) continue;
      ++loops;
      far += e.j - e.i >= window + every ? 1 : 0;
    }
    IncrementalOptions io;
    io.window_poses = window;
    io.every = every;
    IncrementalResult r;
    ASSERT_TRUE(SolveIncremental(h, o, io, &r).ok());
    // The window's poses, node 0 and the poses held for the loop closures
    // arriving over one window (one per 3 poses).
    EXPECT_LE(r.max_parameter_blocks, window + every + (window + every) / 3 + 2)
        << n;
    EXPECT_GE(r.late_edges, far) << n;
    EXPECT_LE(r.late_edges, loops) << n;
    EXPECT_EQ(r.dropped_edges, 0) << n;
    PoseGraph sm = h, odo = h;
    sm.poses = r.smoothed;
    for (int k = 1; k < n; ++k)
      odo.poses[k] = odo.poses[k - 1] * h.edges[k - 1].measurement;
    EXPECT_LT(GeodesicChi2(sm), 0.5 * GeodesicChi2(odo)) << n;
    io.late_edges = "drop";
    IncrementalResult d;
    ASSERT_TRUE(SolveIncremental(h, o, io, &d).ok());
    EXPECT_EQ(d.late_edges, 0);
    EXPECT_EQ(d.dropped_edges, r.late_edges);
  }
  IncrementalOptions bad;
  bad.window_poses = -1;
  IncrementalResult r;
  EXPECT_FALSE(SolveIncremental(g, o, bad, &r).ok());
  PoseGraph g3 = SyntheticGraph(3, 20, 0.05, 23, &truth);
  EXPECT_FALSE(SolveIncremental(g3, o, IncrementalOptions(), &r).ok());
}

TEST(PoseGraphSolver, RefusesOptionsThatFailTheirChecksNamingTheKey) {
  PoseGraph truth;
  PoseGraph g = SyntheticGraph(2, 10, 0.0, 30, &truth);
  PoseGraphSolver::Options o;
  o.robust = "tukey";
  PoseGraphSolver::Summary sum;
  Status s = PoseGraphSolver(o).Solve(&g, &sum);
  EXPECT_EQ(s.message(), "robust: expected none, huber, cauchy or dcs");
  o.robust = "dcs";
  o.max_iterations = 0;
  s = PoseGraphSolver(o).Solve(&g, &sum);
  EXPECT_EQ(s.message(), "max_iterations: must be >= 1");
  o.max_iterations = 10;
  EXPECT_TRUE(PoseGraphSolver(o).Solve(&g, &sum).ok());
  o.chordal_solver = "gauss-newton";
  s = PoseGraphSolver(o).Solve(&g, &sum);
  EXPECT_EQ(s.message(), "chordal_solver: expected newton or lm");
}

TEST(PoseGraphIo, G2oRoundTripAndEdgesOnlyFiles) {
  PoseGraph truth;
  PoseGraph g = SyntheticGraph(3, 20, 0.01, 20, &truth);
  const std::string path =
      std::filesystem::temp_directory_path() /
      ("auvslam_pg_" + std::to_string(::getpid()) + ".g2o");
  std::ofstream(path) << PoseGraphToG2o(g);
  PoseGraph back;
  ASSERT_TRUE(ReadPoseGraph(path, &back).ok());
  ASSERT_EQ(back.num_poses(), 20);
  ASSERT_EQ(back.edges.size(), g.edges.size());
  EXPECT_NEAR(GeodesicChi2(back), GeodesicChi2(g),
              1e-9 * (1 + GeodesicChi2(g)));
  // Edges only: odometry-chained guess.
  std::string text = PoseGraphToG2o(g), edges;
  std::istringstream ss(text);
  std::string line;
  while (std::getline(ss, line))
    if (line.rfind("EDGE", 0) == 0) edges += line + "\n";
  std::ofstream(path) << edges;
  ASSERT_TRUE(ReadPoseGraph(path, &back).ok());
  EXPECT_EQ(back.num_poses(), 20);
  // A bad line names its field.
  std::ofstream(path) << "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 x 1 0 0 1 0 1\n";
  const Status s = ReadPoseGraph(path, &back);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(":2: field 'dtheta'"), std::string::npos)
      << s.message();
  std::filesystem::remove(path);
}

// Priors are in the frame of pose 0 as given: the solve keeps pose 0 there
// whatever the initialisation, and a position prior pulls a pose to the
// information-weighted mean of it and the odometry.
TEST(PoseGraphSolver, PriorsKeepPoseZeroAndWeighTheirInformation) {
  PoseGraph g;
  g.poses = {FromSE2(10, 5, 0.3), FromSE2(0, 0, 0)};
  g.has_vertex = {true, true};
  PoseGraphEdge odo;
  odo.i = 0;
  odo.j = 1;
  odo.measurement = FromSE2(1, 0, 0.1);
  odo.information = 4 * Eigen::Matrix3d::Identity();
  g.edges.push_back(odo);
  const Eigen::Vector2d dr = Eigen::Vector2d(10, 5) +
                             Eigen::Rotation2Dd(0.3) * Eigen::Vector2d(1, 0);
  PoseGraphPrior fix;
  fix.i = 1;
  fix.measurement = FromSE2(dr.x(), dr.y() + 3, 0);
  fix.information = Eigen::Matrix3d::Zero();
  fix.information.topLeftCorner<2, 2>() = 12 * Eigen::Matrix2d::Identity();
  g.priors.push_back(fix);
  for (const char* init : {"odometry", "chordal", "input"}) {
    PoseGraph h = g;
    PoseGraphSolver::Options o;
    o.init = init;
    PoseGraphSolver::Summary sum;
    ASSERT_TRUE(PoseGraphSolver(o).Solve(&h, &sum).ok()) << init;
    EXPECT_NEAR(h.poses[0].translation().x(), 10, 1e-9) << init;
    EXPECT_NEAR(Yaw(h.poses[0]), 0.3, 1e-9) << init;
    EXPECT_NEAR(h.poses[1].translation().x(), dr.x(), 1e-6) << init;
    EXPECT_NEAR(h.poses[1].translation().y(), dr.y() + 3 * 12.0 / 16, 1e-6)
        << init;
    EXPECT_NEAR(Yaw(h.poses[1]), 0.4, 1e-6) << init;
    // chi^2 of the optimum: odometry 4 x 2.25^2, prior 12 x 0.75^2.
    EXPECT_NEAR(sum.final_cost, 4 * 2.25 * 2.25 + 12 * 0.75 * 0.75, 1e-6);
  }
  PoseGraphSolver::Options chordal;
  chordal.cost = "chordal";
  PoseGraphSolver::Summary sum;
  const Status s = PoseGraphSolver(chordal).Solve(&g, &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("EDGE_PRIOR_SE2"), std::string::npos);
}

// EDGE_PRIOR_SE2 written and read back (with FIX 0 for g2o); a prior whose
// information is indefinite or zero, or on a vertex no line defines, is
// refused naming the line and field.
TEST(PoseGraphIo, PriorsRoundTripAndBadPriorsAreRefused) {
  PoseGraph truth;
  PoseGraph g = SyntheticGraph(2, 10, 0.01, 5, &truth);
  PoseGraphPrior heading;
  heading.i = 4;
  heading.measurement = FromSE2(0, 0, 0.7);
  heading.information = Eigen::Matrix3d::Zero();
  heading.information(2, 2) = 100;
  g.priors.push_back(heading);
  const std::string path =
      std::filesystem::temp_directory_path() /
      ("auvslam_pgp_" + std::to_string(::getpid()) + ".g2o");
  const std::string text = PoseGraphToG2o(g);
  EXPECT_NE(text.find("\nEDGE_PRIOR_SE2 4 0 0 "), std::string::npos) << text;
  EXPECT_NE(text.find(" 0 0 0 0 0 100\nFIX 0\n"), std::string::npos) << text;
  std::ofstream(path) << text;
  PoseGraph back;
  ASSERT_TRUE(ReadPoseGraph(path, &back).ok());
  ASSERT_EQ(back.priors.size(), 1u);
  EXPECT_NEAR(GeodesicChi2(back), GeodesicChi2(g), 1e-9 * GeodesicChi2(g));
  g.priors.clear();
  EXPECT_GT(GeodesicChi2(back) - GeodesicChi2(g), 1e-3);  // the prior counts
  const std::string v = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n";
  for (const auto& [line, what] :
       std::vector<std::pair<std::string, std::string>>{
           {"EDGE_PRIOR_SE2 1 0 0 0 1 0 0 -1 0 1", "positive semi-definite"},
           {"EDGE_PRIOR_SE2 1 0 0 0 0 0 0 0 0 0", "not zero"},
           {"EDGE_PRIOR_SE2 7 0 0 0 1 0 0 1 0 1", "prior on vertex 7"}}) {
    std::ofstream(path) << v << line << "\n";
    const Status s = ReadPoseGraph(path, &back);
    ASSERT_FALSE(s.ok()) << line;
    EXPECT_NE(s.message().find(":3: field '"), std::string::npos)
        << s.message();
    EXPECT_NE(s.message().find(what), std::string::npos) << s.message();
  }
  std::filesystem::remove(path);
}

// 3D priors: written as EDGE_SE3_PRIOR with PARAMS_SE3OFFSET 0 (the
// identity) and read back with the same chi^2; a depth prior pulls z to the
// information-weighted mean of it and the odometry; an offset that is not
// the identity, or none, is refused naming the line and field.
TEST(PoseGraphIo, Priors3dRoundTripSolveAndBadOffsetsAreRefused) {
  PoseGraph truth;
  PoseGraph g = SyntheticGraph(3, 10, 0.01, 6, &truth);
  PoseGraphPrior depth;
  depth.i = 5;
  depth.measurement =
      SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 2));
  depth.information = Eigen::MatrixXd::Zero(6, 6);
  depth.information(2, 2) = 100;
  g.priors.push_back(depth);
  const std::string path =
      std::filesystem::temp_directory_path() /
      ("auvslam_pgp3_" + std::to_string(::getpid()) + ".g2o");
  const std::string text = PoseGraphToG2o(g);
  EXPECT_EQ(text.rfind("PARAMS_SE3OFFSET 0 0 0 0 0 0 0 1\n", 0), 0u) << text;
  EXPECT_NE(text.find("\nEDGE_SE3_PRIOR 5 0 0 0 2 0 0 0 1 "), std::string::npos)
      << text;
  std::ofstream(path) << text;
  PoseGraph back;
  ASSERT_TRUE(ReadPoseGraph(path, &back).ok());
  ASSERT_EQ(back.priors.size(), 1u);
  EXPECT_NEAR(GeodesicChi2(back), GeodesicChi2(g), 1e-9 * GeodesicChi2(g));
  PoseGraph no_prior = g;
  no_prior.priors.clear();
  EXPECT_GT(GeodesicChi2(g) - GeodesicChi2(no_prior), 1e-3);

  // Two poses, odometry 1 m along x (z information 4), a depth prior of
  // 3 m on pose 1 (information 12): z_1 = (4 x 0 + 12 x 3) / 16.
  PoseGraph two;
  two.dimension = 3;
  two.poses = {SE3(), SE3()};
  two.has_vertex = {true, true};
  PoseGraphEdge odo;
  odo.i = 0;
  odo.j = 1;
  odo.measurement = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0));
  odo.information = 4 * Eigen::MatrixXd::Identity(6, 6);
  two.edges.push_back(odo);
  depth.i = 1;
  depth.measurement =
      SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 3));
  depth.information(2, 2) = 12;
  two.priors = {depth};
  PoseGraphSolver::Options o;
  PoseGraphSolver::Summary sum;
  ASSERT_TRUE(PoseGraphSolver(o).Solve(&two, &sum).ok());
  EXPECT_NEAR(two.poses[1].translation().z(), 3 * 12.0 / 16, 1e-6);
  EXPECT_NEAR(two.poses[1].translation().x(), 1, 1e-6);
  EXPECT_NEAR(sum.final_cost, 4 * 2.25 * 2.25 + 12 * 0.75 * 0.75, 1e-6);

  const std::string v =
      "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n";
  std::string info;
  for (int k = 0; k < 21; ++k) info += k == 0 ? " 1" : " 0";
  for (const auto& [lines, what] :
       std::vector<std::pair<std::string, std::string>>{
           {"PARAMS_SE3OFFSET 0 0 0 0 0 0 0 1\nEDGE_SE3_PRIOR 1 1 0 0 0 0 0 0 1" +
                info,
            "no PARAMS_SE3OFFSET 1"},
           {"PARAMS_SE3OFFSET 0 0 0 0.5 0 0 0 1\nEDGE_SE3_PRIOR 1 0 0 0 0 0 0 "
            "0 1" + info,
            "identity offset"}}) {
    std::ofstream(path) << v << lines << "\n";
    const Status s = ReadPoseGraph(path, &back);
    ASSERT_FALSE(s.ok()) << lines;
    EXPECT_NE(s.message().find(":4: field 'param'"), std::string::npos)
        << s.message();
    EXPECT_NE(s.message().find(what), std::string::npos) << s.message();
  }
  std::filesystem::remove(path);
}

// Vertex ids: a gap (with VERTEX lines present), a repeated or
// non-integer id and a non-finite number are refused with file:line; with
// allow_gaps the gap is chained from the odometry.
TEST(PoseGraphIo, GapsDuplicatesAndNonFiniteValuesAreRefused) {
  const std::string path =
      std::filesystem::temp_directory_path() /
      ("auvslam_pgs_" + std::to_string(::getpid()) + ".g2o");
  const std::string edges =
      "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n";
  PoseGraph g;
  std::ofstream(path) << "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 2 2 0 0\n" << edges;
  Status s = ReadPoseGraph(path, &g);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("vertex 1 has no VERTEX line"), std::string::npos)
      << s.message();
  ASSERT_TRUE(ReadPoseGraph(path, &g, /*allow_gaps=*/true).ok());
  EXPECT_NEAR(g.poses[1].translation().x(), 1.0, 1e-12);
  const std::pair<const char*, const char*> bad[] = {
      {"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 1 1 0 0\n",
       ":3: field 'id': vertex 1 defined twice (first on line 2)"},
      {"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1.5 1 0 0\n",
       ":2: field 'id': not a vertex id"},
      {"VERTEX_SE2 -1 0 0 0\n", ":1: field 'id': not a vertex id"},
      {"VERTEX_SE2 0 0 inf 0\n", ":1: field 'y': not a finite number"},
      {"VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 0 nan 0 0 1 0 1\n",
       ":2: field 'i11': not a finite number"}};
  for (const auto& [text, what] : bad) {
    std::ofstream(path) << text;
    s = ReadPoseGraph(path, &g, /*allow_gaps=*/true);
    ASSERT_FALSE(s.ok()) << text;
    EXPECT_NE(s.message().find(what), std::string::npos) << s.message();
  }
  std::filesystem::remove(path);
}

// An information matrix that is not positive definite: refused by default
// (file:line), kept as read for SE-Sync's weights, or repaired to the
// nearest positive-definite matrix: the eigenvectors kept, the negative
// eigenvalue raised to 1e-6 x the largest, a positive-definite edge
// untouched.
TEST(PoseGraphIo, IndefiniteInformationRefusedKeptOrRepaired) {
  const std::string path =
      std::filesystem::temp_directory_path() /
      ("auvslam_pgi_" + std::to_string(::getpid()) + ".g2o");
  std::ofstream(path) << "EDGE_SE2 0 1 1 0 0 1 0 2 1 0 1\n"
                         "EDGE_SE2 1 2 1 0 0 2 0 0 2 0 2\n";
  PoseGraph g;
  PoseGraphReadOptions o;
  Status s = ReadPoseGraph(path, o, &g, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(":1: field 'information': not positive definite"),
            std::string::npos)
      << s.message();
  o.indefinite = "weights";
  ASSERT_TRUE(ReadPoseGraph(path, o, &g, nullptr).ok());
  EXPECT_DOUBLE_EQ(g.edges[0].information(0, 2), 2.0);
  o.indefinite = "repair";
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadPoseGraph(path, o, &g, &notes).ok());
  ASSERT_EQ(notes.size(), 1u);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(
      g.edges[0].information);
  EXPECT_NEAR(es.eigenvalues()(0), 3e-6, 1e-12);  // was -1
  EXPECT_NEAR(es.eigenvalues()(1), 1, 1e-12);
  EXPECT_NEAR(es.eigenvalues()(2), 3, 1e-12);
  // The -1 eigenvector (1, 0, -1) / sqrt(2) now carries 3e-6.
  const Eigen::Vector3d v(1 / std::sqrt(2.0), 0, -1 / std::sqrt(2.0));
  EXPECT_NEAR(v.dot(g.edges[0].information * v), 3e-6, 1e-12);
  EXPECT_EQ(g.edges[1].information,
            Eigen::MatrixXd(Eigen::Vector3d(2, 2, 2).asDiagonal()));
  std::filesystem::remove(path);
}

TEST(DcsLoss, MatchesTheDcsScalingFactor) {
  // DCS weight s^2 = min(1, 2 phi / (phi + chi2))^2 ... the kernel's
  // derivative rho'(chi2) = 4 phi^2 / (phi + chi2)^2 = (2 phi / (phi +
  // chi2))^2.
  DcsLoss l(1.0);
  for (double chi2 : {0.2, 1.0, 3.0, 50.0}) {
    double rho[3];
    l.Evaluate(chi2, rho);
    const double s = std::min(1.0, 2.0 / (1.0 + chi2));
    EXPECT_NEAR(rho[1], s * s, 1e-12);
  }
}

}  // namespace
}  // namespace auvslam
