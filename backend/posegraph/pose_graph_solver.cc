#include "backend/posegraph/pose_graph_solver.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "backend/posegraph/chordal_newton.h"
#include "backend/posegraph/costs.h"
#include "backend/posegraph/initialization.h"
#include "backend/posegraph/marginals.h"

namespace auvslam {

// ------------------------------------------------------------ objectives

void EdgeWeights(const PoseGraphEdge& e, int d, double* kappa, double* tau) {
  const Eigen::MatrixXd& I = e.information;
  if (d == 2) {
    *tau = 2.0 / I.topLeftCorner<2, 2>().inverse().trace();
    *kappa = I(2, 2);
  } else {
    *tau = 3.0 / I.topLeftCorner<3, 3>().inverse().trace();
    *kappa = 3.0 / (2.0 * I.bottomRightCorner<3, 3>().inverse().trace());
  }
}

double SESyncObjective(const PoseGraph& g) {
  const int d = g.dimension;
  double f = 0;
  for (const auto& e : g.edges) {
    double kappa, tau;
    EdgeWeights(e, d, &kappa, &tau);
    const Eigen::MatrixXd Ri = RotationOf(g.poses[e.i], d),
                          Rj = RotationOf(g.poses[e.j], d);
    const Eigen::MatrixXd Rm = RotationOf(e.measurement, d);
    const Eigen::VectorXd ti = TranslationOf(g.poses[e.i], d),
                          tj = TranslationOf(g.poses[e.j], d);
    f += kappa * (Rj - Ri * Rm).squaredNorm() +
         tau * (tj - ti - Ri * TranslationOf(e.measurement, d)).squaredNorm();
  }
  return f;
}

double GeodesicChi2(const PoseGraph& g) {
  double chi2 = 0;
  for (const auto& e : g.edges) {
    if (g.dimension == 2) {
      const SE3 &a = g.poses[e.i], &b = g.poses[e.j];
      const Eigen::Vector3d err = Geodesic2dError(
          Eigen::Vector3d(a.translation().x(), a.translation().y(), Yaw(a)),
          Eigen::Vector3d(b.translation().x(), b.translation().y(), Yaw(b)),
          Eigen::Vector3d(e.measurement.translation().x(),
                          e.measurement.translation().y(), Yaw(e.measurement)));
      chi2 += err.dot(e.information * err);
    } else {
      const Eigen::Matrix<double, 6, 1> err =
          Geodesic3dError(g.poses[e.i], g.poses[e.j], e.measurement);
      chi2 += err.dot(e.information * err);
    }
  }
  for (const auto& p : g.priors) {
    const SE3& x = g.poses[p.i];
    if (g.dimension == 3) {
      const Eigen::Matrix<double, 6, 1> err =
          PosePrior3dError(x, p.measurement);
      chi2 += err.dot(p.information * err);
      continue;
    }
    const Eigen::Vector3d err = PosePrior2dError(
        Eigen::Vector3d(x.translation().x(), x.translation().y(), Yaw(x)),
        Eigen::Vector3d(p.measurement.translation().x(),
                        p.measurement.translation().y(), Yaw(p.measurement)));
    chi2 += err.dot(p.information * err);
  }
  return chi2;
}

const std::vector<std::string>& RobustKernelNames() {
  static const auto* names =
      new std::vector<std::string>{"none", "huber", "cauchy", "dcs"};
  return *names;
}

namespace {

// A binder that only runs the checks of an options' Bind (for options that
// come from the command line or from code rather than from a config file).
class OptionChecks {
 public:
  template <typename T>
  void Field(const char*, T*) {}
  void Check(bool ok, const char* key, const std::string& message) {
    if (status_.ok() && !ok)
      status_ = Status::InvalidInput(std::string(key) + ": " + message);
  }
  const Status& status() const { return status_; }

 private:
  Status status_;
};

double Objective(const PoseGraph& g, const std::string& cost) {
  return cost == "chordal" ? SESyncObjective(g) : GeodesicChi2(g);
}

// The parameter blocks of a PoseGraph's poses. Chordal: rot = row-major
// d x d rotation, trans = d-vector; geodesic 2D: trans = [x, y, yaw];
// geodesic 3D: trans = [x, y, z], rot = quaternion [x, y, z, w].
struct PoseBlocks {
  std::vector<std::vector<double>> rot, trans;

