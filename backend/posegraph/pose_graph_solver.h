// The pose-graph engine's public API: the graph types, reading and writing
// g2o / TORO files, the solver (options and summary, as Ceres' Solver) and
// the objectives it reports. Everything else in backend/posegraph is the
// engine's machinery (Ceres costs, manifolds, the factor list) and is not
// for use outside this folder.
//
// Pose graphs are in 2D (SE(2)) or 3D (SE(3)); poses are SE3 in both cases
// (2D: z = 0, rotation about z). Files: g2o (VERTEX_SE2/EDGE_SE2,
// VERTEX_SE3:QUAT/EDGE_SE3:QUAT) and TORO/HOG-Man (VERTEX2/EDGE2,
// VERTEX3/EDGE3). Edge information matrices follow g2o: 2D over
// [x, y, theta], 3D over [x, y, z, qx, qy, qz] (the imaginary part of the
// error quaternion).
//
//   PoseGraph g;
//   Status s = ReadPoseGraph("intel.g2o", &g);
//   PoseGraphSolver::Options o;
//   o.init = "chordal";
//   PoseGraphSolver::Summary summary;
//   s = PoseGraphSolver(o).Solve(&g, &summary);
//   WriteFileAtomically("out.g2o", PoseGraphToG2o(g));
#ifndef AUVSLAM_BACKEND_POSEGRAPH_POSE_GRAPH_SOLVER_H_
#define AUVSLAM_BACKEND_POSEGRAPH_POSE_GRAPH_SOLVER_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "datasets/se2.h"
#include "datasets/se3.h"
#include "datasets/status.h"

