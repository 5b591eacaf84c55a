// auvslam posegraph --input FILE --output FILE [--init odometry|chordal|input]
//                   [--cost geodesic|chordal] [--robust none|huber|cauchy|dcs]
//                   [--edge2-info-order toro|g2o|auto] [--repair-information]
//                   [--incremental full|K [--incremental-every E]
//                    [--incremental-late inflate|hold|drop]]
// Uses only the pose-graph engine's public API (pose_graph_solver.h).
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "backend/posegraph/pose_graph_solver.h"
#include "datasets/dataset.h"
#include "datasets/number_format.h"
#include "datasets/random.h"
#include "tools/cli_common.h"

namespace auvslam {

namespace {

// Adds round(fraction * loop closures) false loop closures between uniformly
// random pose pairs (|i - j| > 1), each measuring a random relative pose
// (translation uniform in +-10 m per axis, rotation uniform: yaw in 2D,
// random axis-angle up to pi in 3D) with the median information of the
// graph's real loop closures (or of all edges when it has none).
void AddFalseLoopClosures(double fraction, uint64_t seed, PoseGraph* g) {
  std::vector<const PoseGraphEdge*> loops;
  for (const auto& e : g->edges)
    if (!e.is_odometry()) loops.push_back(&e);
  if (loops.empty())
    for (const auto& e : g->edges) loops.push_back(&e);
  std::vector<std::pair<double, const PoseGraphEdge*>> by_trace;
  for (const auto* e : loops) by_trace.emplace_back(e->information.trace(), e);
  std::sort(by_trace.begin(), by_trace.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  const Eigen::MatrixXd info =
      by_trace[by_trace.size() / 2].second->information;
  const int count = static_cast<int>(
      std::lround(fraction * static_cast<double>(loops.size())));
  Rng rng(seed);
  const int n = g->num_poses();
  for (int k = 0; k < count; ++k) {
    int i = 0, j = 0;
    while (std::abs(i - j) <= 1) {
      i = static_cast<int>(rng.UniformInt(n));
      j = static_cast<int>(rng.UniformInt(n));
    }
    PoseGraphEdge e;
    e.i = std::min(i, j);
    e.j = std::max(i, j);
    // The last component first, one draw per statement (datasets/random.h).
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    if (g->dimension == 3) t.z() = rng.Uniform(-10, 10);
    t.y() = rng.Uniform(-10, 10);
    t.x() = rng.Uniform(-10, 10);
    if (g->dimension == 2) {
      e.measurement = FromSE2(t.x(), t.y(), rng.Uniform(-M_PI, M_PI));
    } else {
      Eigen::Vector3d axis = GaussianVector<3>(rng);
      axis.normalize();
      e.measurement = SE3(
          Eigen::Quaterniond(Eigen::AngleAxisd(rng.Uniform(0, M_PI), axis)), t);
    }
    e.information = info;
    g->edges.push_back(e);
  }
}

// Ground truth as "x y theta" per line, line k = pose k (vertigo format).
// One 2D pose per vertex, one per line: 'x y theta' (vertex k on the k-th
// pose line) or 'id x y theta' (matched by id, any order); blank lines and
// '#' comments skipped. Any other layout, a mixture of the two, a
// non-finite value, a non-integer, negative or repeated id is refused with
// file:line: the reader never guesses.
Status ReadGroundTruth2d(const std::string& path,
                         std::vector<Eigen::Vector3d>* poses) {
  std::ifstream in(path);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::string line;
  long ln = 0;
  int layout = 0;  // fields per line, once known
  std::vector<bool> seen;
  while (std::getline(in, line)) {
    ++ln;
    std::istringstream ss(line);
    std::vector<std::string> f;
    for (std::string w; ss >> w;) f.push_back(w);
    if (f.empty() || f[0][0] == '#') continue;
    if (f.size() != 3 && f.size() != 4)
      return Status::InvalidInput(
          Where(path, ln) + "expected 'x y theta' or 'id x y theta', got " +
          std::to_string(f.size()) + " fields");
    if (layout == 0) layout = static_cast<int>(f.size());
    if (static_cast<int>(f.size()) != layout)
      return Status::InvalidInput(Where(path, ln) + std::to_string(f.size()) +
                                  " fields after lines of " +
                                  std::to_string(layout) +
                                  " (one layout per file)");
    const size_t k0 = f.size() - 3;
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k)
      if (!ParseDouble(f[k0 + k], &p(k)) || !std::isfinite(p(k)))
        return Status::InvalidInput(Where(path, ln) + "field " +
                                    std::to_string(k0 + k + 1) + " '" +
                                    f[k0 + k] + "' is not a finite number");
    size_t id = poses->size();
    if (layout == 4) {
      double v;
      if (!ParseDouble(f[0], &v) || v < 0 || v != std::floor(v) || v > 1e9)
        return Status::InvalidInput(Where(path, ln) + "id '" + f[0] +
                                    "' is not a vertex id (integer >= 0)");
      id = static_cast<size_t>(v);
      if (id < seen.size() && seen[id])
        return Status::InvalidInput(Where(path, ln) + "id " + f[0] +
                                    " appears twice");
    }
    if (id >= poses->size()) {
      poses->resize(id + 1, Eigen::Vector3d::Constant(NAN));
      seen.resize(id + 1, false);
    }
    (*poses)[id] = p;
    seen[id] = true;
  }
  for (size_t id = 0; id < seen.size(); ++id)
    if (!seen[id])
      return Status::InvalidInput(path + ": no pose for vertex id " +
                                  std::to_string(id));
  return Status::Ok();
}

// --incremental K: an integer K >= 1.
bool ParseWindowPoses(const std::string& v, int* k) {
  double d = 0;
  return ParseDouble(v, &d) && DoubleToInt(d, k) && *k >= 1;
}

struct PoseGraphArgs {
  std::string input, output;
  PoseGraphSolver::Options solver;
  bool score_only = false;
  double outliers = 0;  // fraction of the loop closures added as false ones
  int64_t outlier_seed = 1;
  std::string ground_truth;  // vertigo 'x y theta' per pose (2D)
  PoseGraphReadOptions read;
  // Replace information that is not positive definite by the nearest
  // positive-definite matrix (otherwise: chordal keeps it, geodesic
  // refuses).
  bool repair_information = false;
  // The SE-Sync certificate (CertifyGlobalOptimum): auto = with the
  // chordal cost (the objective it certifies) on graphs without priors.
  std::string certify = "auto";
  OptimalityCertificateOptions certificate;
  // Incremental smoothing (SolveIncremental): "" off, "full" (every pose
  // so far at each solve) or K (a window of K poses, older ones
  // marginalised); a solve every `incremental_every` vertices.
  std::string incremental;
  int incremental_every = 1;
  std::string incremental_late = "inflate";
};

void AddPoseGraphOptions(CLI::App* sub, PoseGraphArgs* a) {
  sub->add_option(
         "--input", a->input,
         "Pose graph: g2o (VERTEX_SE2/EDGE_SE2/EDGE_PRIOR_SE2, "
         "VERTEX_SE3:QUAT/EDGE_SE3:QUAT/EDGE_SE3_PRIOR) "
         "or TORO (VERTEX2/EDGE2, VERTEX3/EDGE3)")
      ->required();
  sub->add_option("--output", a->output, "Optimised graph, g2o")->required();
  PoseGraphSolver::Options& o = a->solver;
  sub->add_option("--init", o.init,
                  "odometry (chain the i -> i+1 edges, default), chordal "
                  "(Carlone et al. 2015) or input")
      ->check(CLI::IsMember({"odometry", "chordal", "input"}));
  sub->add_option(
         "--cost", o.cost,
         "geodesic (g2o chi^2, default) or chordal (the SE-Sync objective)")
      ->check(CLI::IsMember({"geodesic", "chordal"}));
  sub->add_option("--chordal-solver", o.chordal_solver,
                  "Solver of the chordal cost without a kernel: newton "
                  "(default; exact Hessian, CHOLMOD)\n"
                  "or lm (Ceres' Levenberg-Marquardt, Gauss-Newton steps)")
      ->check(CLI::IsMember({"newton", "lm"}));
  sub->add_option("--robust", o.robust,
                  "Kernel on loop closures: none (default), huber, cauchy, dcs")
      ->check(CLI::IsMember(RobustKernelNames()));
  sub->add_option("--robust-scale", o.robust_scale,
                  "Kernel scale (0: default, see docs)");
  sub->add_option("--max-iterations", o.max_iterations,
                  "Solver iterations, Levenberg-Marquardt or Newton (default 200)");
  sub->add_option("--threads", o.threads,
                  "Threads (default 2; results do not depend on it)");
  sub->add_flag("--score-only", a->score_only,
                "Do not optimise: score the input's vertices (final_cost = "
                "initial_cost, sesync_cost of the input)");
  sub->add_option("--add-outliers", a->outliers,
                  "Robustness tests: add this fraction (of the loop closures) "
                  "of random false loop closures")
      ->check(CLI::Range(0.0, 10.0));
  sub->add_option("--outlier-seed", a->outlier_seed,
                  "Seed of --add-outliers (default 1)");
  sub->add_flag("--allow-gaps", a->read.allow_gaps,
                "Accept a gap in the VERTEX ids (the missing vertices start "
                "from the odometry chain); refused by default");
  sub->add_option(
         "--edge2-info-order", a->read.edge2_info_order,
         "Order of the 6 information values of TORO EDGE2 lines: "
         "toro (I11 I12 I22 I33 I13 I23,\n"
         "default), g2o (I11 I12 I13 I22 I23 I33, the upper triangle, as "
         "some published files) or auto (the order\n"
         "positive definite on every edge, toro if both; the choice "
         "is reported on stderr)")
      ->check(CLI::IsMember({"toro", "g2o", "auto"}));
  sub->add_flag("--repair-information", a->repair_information,
                "Replace an edge information that is not positive definite "
                "by the nearest positive-\n"
                "definite matrix (eigenvalues raised to at least 1e-6 x the "
                "largest; reported on stderr).\n"
                "Without it the chordal cost uses SE-Sync's isotropic weights "
                "of the matrix as read and\n"
                "the geodesic cost refuses the file naming the edge's line");
  sub->add_option(
         "--certify", a->certify,
         "Global-optimality certificate of the SE-Sync objective (Rosen et "
         "al. 2019): auto (default:\n"
         "with --cost chordal on graphs without priors), on (any cost: the "
         "bound then says how far\n"
         "the result's sesync_cost is from that objective's global minimum) "
         "or off")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  sub->add_option("--certify-eta", a->certificate.eta,
                  "Certificate tolerance: certified when the certificate "
                  "matrix's smallest eigenvalue\n"
                  ">= -eta (default 1e-5, the units of the edge weights)")
      ->check(CLI::PositiveNumber);
  sub->add_option(
         "--incremental", a->incremental,
         "Incremental smoothing, vertices in id order (2D, geodesic): full "
         "(re-solve the whole graph so far:\n"
         "the causal estimate of iSAM2) or K (a window of the last K poses, "
         "older ones marginalised\n"
         "into a prior). The output is the final estimate; the summary adds "
         "causal_ate_m with --ground-truth")
      ->check([](const std::string& v) {
        if (v == "full") return std::string();
        int k = 0;
        return ParseWindowPoses(v, &k)
                   ? std::string()
                   : std::string("expected full or a window of K >= 1 poses");
      });
  sub->add_option("--incremental-every", a->incremental_every,
                  "With --incremental: solve every this many vertices "
                  "(default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--incremental-late", a->incremental_late,
                  "With --incremental K: an edge reaching a marginalised "
                  "pose holds it with its marginal\n"
                  "covariance added (inflate, default), holds it as stated "
                  "(hold) or is not used (drop)")
      ->check(CLI::IsMember({"inflate", "hold", "drop"}));
  sub->add_option("--ground-truth", a->ground_truth,
                  "2D ground truth, one pose per line: 'x y theta' in vertex "
                  "order (vertigo format) or 'id x y theta' (matched by id); "
                  "adds ate_m to the summary");
  sub->footer(
      "Prints one JSON object: poses, edges, dimension, init, cost_type, "
      "initial_cost, final_cost\n"
      "(sum r^T Omega r, no 1/2), sesync_cost (SE-Sync objective of the "
      "result), iterations,\n"
      "solve_seconds, termination; with the certificate certified "
      "(true/false), suboptimality_bound\n"
      "(sesync_cost minus the global minimum is at most this; null: none "
      "found), certificate_eta and\n"
      "certificate_seconds.");
}

// ATE after SE(2) alignment of the estimate onto the ground truth (the
// closed-form least-squares rotation from the SVD of the cross-covariance).
double AlignedAte2d(const PoseGraph& g,
                    const std::vector<Eigen::Vector3d>& truth) {
  std::vector<Eigen::Vector2d> e, r;
  for (int k = 0; k < g.num_poses(); ++k) {
    e.emplace_back(g.poses[k].translation().head<2>());
    r.emplace_back(truth[k].head<2>());
  }
  Eigen::Vector2d me = Eigen::Vector2d::Zero(), mr = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < e.size(); ++k) {
    me += e[k];
    mr += r[k];
  }
  me /= e.size();
  mr /= r.size();
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
  for (size_t k = 0; k < e.size(); ++k)
    S += (r[k] - mr) * (e[k] - me).transpose();
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(
      S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d D = Eigen::Matrix2d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0)
    D(1, 1) = -1;
  const Eigen::Matrix2d R = svd.matrixU() * D * svd.matrixV().transpose();
  double ss = 0;
  for (size_t k = 0; k < e.size(); ++k)
    ss += (R * (e[k] - me) + mr - r[k]).squaredNorm();
  return std::sqrt(ss / e.size());
}

// The summary JSON of CONTRACTS.md.
nlohmann::json SummaryJson(const PoseGraphSolver::Summary& sum) {
  nlohmann::json j;
  j["poses"] = sum.poses;
  j["edges"] = sum.edges;
  j["dimension"] = sum.dimension;
  j["init"] = sum.init;
  j["cost_type"] = sum.cost_type;
  j["initial_cost"] = sum.initial_cost;
  j["final_cost"] = sum.final_cost;
  j["sesync_cost"] = sum.sesync_cost;
  j["iterations"] = sum.iterations;
  j["solve_seconds"] = sum.solve_seconds;
  j["termination"] = sum.termination;
  return j;
}

// Reads the graph and, if given, its ground truth (one 2D pose per vertex).
// The reader's decisions (EDGE2 order, repaired edges) go to stderr.
Status ReadInputs(const PoseGraphArgs& a, PoseGraph* g,
                  std::vector<Eigen::Vector3d>* truth) {
  PoseGraphReadOptions read = a.read;
  read.indefinite = a.repair_information         ? "repair"
                    : a.solver.cost == "chordal" ? "weights"
                                                 : "refuse";
  std::vector<std::string> notes;
  if (Status s = ReadPoseGraph(a.input, read, g, &notes); !s.ok()) return s;
  for (const std::string& n : notes)
    std::fprintf(stderr, "posegraph: %s\n", n.c_str());
  if (a.ground_truth.empty()) return Status::Ok();
  if (Status s = ReadGroundTruth2d(a.ground_truth, truth); !s.ok()) return s;
  if (static_cast<int>(truth->size()) != g->num_poses() || g->dimension != 2)
    return Status::InvalidInput(a.ground_truth +
                                ": needs one 2D pose per graph vertex (" +
                                std::to_string(g->num_poses()) + ")");
  return Status::Ok();
}

int RunPoseGraph(const PoseGraphArgs& a) {
  PoseGraph g;
  std::vector<Eigen::Vector3d> truth;
  Status s = ReadInputs(a, &g, &truth);
  if (!s.ok()) return ReportStatus("posegraph", s);
  const size_t real_edges = g.edges.size();
  if (a.outliers > 0)
    AddFalseLoopClosures(a.outliers, static_cast<uint64_t>(a.outlier_seed), &g);
  const PoseGraphSolver solver(a.solver);
  PoseGraphSolver::Summary sum;
  IncrementalResult inc;
  if (!a.incremental.empty()) {
    if (a.score_only)
      return ReportStatus("posegraph",
                          Status::InvalidInput("--incremental: not with "
                                               "--score-only"));
    IncrementalOptions io;
    if (a.incremental != "full") ParseWindowPoses(a.incremental, &io.window_poses);
    io.every = a.incremental_every;
    io.late_edges = a.incremental_late;
    if (s = SolveIncremental(g, a.solver, io, &inc); !s.ok())
      return ReportStatus("posegraph", s);
    const PoseGraph input = g;
    g.poses = inc.smoothed;
    sum = solver.Score(g);
    sum.initial_cost = solver.Score(input).initial_cost;
    sum.solve_seconds = inc.seconds;
    sum.iterations = 0;
    sum.init = "incremental";
  } else if (a.score_only) {
    sum = solver.Score(g);
  } else if (s = solver.Solve(&g, &sum); !s.ok()) {
    return ReportStatus("posegraph", s);
  }
  if (sum.termination == "FAILURE")
    return ReportStatus("posegraph",
                        Status::RunFailed("solver failed: " + sum.message));
  nlohmann::json cert = nlohmann::json::object();
  const bool certify =
      a.certify == "on" ||
      (a.certify == "auto" && a.solver.cost == "chordal" && g.priors.empty());
  if (certify) {
    OptimalityCertificate c;
    if (s = CertifyGlobalOptimum(g, a.certificate, &c); !s.ok())
      return ReportStatus("posegraph", s);
    cert["certified"] = c.certified;
    // JSON has no infinity: null when no tolerance up to the largest tried
    // gave a dual certificate.
    if (std::isfinite(c.suboptimality_bound))
      cert["suboptimality_bound"] = c.suboptimality_bound;
    else
      cert["suboptimality_bound"] = nullptr;
    if (std::isfinite(c.eta_used))
      cert["certificate_eta"] = c.eta_used;
    else
      cert["certificate_eta"] = nullptr;
    cert["certificate_seconds"] = c.seconds;
  }
  s = WriteFileAtomically(a.output, PoseGraphToG2o(g));
  if (!s.ok()) return ReportStatus("posegraph", s);
  nlohmann::json j = SummaryJson(sum);
  if (a.outliers > 0) j["outliers_added"] = g.edges.size() - real_edges;
  if (!truth.empty()) j["ate_m"] = AlignedAte2d(g, truth);
  j.update(cert);
  if (!a.incremental.empty()) {
    j["incremental"] = a.incremental;
    j["incremental_every"] = a.incremental_every;
    j["incremental_late"] = a.incremental_late;
    j["incremental_solves"] = inc.solves;
    j["incremental_max_parameter_blocks"] = inc.max_parameter_blocks;
    j["incremental_max_residual_blocks"] = inc.max_residual_blocks;
    j["incremental_late_edges"] = inc.late_edges;
    j["incremental_dropped_edges"] = inc.dropped_edges;
    if (!truth.empty()) {
      PoseGraph causal = g;
      causal.poses = inc.causal;
      j["causal_ate_m"] = AlignedAte2d(causal, truth);
    }
  }
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace

RunFunction AddPoseGraphCommand(CLI::App* sub) {
  auto args = std::make_shared<PoseGraphArgs>();
  AddPoseGraphOptions(sub, args.get());
  return [args]() { return RunPoseGraph(*args); };
}

}  // namespace auvslam