  PoseBlocks(const PoseGraph& g, bool chordal) {
    const int d = g.dimension, n = g.num_poses();
    rot.resize(n);
    trans.resize(n);
    for (int k = 0; k < n; ++k) {
      const SE3& p = g.poses[k];
      if (chordal) {
        const Eigen::MatrixXd R = RotationOf(p, d);
        rot[k].resize(d * d);
        for (int a = 0; a < d; ++a)
          for (int b = 0; b < d; ++b) rot[k][a * d + b] = R(a, b);
        trans[k] = std::vector<double>(p.translation().data(),
                                       p.translation().data() + d);
      } else if (d == 2) {
        trans[k] = {p.translation().x(), p.translation().y(), Yaw(p)};
      } else {
        trans[k] = std::vector<double>(p.translation().data(),
                                       p.translation().data() + 3);
        const Eigen::Quaterniond& q = p.quaternion();
        rot[k] = {q.x(), q.y(), q.z(), q.w()};
      }
    }
  }

  void Store(bool chordal, PoseGraph* g) {
    const int d = g->dimension;
    for (int k = 0; k < g->num_poses(); ++k) {
      if (chordal) {
        Eigen::MatrixXd R(d, d);
        for (int a = 0; a < d; ++a)
          for (int b = 0; b < d; ++b) R(a, b) = rot[k][a * d + b];
        g->poses[k] =
            FromMatrices(R, Eigen::Map<Eigen::VectorXd>(trans[k].data(), d), d);
      } else if (d == 2) {
        g->poses[k] = FromSE2(trans[k][0], trans[k][1], trans[k][2]);
      } else {
        g->poses[k] =
            SE3(Eigen::Quaterniond(rot[k][3], rot[k][0], rot[k][1], rot[k][2]),
                Eigen::Vector3d(trans[k][0], trans[k][1], trans[k][2]));
      }
    }
  }
};

// One factor per edge (chordal: a rotation and a translation factor), the
// kernel on loop closures only; then the manifolds and the gauge (pose 0
// held).
void AddEdgeFactors(const PoseGraph& g, const PoseGraphSolver::Options& o,
                    PoseBlocks* x, FactorGraph* factors) {
  const int d = g.dimension;
  const bool chordal = o.cost == "chordal";
  auto kernel = [&](const PoseGraphEdge& e, int dof) {
    return e.is_odometry() ? nullptr
                           : factors->Kernel(o.robust, o.robust_scale, dof);
  };
  for (const auto& e : g.edges) {
    double *ti = x->trans[e.i].data(), *tj = x->trans[e.j].data();
    double *ri = x->rot[e.i].data(), *rj = x->rot[e.j].data();
    if (chordal) {
      double kappa, tau;
      EdgeWeights(e, d, &kappa, &tau);
      factors->Add(
          NewChordalRotationCost(d, RotationOf(e.measurement, d), kappa),
          kernel(e, d * d), {ri, rj});
      factors->Add(
          NewChordalTranslationCost(d, TranslationOf(e.measurement, d), tau),
          kernel(e, d), {ti, tj, ri});
    } else if (d == 2) {
      const Eigen::Vector3d m(e.measurement.translation().x(),
                              e.measurement.translation().y(),
                              Yaw(e.measurement));
      factors->Add(NewGeodesic2dCost(m, e.information), kernel(e, 3), {ti, tj});
    } else {
      factors->Add(NewGeodesic3dCost(e.measurement, e.information),
                   kernel(e, 6), {ti, ri, tj, rj});
    }
  }
  for (const auto& p : g.priors) {  // never robustified (they are not loops)
    if (d == 3) {
      factors->Add(NewPosePrior3dCost(p.measurement, p.information), nullptr,
                   {x->trans[p.i].data(), x->rot[p.i].data()});
      continue;
    }
    factors->Add(
        NewPosePrior2dCost(Eigen::Vector3d(p.measurement.translation().x(),
                                           p.measurement.translation().y(),
                                           Yaw(p.measurement)),
                           p.information),
        nullptr, {x->trans[p.i].data()});
  }
}

void SetManifoldsAndGauge(int d, bool chordal, PoseBlocks* x,
                          FactorGraph* factors) {
  ceres::Manifold* rotation =
      chordal ? factors->Own(std::make_unique<RotationMatrixManifold>(d))
      : d == 3
          ? factors->Own(std::make_unique<ceres::EigenQuaternionManifold>())
          : nullptr;
  for (size_t k = 0; k < x->trans.size(); ++k)
    if (rotation && factors->HasBlock(x->trans[k].data()))
      factors->SetManifold(x->rot[k].data(), rotation);
  if (factors->HasBlock(x->trans[0].data())) {
    factors->SetConstant(x->trans[0].data());
    if (!x->rot[0].empty() && factors->HasBlock(x->rot[0].data()))
      factors->SetConstant(x->rot[0].data());
  }
}

void DescribeGraph(const PoseGraph& g, const PoseGraphSolver::Options& o,
                   PoseGraphSolver::Summary* sum) {
  sum->poses = g.num_poses();
  sum->edges = static_cast<int>(g.edges.size());
  sum->dimension = g.dimension;
  sum->init = o.init;
  sum->cost_type = o.cost;
}

// The edges' information as the cost needs it: positive definite for the
// geodesic cost (its square root whitens the residual), SE-Sync's kappa and
// tau > 0 for the chordal one (all it uses).
Status CheckInformation(const PoseGraph& g, bool chordal) {
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const PoseGraphEdge& e = g.edges[k];
    bool ok;
    if (chordal) {
      double kappa, tau;
      EdgeWeights(e, g.dimension, &kappa, &tau);
      ok = std::isfinite(kappa) && std::isfinite(tau) && kappa > 0 && tau > 0;
    } else {
      ok = Eigen::LLT<Eigen::MatrixXd>(e.information).info() == Eigen::Success;
    }
    if (!ok)
      return Status::InvalidInput(
          "edge " + std::to_string(k) + " (" + std::to_string(e.i) + " -> " +
          std::to_string(e.j) + "): " +
          (chordal ? "SE-Sync's weights kappa and tau are not both > 0"
                   : "information not positive definite (the geodesic cost "
                     "needs it)"));
  }
  if (!g.priors.empty() && chordal)
    return Status::InvalidInput(
        "priors (EDGE_PRIOR_SE2, EDGE_SE3_PRIOR): only the geodesic cost has "
        "them (--cost geodesic)");
  return Status::Ok();
}

const char* TerminationName(ceres::TerminationType t) {
  return t == ceres::CONVERGENCE      ? "CONVERGENCE"
         : t == ceres::NO_CONVERGENCE ? "NO_CONVERGENCE"
                                      : "FAILURE";
}

}  // namespace