namespace auvslam {

// ------------------------------------------------------------ graph types

struct PoseGraphEdge {
  int i = 0, j = 0;  // measurement: pose of j in the frame of i
  SE3 measurement;
  // 3x3 (2D) or 6x6 (3D), symmetric; positive definite unless read with
  // PoseGraphReadOptions::indefinite = "weights" (then SE-Sync's kappa and
  // tau are > 0, EdgeWeights).
  Eigen::MatrixXd information;
  bool is_odometry() const { return j == i + 1; }
};

// An absolute prior on one pose (g2o EDGE_PRIOR_SE2, EDGE_SE3_PRIOR with
// an identity offset: error Z^-1 X), in the frame of the poses. Its
// information is over the same error as an edge's ([x, y, theta]; 3D
// [t, q_vec]) and may be positive semi-definite: a position-only prior has
// zero rotation rows, a heading-only prior zero translation rows.
struct PoseGraphPrior {
  int i = 0;
  SE3 measurement;
  Eigen::MatrixXd information;
};

struct PoseGraph {
  int dimension = 2;             // 2 or 3
  std::vector<SE3> poses;        // indexed by vertex id (ids are 0..n-1)
  std::vector<bool> has_vertex;  // false: the file had no VERTEX line for it
  std::vector<PoseGraphEdge> edges;
  // Absolute priors. A graph with priors is anchored by them and by pose 0
  // as given (the solver holds pose 0 there; initialisations keep it),
  // not by pose 0 = identity.
  std::vector<PoseGraphPrior> priors;
  int num_poses() const { return static_cast<int>(poses.size()); }
};

// Yaw of a 2D pose stored as SE3.
double Yaw(const SE3& pose);
SE3 FromSE2(double x, double y, double yaw);

// ------------------------------------------------------------ files

// How ReadPoseGraph treats what real files do.
struct PoseGraphReadOptions {
  // A file with VERTEX lines and a gap in their ids: refused (false) or the
  // missing vertices chained from the odometry (true).
  bool allow_gaps = false;
  // Order of the six information values of an EDGE2 line: "toro" (the
  // TORO format's own: I11 I12 I22 I33 I13 I23), "g2o" (the upper triangle
  // by rows, I11 I12 I13 I22 I23 I33, as some published EDGE2 files have
  // it) or "auto" (the
  // order that makes every EDGE2 positive definite; toro when both do;
  // refused, naming the first bad line of each, when neither does). Indices
  // 1, 2, 3 = x, y, theta. EDGE_SE2 lines are always g2o.
  std::string edge2_info_order = "toro";
  // An edge whose information matrix is not positive definite: "refuse"
  // (file:line, the geodesic cost needs a positive-definite matrix),
  // "weights" (kept as read when SE-Sync's isotropic weights kappa and tau
  // are > 0: all the chordal cost and initialisation use, as SE-Sync reads
  // such files) or "repair" (replaced by the nearest positive-definite
  // matrix: eigenvalues raised to at least 1e-6 x the largest).
  std::string indefinite = "refuse";
};

// Reads g2o or TORO text (detected from the tags). Vertex ids are 0..n-1,
// each defined once. In an edges-only file every vertex gets the
// odometry-chained guess (edges k-1 -> k composed from pose 0 = identity).
// EDGE_PRIOR_SE2 lines (id x y theta, then the upper triangle of a positive
// semi-definite, nonzero information) and EDGE_SE3_PRIOR lines (id, an
// identity PARAMS_SE3OFFSET id, x y z qx qy qz qw, the same information)
// are priors; FIX lines are read and ignored (pose 0 is always held). Non-finite numbers are refused. Errors
// name the file, the line and the field. `notes` (may be null) gets one line per decision the caller should
// report: the EDGE2 order auto chose, the edges repaired.
Status ReadPoseGraph(const std::string& path,
                     const PoseGraphReadOptions& options, PoseGraph* graph,
                     std::vector<std::string>* notes);
// The same with the default options but `allow_gaps`.
Status ReadPoseGraph(const std::string& path, PoseGraph* graph,
                     bool allow_gaps = false);
// g2o text: one VERTEX_SE2 / VERTEX_SE3:QUAT line per pose and the edges;
// a graph with priors adds its EDGE_PRIOR_SE2 (3D: PARAMS_SE3OFFSET 0 =
// identity, EDGE_SE3_PRIOR) lines and "FIX 0" (the pose the solver holds,
// for g2o).
std::string PoseGraphToG2o(const PoseGraph& graph);

// ------------------------------------------------------------ objectives

// kappa and tau of an edge from its information matrix, as SE-Sync reads
// g2o files (Rosen et al. 2019, docs/REFERENCES.md): 2D tau = 2 / tr(Sigma_t),
// kappa = I_theta; 3D tau = 3 / tr(Sigma_t), kappa = 3 / (2 tr(Sigma_R)),
// with Sigma_t, Sigma_R the inverses of the translation and rotation blocks.
void EdgeWeights(const PoseGraphEdge& e, int dimension, double* kappa,
                 double* tau);
// SE-Sync objective sum kappa |R_j - R_i R~|_F^2 + tau |t_j - t_i - R_i t~|^2
// over the edges (priors are not part of it).
double SESyncObjective(const PoseGraph& g);
// g2o chi^2: sum e^T Omega e with g2o's edge and prior errors.
double GeodesicChi2(const PoseGraph& g);

// ------------------------------------------------------------ the solver

// Robust kernels on loop closures: none, huber, cauchy (Ceres' losses) and
// dcs (dynamic covariance scaling, Agarwal et al. 2013).
const std::vector<std::string>& RobustKernelNames();
// The one check of a kernel name, for the Bind of any options that hold one.
template <class B>
void CheckRobustKernel(B& b, const std::string& kernel, const char* key) {
  bool known = false;
  for (const std::string& name : RobustKernelNames()) known |= kernel == name;
  b.Check(known, key, "expected none, huber, cauchy or dcs");
}

class FactorGraph;  // the factor list (engine-internal, costs.h)

// Levenberg-Marquardt on Ceres (sparse normal Cholesky, SuiteSparse) over a
// factor list: either a g2o/TORO PoseGraph, initialised by odometry
// chaining or the chordal relaxation (Carlone et al., ICRA 2015) and solved
// for the geodesic (g2o chi^2) or chordal (SE-Sync) objective, or a factor
// list a backend built. The chordal objective without a kernel goes to a
// Newton solver with the exact Hessian instead (chordal_solver).
class PoseGraphSolver {
 public:
  struct Options {
    // How a PoseGraph's poses start: odometry (chain the i -> i+1 edges),
    // chordal (Carlone et al. 2015) or input (the file's vertices).
    std::string init = "odometry";
    // Objective of a PoseGraph's edges: geodesic (g2o chi^2) or chordal
    // (the SE-Sync objective).
    std::string cost = "geodesic";
    // Kernel on a PoseGraph's loop closures (odometry edges never get one).
    std::string robust = "none";
    // Solver of a PoseGraph's chordal cost without a kernel: newton (the
    // exact Hessian on SO(d)^n x R^(dn), Levenberg-Marquardt damped, one
    // CHOLMOD factorisation per iteration) or lm (Ceres' Levenberg-Marquardt,
    // Gauss-Newton steps over 9-parameter rotation blocks). With a kernel,
    // or on a factor list, the solve is always Ceres'.
    std::string chordal_solver = "newton";
    // Kernel scale; 0 = default: Huber/Cauchy sqrt(chi2_0.95(dof)) of the
    // residual's dimension, DCS phi = 1.
    double robust_scale = 0;
    int max_iterations = 200;  // Levenberg-Marquardt (or Newton) iterations
    int threads = 2;  // Ceres threads (the cost sum, split over them, may
                      // differ in its last digits)
    // Ceres' stopping rules: relative cost change, max-norm of the
    // gradient, relative step size. The defaults meet the SE-Sync optima
    // to ~1e-7; Ceres' own defaults are 1e-6, 1e-10 and 1e-8.
    double function_tolerance = 1e-9;
    double gradient_tolerance = 1e-12;
    double parameter_tolerance = 1e-12;
    template <class B>
    void Bind(B& b) {
      b.Field("init", &init);
      b.Field("cost", &cost);
      b.Field("robust", &robust);
      b.Field("chordal_solver", &chordal_solver);
      b.Field("robust_scale", &robust_scale);
      b.Field("max_iterations", &max_iterations);
      b.Field("threads", &threads);
      b.Field("function_tolerance", &function_tolerance);
      b.Field("gradient_tolerance", &gradient_tolerance);
      b.Field("parameter_tolerance", &parameter_tolerance);
      b.Check(init == "odometry" || init == "chordal" || init == "input",
              "init", "expected odometry, chordal or input");
      b.Check(cost == "geodesic" || cost == "chordal", "cost",
              "expected geodesic or chordal");
      CheckRobustKernel(b, robust, "robust");
      b.Check(chordal_solver == "newton" || chordal_solver == "lm",
              "chordal_solver", "expected newton or lm");
      b.Check(robust_scale >= 0, "robust_scale", "must be >= 0");
      b.Check(max_iterations >= 1, "max_iterations", "must be >= 1");
      b.Check(threads >= 1, "threads", "must be >= 1");
      b.Check(function_tolerance >= 0 && gradient_tolerance >= 0 &&
                  parameter_tolerance >= 0,
              "function_tolerance", "tolerances must be >= 0");
    }
  };