// ------------------------------------------------------------ the solver

Status PoseGraphSolver::Solve(PoseGraph* g, Summary* sum) const {
  OptionChecks checks;
  Options o = options_;
  o.Bind(checks);
  if (!checks.status().ok()) return checks.status();
  const int d = g->dimension;
  const bool chordal = o.cost == "chordal";
  if (Status s = CheckInformation(*g, chordal); !s.ok()) return s;
  *sum = Summary();
  DescribeGraph(*g, o, sum);
  const auto t0 = std::chrono::steady_clock::now();
  const SE3 anchor = g->poses.empty() ? SE3() : g->poses[0];
  if (o.init == "odometry") OdometryInitialize(g);
  if (o.init == "chordal") {
    if (Status s = ChordalInitialize(g); !s.ok()) return s;
  }
  // Both start from pose 0 = identity; priors are in the frame of the
  // graph's own pose 0, which the solve then holds.
  if (!g->priors.empty() && o.init != "input")
    for (SE3& p : g->poses) p = anchor * p;
  sum->initial_cost = Objective(*g, o.cost);
  if (chordal && o.robust == "none" && o.chordal_solver == "newton") {
    ChordalNewtonOptions no;
    no.max_iterations = o.max_iterations;
    no.function_tolerance = o.function_tolerance;
    no.gradient_tolerance = o.gradient_tolerance;
    no.parameter_tolerance = o.parameter_tolerance;
    ChordalNewtonSummary ns;
    SolveChordalNewton(no, g, &ns);
    sum->solver = "newton";
    sum->solver_initial_cost = 0.5 * ns.initial_cost;  // Ceres' 1/2 sum r^2
    sum->solver_final_cost = 0.5 * ns.final_cost;
    sum->iterations = ns.iterations;
    sum->termination = ns.termination;
    sum->message = ns.message;
    char brief[160];
    std::snprintf(brief, sizeof brief,
                  "Newton: %d iterations (%d factorisations), f %.6e -> %.6e, "
                  "%s",
                  ns.iterations, ns.factorizations, ns.initial_cost,
                  ns.final_cost, ns.termination.c_str());
    sum->brief_report = brief;
  } else {
    PoseBlocks x(*g, chordal);
    FactorGraph factors;
    AddEdgeFactors(*g, o, &x, &factors);
    SetManifoldsAndGauge(d, chordal, &x, &factors);
    Solve(&factors, sum);
    x.Store(chordal, g);
  }
  sum->solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  sum->final_cost = Objective(*g, o.cost);
  sum->sesync_cost = SESyncObjective(*g);
  return Status::Ok();
}