  struct Summary {
    // The graph (Solve(PoseGraph*) and Score only).
    int poses = 0, edges = 0, dimension = 2;
    std::string init, cost_type;
    // Objective of the chosen cost, sum r^T Omega r over the edges (no 1/2,
    // no kernel), before and after; the SE-Sync objective after.
    double initial_cost = 0, final_cost = 0, sesync_cost = 0;
    // The solve (every Solve).
    // Ceres' minimised cost 1/2 sum rho(|r|^2), before and after.
    double solver_initial_cost = 0, solver_final_cost = 0;
    int iterations = 0;  // Levenberg-Marquardt iterations (0: none)
    std::string solver;  // ceres-lm or newton (chordal_solver's)
    double solve_seconds = 0;
    std::string termination =
        "FAILURE";             // CONVERGENCE | NO_CONVERGENCE | FAILURE
    std::string message;       // Ceres' message
    std::string brief_report;  // Ceres' one-line report
  };

  explicit PoseGraphSolver(const Options& options) : options_(options) {}

  // Initialises and optimises graph->poses in place. Refuses options that
  // fail their checks (InvalidInput, naming the key).
  Status Solve(PoseGraph* graph, Summary* summary) const;
  // Optimises the factor list's parameter blocks in place (options: the
  // solver settings; init, cost and robust belong to PoseGraph solves).
  void Solve(FactorGraph* factors, Summary* summary) const;
  // Scores the graph's poses as they are (no optimisation).
  Summary Score(const PoseGraph& graph) const;

 private:
  Options options_;
};

// ------------------------------------------------------------ certificate

// The dual certificate of global optimality of SE-Sync (Rosen et al. 2019
// §4, Theorem 7): for poses X = [t | R], the SE-Sync objective is
// tr(X M X^T) with M the data matrix of the edges' isotropic weights
// (EdgeWeights), the Lagrange multipliers of the rotation constraints are
// Lambda_i = sym(R_i^T (X M)_{R_i}), and S = M - blkdiag(0_t, Lambda). Any
// block-diagonal Lambda' with S' = M - blkdiag(0, Lambda') PSD is dual
// feasible, so f* >= tr(Lambda'); with Lambda' = Lambda - eta I this holds
// when S + eta I_R (translation 0 removed: the gauge) has a Cholesky
// factor, tested with CHOLMOD as in Rosen 2021's regularised verification.
struct OptimalityCertificateOptions {
  // Regularisation of the test, absolute, in the units of the weights:
  // certified when lambda_min(S) >= -eta (SE-Sync's MATLAB default
  // min_eig_lower_bound is -1e-3) and the stationarity gap is below
  // eta d n. The bound then uses the smallest eta down to 1e-6 eta that
  // passes (bisections / 2 factorisations). Failing at eta, eta is raised
  // (x10, then `bisections` halvings of log10 eta) to the smallest that
  // passes, which bounds -lambda_min(S) from above.
  double eta = 1e-5;
  int bisections = 30;
};

struct OptimalityCertificate {
  bool certified = false;
  // f(X) - f* <= suboptimality_bound (the SE-Sync objective's units, as
  // sesync_cost): max(0, f(X) - tr(Lambda)) + eta_used d n; infinite when
  // no eta up to the largest tried passes (a disconnected graph).
  double suboptimality_bound = 0;
  // The eta that passed (>= -lambda_min(S)), and -eta_used as a lower
  // bound of lambda_min(S).
  double eta_used = 0;
  double objective = 0;         // f(X) = tr(X M X^T), = SESyncObjective
  double stationarity_gap = 0;  // f(X) - tr(Lambda)
  int factorizations = 0;
  double seconds = 0;
};

// Certifies graph.poses against the SE-Sync objective of its edges (priors
// are not part of that objective: refused, as are graphs with fewer than
// two poses).
Status CertifyGlobalOptimum(const PoseGraph& graph,
                            const OptimalityCertificateOptions& options,
                            OptimalityCertificate* certificate);

// ------------------------------------------------------------ incremental

// Incremental smoothing of a 2D graph (geodesic cost, the solver's kernel
// on loop closures; priors are not supported): vertices arrive in id
// order, each with the edges whose later end it is, and the graph is
// re-optimised every `every` vertices (and after the last). With
// window_poses = K > 0 the last K poses are optimised and older ones are
// marginalised into a linear prior (marginalization.h, as the `posegraph`
// backend's window mode); an edge reaching a pose already marginalised
// holds that pose at its estimate with its marginal covariance (from the
// window it left) added to the edge's; one whose both ends are marginalised
// when it arrives is not used. K = 0: every pose so far is optimised at
// every solve (full incremental smoothing: the causal estimate iSAM2
// computes). A new pose starts from the previous one composed with the
// odometry edge into it (or with the input's relative pose).
struct IncrementalOptions {
  int window_poses = 0;
  int every = 1;
  // An edge reaching a marginalised pose: inflate (held, the pose's
  // marginal covariance added), hold (held, the edge's covariance as
  // stated) or drop (not used); hold and drop are for measuring the choice.
  std::string late_edges = "inflate";
};
struct IncrementalResult {
  // Each pose as estimated at the first solve that had it (causal), and at
  // the end (each pose's estimate when it left the window, the last
  // window's for the rest).
  std::vector<SE3> causal, smoothed;
  int solves = 0;
  int max_parameter_blocks = 0, max_residual_blocks = 0;
  int late_edges = 0, dropped_edges = 0;
  double seconds = 0;  // wall time of the solves and marginalisations
};
Status SolveIncremental(const PoseGraph& graph,
                        const PoseGraphSolver::Options& solver,
                        const IncrementalOptions& options,
                        IncrementalResult* result);

// ------------------------------------------------------------ marginals

// Marginal covariances of a solved graph's poses (the graph's edges and
// the solver's cost and kernel at graph.poses, pose 0 held as in Solve).
struct PoseCovarianceOptions {
  // "cholmod": the sparse Cholesky factor of J^T J and the recursive
  // formula for the inverse on its pattern (Takahashi et al. 1973; Golub &
  // Plemmons 1980; marginals.h); "ceres": ceres::Covariance with sparse QR
  // (the reference; far slower past a few thousand poses).
  std::string algorithm = "cholmod";
  // Below it J^T J counts as rank deficient and PoseGraphCovariances fails
  // (as ceres::Covariance::Options).
  double min_reciprocal_condition_number = 1e-14;
  // cholmod: the largest factor computed, nonzeros of L (24 bytes each,
  // twice); 0: no limit.
  int64_t max_factor_nonzeros = 0;
};

struct PoseCovarianceSummary {
  int64_t factor_nonzeros = 0;  // cholmod: of the Cholesky factor
  double seconds = 0;           // the covariances, graph building excluded
};

// One matrix per pose, in the solver's tangent coordinates (as
// ceres::Covariance::GetCovarianceMatrixInTangentSpace): 2D geodesic
// [x, y, yaw] (3x3); 3D geodesic [t (world, m), dtheta (rad)] (6x6) with
// q = Exp(dtheta) q_hat (Ceres' EigenQuaternionManifold); the chordal cost
// [t, the rotation manifold's tangent] (3x3 / 6x6). Pose 0 (held): zero.
// Fails with the reason (rank deficient, factor too large, bad options)
// and returns nothing then.
Status PoseGraphCovariances(const PoseGraph& graph,
                            const PoseGraphSolver::Options& solver,
                            const PoseCovarianceOptions& options,
                            std::vector<Eigen::MatrixXd>* covariances,
                            PoseCovarianceSummary* summary);

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_POSEGRAPH_POSE_GRAPH_SOLVER_H_