void PoseGraphSolver::Solve(FactorGraph* factors, Summary* sum) const {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = options_.max_iterations;
  so.num_threads = options_.threads;
  so.function_tolerance = options_.function_tolerance;
  so.gradient_tolerance = options_.gradient_tolerance;
  so.parameter_tolerance = options_.parameter_tolerance;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary cs;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(so, factors->problem(), &cs);
  sum->solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  sum->solver_initial_cost = cs.initial_cost;
  sum->solver_final_cost = cs.final_cost;
  sum->solver = "ceres-lm";
  sum->iterations = static_cast<int>(cs.iterations.size()) - 1;
  sum->termination = TerminationName(cs.termination_type);
  sum->message = cs.message;
  sum->brief_report = cs.BriefReport();
}

PoseGraphSolver::Summary PoseGraphSolver::Score(const PoseGraph& g) const {
  Summary sum;
  Options o = options_;
  o.init = "input";
  DescribeGraph(g, o, &sum);
  sum.initial_cost = sum.final_cost = Objective(g, options_.cost);
  sum.sesync_cost = SESyncObjective(g);
  sum.termination = "CONVERGENCE";
  return sum;
}

// ------------------------------------------------------------ marginals

Status PoseGraphCovariances(const PoseGraph& g,
                            const PoseGraphSolver::Options& solver,
                            const PoseCovarianceOptions& options,
                            std::vector<Eigen::MatrixXd>* covariances,
                            PoseCovarianceSummary* summary) {
  covariances->clear();
  *summary = PoseCovarianceSummary();
  OptionChecks checks;
  PoseGraphSolver::Options o = solver;
  o.Bind(checks);
  if (!checks.status().ok()) return checks.status();
  const int d = g.dimension, n = g.num_poses();
  const bool chordal = o.cost == "chordal";
  if (Status s = CheckInformation(g, chordal); !s.ok()) return s;
  PoseBlocks x(g, chordal);
  FactorGraph factors;
  AddEdgeFactors(g, o, &x, &factors);
  SetManifoldsAndGauge(d, chordal, &x, &factors);
  ceres::Problem* problem = factors.problem();
  // One group per free pose: its translation (2D geodesic: x, y, yaw) and
  // rotation blocks.
  std::vector<std::vector<const double*>> groups;
  std::vector<int> group_of(n, -1);
  for (int k = 0; k < n; ++k) {
    std::vector<const double*> group;
    for (const std::vector<double>* b : {&x.trans[k], &x.rot[k]})
      if (!b->empty() && problem->HasParameterBlock(b->data()) &&
          !problem->IsParameterBlockConstant(b->data()))
        group.push_back(b->data());
    if (group.empty() && k > 0)
      return Status::RunFailed("pose " + std::to_string(k) +
                               " is in no edge: its covariance is unbounded");
    if (group.empty()) continue;
    group_of[k] = static_cast<int>(groups.size());
    groups.push_back(std::move(group));
  }
  MarginalsOptions mo;
  mo.algorithm = options.algorithm;
  mo.threads = o.threads;
  mo.min_reciprocal_condition_number = options.min_reciprocal_condition_number;
  mo.max_factor_nonzeros = options.max_factor_nonzeros;
  std::vector<Eigen::MatrixXd> by_group;
  MarginalsSummary ms;
  const Status s = ComputeMarginals(problem, groups, mo, &by_group, &ms);
  summary->factor_nonzeros = ms.factor_nonzeros;
  summary->seconds = ms.seconds;
  if (!s.ok()) return s;
  const int tangent = d == 2 ? 3 : 6;
  for (int k = 0; k < n; ++k)
    covariances->push_back(group_of[k] < 0
                               ? Eigen::MatrixXd::Zero(tangent, tangent)
                               : by_group[group_of[k]]);
  return Status::Ok();
}

}  // namespace auvslam
