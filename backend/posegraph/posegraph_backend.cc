// `posegraph`: the pipeline's Ceres smoother. Nodes are the frontend's DR
// keyframes (one per increment) in SE(2) (depth, roll and pitch stay the
// navigation filter's: they are observed directly), or with `dof: 6` in
// SE(3) with the navigation's depth, roll, pitch and heading as priors and
// the loop closures' full 6x6 covariance (Build6); factors: the DR
// increments with their covariance, loop-closure constraints (robust
// kernel), GPS/USBL position priors, LBL range factors with a shared range
// model (scale, offset), and landmark observations (landmarks with known
// ids become 2D point nodes). Batch by default (with landmarks, the graph
// so far is also re-optimised at each landmark revisit, so the final solve
// does not start from dead reckoning); `window_s` > 0 re-optimises a
// sliding window as keyframes arrive and reports the online (causal)
// estimate, the nodes leaving the window marginalised into a linear prior
// (marginalization.h; `window_marginalize`) so that each solve costs what
// the window holds, whatever the mission's length. Marginal covariances of
// the final poses (batch mode) come from the sparse Cholesky factor of the
// information matrix (marginals.h); when they are not computed the summary
// says why. Optionally the navigation errors of the heading sensor and the
// DVL (frontend/navigation_errors.h): the constant ones as one shared
// block with Gaussian priors, entering every odometry factor and heading
// reading, and the slow heading error as one value per node with
// Gauss-Markov factors between consecutive nodes (costs.h); the nodes then
// carry the true heading, psi - b(psi).
//
// `init: chordal` starts the batch solve from the chordal relaxation of the
// odometry and loop-closure edges instead of dead reckoning. `export_graph:
// FILE.g2o` writes the solved graph (the run's other outputs beside it) for
// `auvslam posegraph` and g2o: VERTEX_SE2 per node at the solution, EDGE_SE2
// per odometry increment and loop closure (information = the inverse of
// the covariance the factor used), EDGE_PRIOR_SE2 per heading reading
// (measurement [0, 0, yaw], information diag(0, 0, 1/sigma^2)) and per
// position fix (measurement [x, y, 0], information the fix's over x, y and
// a zero heading row), then FIX 0; with dof 6 VERTEX_SE3:QUAT,
// EDGE_SE3:QUAT and EDGE_SE3_PRIOR (PARAMS_SE3OFFSET 0, the identity) for
// the same factors. The file's geodesic chi^2 is 2x the
// smoother's final cost without a kernel; with one, the file holds the
// edges as they are (g2o has no kernel field) and `auvslam posegraph
// --robust KERNEL [--robust-scale S]` applies it again to the same edges
// (every non-consecutive edge, which a loop closure between consecutive
// keyframes would not be). LBL ranges, landmarks, the navigation-error
// states and window mode have no g2o form: export_graph refuses them,
// naming the key that turns them off.
#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "backend/backend.h"
#include "backend/posegraph/costs.h"
#include "backend/posegraph/initialization.h"
#include "backend/posegraph/marginalization.h"
#include "backend/posegraph/marginals.h"
#include "backend/posegraph/pose_graph_solver.h"
#include "datasets/config_binder.h"
#include "datasets/number_format.h"
#include "datasets/pose_layout.h"
#include "filters/kalman.h"
#include "frontend/backend_common.h"
#include "frontend/navigation_errors.h"

namespace auvslam {
namespace {

// Whether a path names a file inside the directory it is relative to: not
// absolute, no ".." component.
bool PathStaysInside(const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

struct PoseGraphBackendOptions {
  std::string robust =
      "cauchy";  // kernel on loop closures: none | huber | cauchy | dcs
  double robust_scale = 0;    // 0: sqrt(chi2_0.95(3)) (DCS: phi = 1)
  bool use_fixes = true;      // GPS/USBL position priors
  // Batch mode: a chi-square gate on the fixes' residuals (probability;
  // 0: none, every fix used): a fix whose residual at the solution exceeds
  // the chi2(2) quantile is left out and the graph solved again without it,
  // for fixes with outliers their stated covariance does not cover (USBL
  // multipath, wrong bearings); fused-dr's gate_prob (0.999) on its
  // innovations. 0 by default.
  double fix_gate_prob = 0;
  bool use_lbl = true;        // LBL range factors
  bool use_landmarks = true;  // landmark observations with known ids
  // Absolute heading priors on every node where an attitude sensor
  // observes the heading (the navigation filter's yaw and its std, floored).
  bool use_heading = true;
  double heading_min_std_deg = 0.1;
  double constraint_time_tolerance_s =
      1.0;  // a constraint end must be this close to a node
  int max_iterations =
      500;  // Levenberg-Marquardt iterations of the batch solve
  double range_scale_std = 0.02;  // prior std of the shared range scale
  double range_bias_std_m = 2.0;  // prior std of the shared range offset
  // The LBL beacons' own errors as graph variables (batch mode; 0: not
  // modelled), as fused-dr's: each beacon's survey error one 2-vector, its
  // slowly varying range error one value per range (a Gauss-Markov chain
  // over that beacon's ranges).
  BeaconErrorOptions beacons;
  // Multiplies the odometry increments' covariance (1: as stated; for logs
  // whose stated odometry noise is a placeholder, e.g. GOATS's converter).
  double odometry_cov_scale = 1.0;
  // Marginal covariances of the final poses (batch mode only: the online
  // estimate of window mode has no joint factorisation, and the summary
  // says they are absent).
  bool covariances = true;
  // cholmod: the sparse Cholesky factor (marginals.h); ceres:
  // ceres::Covariance, sparse QR (the reference; far slower past a few
  // thousand nodes: docs/BENCHMARKS.md "Pose marginals (CHOLMOD)").
  std::string covariance_algorithm = "cholmod";
  // Limits, 0: none. Above either the covariances are skipped and the
  // summary says so (counters covariances_skipped_max_nodes /
  // covariances_skipped_factor_limit, and the message): the node count, and
  // the nonzeros of the Cholesky factor (cholmod; about 24 bytes each, so
  // the default is about 2.4 GB; known before it is allocated).
  int covariance_max_nodes = 0;
  int64_t covariance_max_factor_nonzeros = 100000000;
  double window_s = 0;    // > 0: sliding-window (online) mode, window length
  int window_every = 10;  // re-optimise every this many keyframes
  // Window mode: the nodes leaving the window (older than window_s at a
  // solve) are marginalised into a linear prior on the blocks they share
  // factors with (the Schur complement, marginalization.h; Sibley et al.
  // 2010 §3, Leutenegger et al. 2015 §IV.B), so each solve costs what its
  // window holds. false: the old nodes are held at their estimates instead
  // (their information is lost). A loop closure that reaches a node already
  // marginalised holds that node at its estimate, its marginal covariance
  // from the window it left added to the constraint's (correlations
  // dropped); one whose both ends are marginalised when it arrives is not
  // used (counter window_loop_closures_dropped).
  bool window_marginalize = true;
  // Window mode's trajectory: causal (each keyframe as known at its own
  // time: the solve that had it as the newest node, else its dead
  // reckoning from the estimate before it) or
  // smoothed (each node's estimate when it left the window, the last
  // window's for the rest, after a final window solve).
  std::string window_report = "causal";
  // Batch mode with landmarks: when a landmark is seen again after at least
  // this long unseen (a revisit), the graph so far is re-optimised before
  // the next keyframe, so that the final solve starts near its optimum and
  // new nodes are chained from a corrected pose, not from dead reckoning
  // (one solve from dead reckoning can stop in a local minimum on a long
  // run: docs/BENCHMARKS.md, Victoria Park). <= 0: one solve at the end.
  double landmark_revisit_solve_s = 60.0;  // s
  // The navigation errors as graph variables (keys as in dr; all 0: none).
  // In window mode each window re-estimates the shared errors from its own
  // factors and their prior.
  NavigationErrorOptions errors;
  // The start of the batch solve: dr (the nodes as dead reckoning chained
  // them) or chordal (the chordal relaxation of the odometry and
  // loop-closure edges, Carlone et al. 2015, anchored at the start pose;
  // landmarks re-initialised from it). Window solves always start from the
  // previous estimate.
  std::string init = "dr";
  // The solved graph as g2o (empty: none): a path inside the run's output
  // directory (relative, no ".."), ending in .g2o. VERTEX_SE2 = the solution,
  // EDGE_SE2 = the odometry and loop closures with their information,
  // EDGE_PRIOR_SE2 = the heading priors and the position fixes, FIX 0 (the
  // start). The robust kernel of the loop closures is a solve option, not
  // part of the file: `auvslam posegraph --robust KERNEL` applies it again.
  // Refused with factors g2o cannot carry: navigation errors, window mode,
  // and (when the run has them) LBL ranges and landmarks.
  std::string export_graph;
  // The nodes' degrees of freedom: 3 (SE(2); depth, roll and pitch stay the
  // navigation filter's) or 6 (SE(3): the navigation's depth, roll, pitch
  // and heading as priors on each node, the DR increments and the loop
  // closures as 6-DOF relative poses, each loop closure with its full 6x6
  // covariance). Refused with factors that have no 3D form here: LBL
  // ranges, landmarks, the navigation-error states, window mode. No
  // marginal covariances (covariance.csv) in 6 DOF.
  int dof = 3;
  // dof 6: std of the navigation's roll and pitch (deg), their priors'.
  double roll_pitch_std_deg = 0.1;
  template <class B>
  void Bind(B& b) {
    b.Field("robust", &robust);
    b.Field("robust_scale", &robust_scale);
    b.Field("use_fixes", &use_fixes);
    b.Field("fix_gate_prob", &fix_gate_prob);
    b.Check(fix_gate_prob == 0 || (fix_gate_prob >= 0.9 && fix_gate_prob < 1),
            "fix_gate_prob", "expected 0 (no gate) or in [0.9, 1)");
    b.Field("use_lbl", &use_lbl);
    b.Field("use_landmarks", &use_landmarks);
    b.Field("use_heading", &use_heading);
    b.Field("heading_min_std_deg", &heading_min_std_deg);
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Field("max_iterations", &max_iterations);
    b.Field("range_scale_std", &range_scale_std);
    b.Field("range_bias_std_m", &range_bias_std_m);
    beacons.Bind(b);
    b.Field("odometry_cov_scale", &odometry_cov_scale);
    b.Field("covariances", &covariances);
    b.Field("covariance_algorithm", &covariance_algorithm);
    b.Field("covariance_max_nodes", &covariance_max_nodes);
    b.Field("covariance_max_factor_nonzeros", &covariance_max_factor_nonzeros);
    b.Field("window_s", &window_s);
    b.Field("window_every", &window_every);
    b.Field("window_marginalize", &window_marginalize);
    b.Field("window_report", &window_report);
    b.Field("landmark_revisit_solve_s", &landmark_revisit_solve_s);
    errors.Bind(b);
    errors.BindDvlVelocity(b);
    b.Check(window_s <= 0 || errors.dvl_gm_std_mps == 0, "window_s",
            "window mode has no DVL velocity-error states (dvl_gm_std_mps); "
            "set it to 0");
    b.Field("init", &init);
    b.Field("export_graph", &export_graph);
    b.Field("dof", &dof);
    b.Field("roll_pitch_std_deg", &roll_pitch_std_deg);
    CheckRobustKernel(b, robust, "robust");
    b.Check(covariance_algorithm == "cholmod" || covariance_algorithm == "ceres",
            "covariance_algorithm", "expected cholmod or ceres");
    b.Check(covariance_max_nodes >= 0, "covariance_max_nodes", "must be >= 0");
    b.Check(covariance_max_factor_nonzeros >= 0,
            "covariance_max_factor_nonzeros", "must be >= 0");
    b.Check(dof == 3 || dof == 6, "dof", "expected 3 or 6");
    b.Check(dof == 3 || window_s <= 0, "dof",
            "6 has no window mode (window_s > 0)");
    b.Check(dof == 3 || !errors.any(), "dof",
            "6 has no navigation-error states; set them to 0");
    b.Check(roll_pitch_std_deg > 0, "roll_pitch_std_deg", "must be > 0");
    b.Check(init == "dr" || init == "chordal", "init",
            "expected dr or chordal");
    b.Check(export_graph.empty() ||
                (export_graph.size() > 4 &&
                 export_graph.compare(export_graph.size() - 4, 4, ".g2o") ==
                     0),
            "export_graph", "expected a file name ending in .g2o");
    b.Check(export_graph.empty() || PathStaysInside(export_graph),
            "export_graph",
            "expected a path inside the run's output directory (relative, "
            "no '..'), so that every run of a compare or sweep has its own");
    b.Check(init == "dr" || window_s <= 0, "init",
            "window mode (window_s > 0) starts each window from the "
            "previous one");
    b.Check(fix_gate_prob == 0 || (window_s <= 0 && dof == 3),
            "fix_gate_prob",
            "the gate re-solves the batch graph: set it to 0 with window "
            "mode (window_s > 0) or dof 6");
    b.Check(window_s <= 0 || !beacons.any(),
            "window_s",
            "window mode has no beacon-error states (beacon_position_std_m, "
            "beacon_range_gm_std_m); set them to 0");
    b.Check(export_graph.empty() || window_s <= 0, "export_graph",
            "window mode (window_s > 0) has no one solved graph to export");
    b.Check(export_graph.empty() || !errors.any(), "export_graph",
            "the navigation-error states have no g2o form; export without "
            "them");
    b.Check(odometry_cov_scale > 0, "odometry_cov_scale", "must be > 0");
    b.Check(max_iterations >= 1, "max_iterations", "must be >= 1");
    b.Check(window_s >= 0, "window_s", "must be >= 0");
    b.Check(window_every >= 1, "window_every", "must be >= 1");
    b.Check(window_report == "causal" || window_report == "smoothed",
            "window_report", "expected causal or smoothed");
  }
};

class PoseGraphBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    manifest_ = &c.manifest();
    planar_ = c.manifest().world_frame == "planar";
    threads_ = c.threads;
    Node n;
    n.t = c.start.t;
    n.x = {c.start.position_m.x(), c.start.position_m.y(), c.start.rpy_rad(2)};
    n.z = c.start.position_m.z();
    n.rp = c.start.rpy_rad.head<2>();
    n.psi = c.start.rpy_rad(2);
    nodes_.push_back(n);
    online_.push_back(n.x);
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    if (Status s = CheckSupported(); !s.ok()) return s;
    const bool window = o_.window_s > 0;
    // Window mode: a last window over the keyframes since the last solve;
    // the whole graph below is built for its counts only, not solved.
    if (window && last_window_size_ != nodes_.size()) SolveWindow();
    auto built = std::make_unique<FactorGraph>();
    PoseGraph graph;  // the same factors as g2o (chordal start, export)
    record_ = &graph;
    if (o_.dof == 6) {
      for (Node& n : nodes_) SetPose6(Pose3(n), &n);
      Build6(built.get());
    } else {
      Build(0, built.get());
    }
    record_ = nullptr;
    if (Status s = CheckExportable(); !s.ok()) return s;
    const bool has_factors = built->num_factors() > 0;
    if (o_.init == "chordal" && has_factors) {
      if (Status s = ChordalStart(&graph); !s.ok()) return s;
    }
    PoseGraphSolver::Summary solve;
    if (has_factors && !window) Solver().Solve(built.get(), &solve);
    if (has_factors && !window && o_.fix_gate_prob > 0)
      GateFixes(&built, &graph, &solve);
    FactorGraph& factors = *built;
    if (o_.dof == 6)
      for (Node& n : nodes_) SetPlanar(Pose6(n), &n);
    std::vector<std::optional<Eigen::Matrix3d>> cov(nodes_.size());
    BackendSummary& summary = result->summary;
    if (o_.window_s <= 0 && has_factors) ReportBatchSolve(solve, &summary);
    summary.counters["covariances_computed"] = 0;
    if (o_.covariances && has_factors)
      Covariances(factors.problem(), &cov, &summary);
    for (size_t k = 0; k < nodes_.size(); ++k)
      result->trajectory.push_back(FinalPose(k, cov[k]));
    ReportCounts(&summary);
    if (window) {
      ReportWindow(&summary);
      result->files.push_back({"window_solves.csv", window_csv_});
    }
    if (has_factors && !window && solve.termination == "FAILURE") {
      return Status::RunFailed("Ceres failed: " + solve.message);
    }
    if (!o_.export_graph.empty()) {
      for (size_t k = 0; k < nodes_.size(); ++k)
        graph.poses[k] =
            o_.dof == 6
                ? Pose6(nodes_[k])
                : FromSE2(nodes_[k].x[0], nodes_[k].x[1], nodes_[k].x[2]);
      result->files.push_back({o_.export_graph, PoseGraphToG2o(graph)});
    }
    return Status::Ok();
  }

 private:
  struct Node {
    Time t;
    std::array<double, 3> x;  // x, y, yaw (optimised)
    double z = 0;
    double z_std = 0;  // std of the depth reading (0: none)
    Eigen::Vector2d rp = Eigen::Vector2d::Zero();
    double yaw_obs = 0, yaw_std = 0;  // absolute heading observed (std 0: not)
    // dof 6: the pose (optimised), position and Eigen quaternion [x y z w].
    std::array<double, 3> t3 = {0, 0, 0};
    std::array<double, 4> q = {0, 0, 0, 1};
    // The sensor heading (the reading, else chained from the increments)
    // and the slow heading error g there (optimised, with heading_gm_*).
    double psi = 0, g = 0;
    // The DVL's slow velocity error at the node (body frame, m/s;
    // optimised, with dvl_gm_*).
    std::array<double, 2> v = {0, 0};
  };
  struct Odo {
    int from, to;
    Eigen::Vector3d delta;
    Eigen::Matrix3d cov;
    SE3 rel3;  // dof 6: the increment between the nodes' DR poses in 3D
  };
  struct Landmark {
    std::array<double, 2> p;
    Time last_seen;
  };
  struct LandmarkObs {
    int node;
    int64_t id;
    Eigen::Vector2d z;
    Eigen::Matrix2d cov;
  };
  struct Stats {
    int loops = 0, loops_skipped = 0, fixes = 0, ranges = 0, landmark_obs = 0;
  };

  void Handle(const OdometryIncrement& inc) {
    const PlanarIncrement& d = inc.increment;
    if (d.t_to <= nodes_.back().t) return;
    if (revisit_pending_) SolveSoFar();
    Node n;
    n.t = d.t_to;
    const Node& prev = nodes_.back();
    const SE2 pose = SE2(prev.x[0], prev.x[1], prev.x[2]) *
                     d.delta;  // DR guess from the latest estimate
    n.x = {pose.x(), pose.y(), pose.yaw()};
    n.z = inc.depth_m;
    n.z_std = inc.depth_std_m;
    n.rp = inc.rpy_rad.head<2>();
    n.yaw_obs = inc.rpy_rad(2);
    n.yaw_std = inc.yaw_std_rad;
    n.psi = n.yaw_std > 0 ? n.yaw_obs : WrapAngle(prev.psi + d.delta.yaw());
    Odo od;
    od.from = static_cast<int>(nodes_.size()) - 1;
    od.to = od.from + 1;
    od.delta = Eigen::Vector3d(d.delta.x(), d.delta.y(), d.delta.yaw());
    od.cov = o_.odometry_cov_scale * d.Se2Covariance() +
             Eigen::Matrix3d::Identity() * 1e-12;
    od.rel3 = Pose3(prev).inverse() * Pose3(n);
    nodes_.push_back(n);
    odometry_.push_back(od);
    online_.push_back(n.x);
    if (o_.window_s > 0 &&
        nodes_.size() % static_cast<size_t>(o_.window_every) == 0)
      SolveWindow();
  }
  void Handle(const PositionFixRecord& f) {
    if (o_.use_fixes)
      fixes_.emplace_back(static_cast<int>(nodes_.size()) - 1, f);
  }
  void Handle(const LblRangeRecord& r) {
    if (o_.use_lbl)
      ranges_.emplace_back(static_cast<int>(nodes_.size()) - 1, r);
  }
  void Handle(const LandmarkObservation& l) {
    if (!o_.use_landmarks) return;
    if (l.landmark_id < 0) {  // association is the frontend's or the EKF's job;
                              // unknown ids are not used here
      ++unassociated_;
      return;
    }
    const int node = static_cast<int>(nodes_.size()) - 1;
    auto it = landmarks_.find(l.landmark_id);
    if (it == landmarks_.end()) {  // initialise from the first sighting
      const Node& n = nodes_[node];
      const Eigen::Vector2d w = SE2(n.x[0], n.x[1], n.x[2]) * l.position_body_m;
      landmarks_[l.landmark_id] = Landmark{{w.x(), w.y()}, l.t};
    } else {
      if (o_.window_s <= 0 && o_.landmark_revisit_solve_s > 0 &&
          (l.t - it->second.last_seen).seconds() >= o_.landmark_revisit_solve_s)
        revisit_pending_ = true;
      it->second.last_seen = l.t;
    }
    landmark_obs_.push_back(
        {node, l.landmark_id, l.position_body_m, l.covariance_m2});
  }
  void Handle(const LoopConstraint& c) {
    open_loops_.push_back(constraints_.size());
    constraints_.push_back(c);
  }
  // Raw sonar data reaches the smoother only through the frontend's
  // constraints.
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}

  int NearestNode(Time t) const {
    auto it = std::lower_bound(nodes_.begin(), nodes_.end(), t,
                               [](const Node& n, Time v) { return n.t < v; });
    int best = -1;
    double bd = o_.constraint_time_tolerance_s;
    for (auto c : {it, it == nodes_.begin() ? it : it - 1}) {
      if (c == nodes_.end()) continue;
      const double dt = std::abs((c->t - t).seconds());
      if (dt <= bd) {
        bd = dt;
        best = static_cast<int>(c - nodes_.begin());
      }
    }
    return best;
  }

  // export_graph with factors g2o has no form for, named with their key.
  Status CheckExportable() const {
    if (o_.export_graph.empty()) return Status::Ok();
    auto refuse = [](const std::string& what, const char* key) {
      return Status::InvalidInput(
          std::string("backends.posegraph.export_graph: ") + what +
          " have no g2o form; set " + key + ": false to export without them");
    };
    if (stats_.ranges > 0)
      return refuse(std::to_string(stats_.ranges) + " LBL range factors",
                    "use_lbl");
    if (stats_.landmark_obs > 0)
      return refuse(
          std::to_string(stats_.landmark_obs) + " landmark observations",
          "use_landmarks");
    return Status::Ok();
  }

  // The chordal start (Carlone et al. 2015, ICRA, Sec. III): the relaxation
  // of the odometry and loop-closure edges (priors play no part), rotated
  // and shifted so that node 0 keeps the start pose; landmarks again from
  // their first sighting.
  Status ChordalStart(PoseGraph* graph) {
    PoseGraph g = *graph;
    if (Status s = ChordalInitialize(&g); !s.ok()) return s;
    if (o_.dof == 6) {
      const SE3 anchor = Pose6(nodes_[0]);
      for (size_t k = 1; k < nodes_.size(); ++k)
        SetPose6(anchor * g.poses[k], &nodes_[k]);
      return Status::Ok();
    }
    const Node& n0 = nodes_[0];
    const SE3 anchor = FromSE2(n0.x[0], n0.x[1], n0.x[2]);
    for (size_t k = 1; k < nodes_.size(); ++k) {
      const SE3 p = anchor * g.poses[k];
      nodes_[k].x = {p.translation().x(), p.translation().y(), Yaw(p)};
    }
    std::map<int64_t, bool> seen;
    for (const LandmarkObs& ob : landmark_obs_) {
      if (seen[ob.id]) continue;
      seen[ob.id] = true;
      const Node& n = nodes_[ob.node];
      const Eigen::Vector2d w = SE2(n.x[0], n.x[1], n.x[2]) * ob.z;
      landmarks_[ob.id].p = {w.x(), w.y()};
    }
    return Status::Ok();
  }

  // dof 6 with factors it has no 3D form for, named with their key.
  Status CheckSupported() const {
    if (o_.dof == 3) return Status::Ok();
    auto refuse = [](const std::string& what, const char* key) {
      return Status::InvalidInput(
          std::string("backends.posegraph.dof: 6 has no 3D form of ") + what +
          "; set " + key + ": false to use dof 6 without them");
    };
    if (!ranges_.empty())
      return refuse(std::to_string(ranges_.size()) + " LBL ranges", "use_lbl");
    if (!landmark_obs_.empty())
      return refuse(std::to_string(landmark_obs_.size()) +
                        " landmark observations",
                    "use_landmarks");
    return Status::Ok();
  }

  // A node's pose in 3D: the planar estimate with the navigation's depth,
  // roll and pitch; the dof-6 estimate; and back.
  static SE3 Pose3(const Node& n) {
    return SE3::FromRollPitchYaw(Eigen::Vector3d(n.x[0], n.x[1], n.z),
                                 n.rp(0), n.rp(1), n.x[2]);
  }
  static SE3 Pose6(const Node& n) {
    return SE3(Eigen::Quaterniond(n.q[3], n.q[0], n.q[1], n.q[2]),
               Eigen::Vector3d(n.t3[0], n.t3[1], n.t3[2]));
  }
  static void SetPose6(const SE3& p, Node* n) {
    const Eigen::Quaterniond& q = p.quaternion();
    n->t3 = {p.translation().x(), p.translation().y(), p.translation().z()};
    n->q = {q.x(), q.y(), q.z(), q.w()};
  }
  static void SetPlanar(const SE3& p, Node* n) {
    const Eigen::Vector3d rpy = RollPitchYawFromQuaternion(p.quaternion());
    n->x = {p.translation().x(), p.translation().y(), rpy(2)};
    n->z = p.translation().z();
    n->rp = rpy.head<2>();
  }

  // dof 6: the z, roll and pitch of a DR increment (which the depth and
  // attitude priors observe) and those of a loop closure that leaves them
  // unobserved (variance 0, a 2D constraint) get these loose stds, so that
  // every edge's information is positive definite.
  static constexpr double kLooseStdM = 10.0, kLooseStdRad = 1.0;

  // The information of a 6-DOF edge over g2o's error [t, q_vec] from a
  // covariance over [x, y, z, roll, pitch, yaw]: q_vec ~ theta / 2, so
  // Omega = D C^-1 D with D = diag(1, 1, 1, 2, 2, 2) (small angles).
  static Eigen::Matrix<double, 6, 6> Information6(
      const Eigen::Matrix<double, 6, 6>& cov) {
    Eigen::Matrix<double, 6, 1> d;
    d << 1, 1, 1, 2, 2, 2;
    return d.asDiagonal() * cov.inverse() * d.asDiagonal();
  }

  // The 6-DOF graph (dof 6, batch only): per DR increment an SE(3) edge
  // between the nodes' DR poses, its x, y, yaw covariance the increment's
  // (the increment's level frame taken as the node's body frame: small roll
  // and pitch); per node an attitude prior (roll and pitch at
  // roll_pitch_std_deg; from node 1 on the heading reading as in dof 3;
  // error in the body frame of the reading) and, from node 1 on, a depth
  // prior (the depth reading, its std); loop closures with their 6x6
  // covariance; position fixes on x, y. Node 0's position is held; its
  // attitude is free where heading priors follow, as in dof 3.
  void Build6(FactorGraph* factors) {
    stats_ = Stats();
    if (record_) {
      *record_ = PoseGraph();
      record_->dimension = 3;
      for (const Node& n : nodes_) record_->poses.push_back(Pose6(n));
      record_->has_vertex.assign(nodes_.size(), true);
    }
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    auto edge = [&](int i, int j, const SE3& m, const Mat6& info,
                    ceres::LossFunction* loss) {
      if (record_) {
        PoseGraphEdge e;
        e.i = i;
        e.j = j;
        e.measurement = m;
        e.information = info;
        record_->edges.push_back(e);
      }
      factors->Add(NewGeodesic3dCost(m, info), loss,
                   {nodes_[i].t3.data(), nodes_[i].q.data(),
                    nodes_[j].t3.data(), nodes_[j].q.data()});
    };
    auto prior = [&](int i, const SE3& m, const Mat6& info) {
      if (record_) {
        PoseGraphPrior p;
        p.i = i;
        p.measurement = m;
        p.information = info;
        record_->priors.push_back(p);
      }
      factors->Add(NewPosePrior3dCost(m, info), nullptr,
                   {nodes_[i].t3.data(), nodes_[i].q.data()});
    };
    for (const Odo& od : odometry_) {
      Mat6 cov = Mat6::Zero();
      const auto& idx = kPose6XyYaw;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) cov(idx[i], idx[j]) = od.cov(i, j);
      cov(2, 2) = kLooseStdM * kLooseStdM;
      cov(3, 3) = cov(4, 4) = kLooseStdRad * kLooseStdRad;
      edge(od.from, od.to, od.rel3, Information6(cov), nullptr);
    }
    const double rp_sigma = o_.roll_pitch_std_deg * M_PI / 180;
    const double yaw_floor = o_.heading_min_std_deg * M_PI / 180;
    for (size_t k = 0; k < nodes_.size(); ++k) {
      const Node& n = nodes_[k];
      const int i = static_cast<int>(k);
      if (k > 0 && n.z_std > 0) {
        Mat6 info = Mat6::Zero();
        info(2, 2) = 1 / (n.z_std * n.z_std);
        prior(i, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, n.z)),
              info);
      }
      const bool heading = k > 0 && o_.use_heading && n.yaw_std > 0;
      Mat6 info = Mat6::Zero();
      info(3, 3) = info(4, 4) = 4 / (rp_sigma * rp_sigma);
      if (heading) {
        const double sigma = std::max(n.yaw_std, yaw_floor);
        info(5, 5) = 4 / (sigma * sigma);
      }
      // Without a heading reading the frame's yaw is the DR one (its row
      // has no weight).
      prior(i,
            SE3::FromRollPitchYaw(Eigen::Vector3d::Zero(), n.rp(0), n.rp(1),
                                  heading ? n.yaw_obs : n.x[2]),
            info);
    }
    for (const LoopConstraint& lc : constraints_) {
      if (lc.t_to > nodes_.back().t) continue;  // as AddLoopClosures
      const int a = NearestNode(lc.t_from), b = NearestNode(lc.t_to);
      if (a < 0 || b < 0 || a == b) {
        ++stats_.loops_skipped;
        continue;
      }
      Mat6 cov = lc.covariance;
      for (int r = 2; r < 5; ++r) {
        if (cov(r, r) > 0) continue;
        cov.row(r).setZero();
        cov.col(r).setZero();
        cov(r, r) = r == 2 ? kLooseStdM * kLooseStdM
                           : kLooseStdRad * kLooseStdRad;
      }
      const SE3 m = SE3::FromRollPitchYaw(lc.relative.head<3>(),
                                          lc.relative(3), lc.relative(4),
                                          lc.relative(5));
      edge(a, b, m, Information6(cov),
           factors->Kernel(o_.robust, o_.robust_scale, 6));
      ++stats_.loops;
    }
    for (const auto& [k, f] : fixes_) {
      Mat6 info = Mat6::Zero();
      info.topLeftCorner<2, 2>() =
          f.covariance_m2.topLeftCorner<2, 2>().inverse();
      prior(k,
            SE3(Eigen::Quaterniond::Identity(),
                Eigen::Vector3d(f.position_m.x(), f.position_m.y(), 0)),
            info);
      ++stats_.fixes;
    }
    ceres::Manifold* quaternion =
        factors->Own(std::make_unique<ceres::EigenQuaternionManifold>());
    for (Node& n : nodes_)
      if (factors->HasBlock(n.q.data())) factors->SetManifold(n.q.data(), quaternion);
    Node& n0 = nodes_[0];
    if (!factors->HasBlock(n0.t3.data())) return;
    factors->SetConstant(n0.t3.data());
    // As in dof 3: the start's attitude is free where heading priors follow.
    if (!(o_.use_heading && nodes_.size() > 1 && nodes_[1].yaw_std > 0))
      factors->SetConstant(n0.q.data());
  }

  // While Build records (Finish): the edge i -> j, or the prior on node i,
  // in the g2o graph.
  void RecordEdge(int i, int j, const Eigen::Vector3d& m,
                  const Eigen::Matrix3d& info) {
    if (!record_) return;
    PoseGraphEdge e;
    e.i = i;
    e.j = j;
    e.measurement = FromSE2(m(0), m(1), m(2));
    e.information = info;
    record_->edges.push_back(e);
  }
  void RecordPrior(int i, const Eigen::Vector3d& m,
                   const Eigen::Matrix3d& info) {
    if (!record_) return;
    PoseGraphPrior p;
    p.i = i;
    p.measurement = FromSE2(m(0), m(1), m(2));
    p.information = info;
    record_->priors.push_back(p);
  }

  // Adds every factor that touches a node >= lo; nodes below lo that appear
  // are held constant (the window's boundary). Node 0's position is always
  // constant: the start position is known and the same for every backend.
  void Build(int lo, FactorGraph* factors) {
    stats_ = Stats();
    if (record_) {
      *record_ = PoseGraph();
      record_->dimension = 2;
      record_->poses.resize(nodes_.size());
      for (size_t k = 0; k < nodes_.size(); ++k)
        record_->poses[k] =
            FromSE2(nodes_[k].x[0], nodes_[k].x[1], nodes_[k].x[2]);
      record_->has_vertex.assign(nodes_.size(), true);
    }
    AddOdometry(lo, factors);
    if (o_.use_heading) AddHeadingPriors(lo, factors);
    if (o_.errors.any()) AddNavigationErrorPriors(lo, factors);
    AddLoopClosures(lo, factors);
    AddFixes(lo, factors);
    AddRanges(lo, factors);
    AddLandmarkObservations(lo, factors);
    HoldBoundary(lo, factors);
  }

  void AddOdometry(int lo, FactorGraph* factors) {
    for (const Odo& od : odometry_) {
      if (od.from < lo && od.to < lo) continue;
      AddOdometryFactor(od, factors);
    }
  }
  void AddOdometryFactor(const Odo& od, FactorGraph* factors) {
    const bool slow = o_.errors.heading_gm_std_deg > 0;
    Node &a = nodes_[od.from], &b = nodes_[od.to];
    RecordEdge(od.from, od.to, od.delta, od.cov.inverse());
    if (!o_.errors.any()) {
      factors->Add(NewGeodesic2dCost(od.delta, od.cov.inverse()), nullptr,
                   {a.x.data(), b.x.data()});
      return;
    }
    const bool velocity = o_.errors.dvl_gm_std_mps > 0;
    std::vector<double*> blocks = {a.x.data(), b.x.data(), nav_.data()};
    if (slow) blocks.insert(blocks.end(), {&a.g, &b.g});
    if (velocity) blocks.push_back(a.v.data());
    factors->Add(
        NewNavigationOdometry2dCost(
            od.delta, od.cov.inverse(), NavigationErrorDraw::Basis(a.psi),
            NavigationErrorDraw::Basis(b.psi), slow,
            velocity ? std::max((b.t - a.t).seconds(), 0.0) : -1.0),
        nullptr, blocks);
  }

  // The priors of the navigation errors: N(0, std^2) on the shared block
  // (entries of std 0 held at 0), and on the slow error g of the first
  // node N(0, sigma^2), then g_{k+1} - phi g_k ~ N(0, sigma^2 (1 - phi^2)).
  void AddNavigationErrorPriors(int lo, FactorGraph* factors) {
    const NavigationErrorOptions& e = o_.errors;
    const double deg = M_PI / 180;
    if (!AddNavigationErrorPrior(factors)) return;
    if (e.dvl_gm_std_mps > 0 && lo == 0) {
      // v_0 ~ N(0, sigma^2 I), then v_{k+1} - phi v_k ~ N(0, sigma^2 (1 -
      // phi^2) I) (batch mode only: refused with window_s).
      const double sv = e.dvl_gm_std_mps;
      factors->Add(NewZeroMeanPrior2Cost(sv), nullptr, {nodes_[0].v.data()});
      for (size_t k = 1; k < nodes_.size(); ++k) {
        const double dt = (nodes_[k].t - nodes_[k - 1].t).seconds();
        factors->Add(
            NewGaussMarkov2Cost(std::exp(-std::max(dt, 0.0) / e.dvl_gm_tau_s),
                                sv),
            nullptr, {nodes_[k - 1].v.data(), nodes_[k].v.data()});
      }
    }
    if (!(e.heading_gm_std_deg > 0)) return;
    const double sg = e.heading_gm_std_deg * deg;
    if (lo == 0) factors->Add(NewScalarPrior(sg), nullptr, {&nodes_[0].g});
    for (size_t k = std::max(1, lo); k < nodes_.size(); ++k) {
      const double dt = (nodes_[k].t - nodes_[k - 1].t).seconds();
      factors->Add(NewGaussMarkovCost(std::exp(-dt / e.heading_gm_tau_s), sg),
                   nullptr, {&nodes_[k - 1].g, &nodes_[k].g});
    }
    for (int k = 0; k < std::min<int>(lo, static_cast<int>(nodes_.size())); ++k)
      if (factors->HasBlock(&nodes_[k].g)) factors->SetConstant(&nodes_[k].g);
  }

  // The prior on the shared navigation-error block (entries of std 0 held
  // at 0), when a factor uses the block; false when none does.
  bool AddNavigationErrorPrior(FactorGraph* factors) {
    const NavigationErrorOptions& e = o_.errors;
    const double deg = M_PI / 180;
    const std::array<double, 6> sigma = {
        e.heading_bias_std_deg * deg,      e.compass_deviation_std_deg * deg,
        e.compass_deviation_std_deg * deg, e.compass_deviation_std_deg * deg,
        e.compass_deviation_std_deg * deg, e.dvl_scale_std};
    if (!factors->HasBlock(nav_.data())) return false;
    factors->Add(NewNavigationErrorPrior(sigma), nullptr, {nav_.data()});
    std::vector<int> fixed;
    for (int i = 0; i < 6; ++i)
      if (!(sigma[i] > 0)) fixed.push_back(i);
    if (fixed.size() == 6) {
      factors->SetConstant(nav_.data());
    } else if (!fixed.empty()) {
      // One manifold for the run: a window's marginalisation prior keeps it.
      if (!nav_manifold_)
        nav_manifold_ = std::make_unique<ceres::SubsetManifold>(6, fixed);
      factors->SetManifold(nav_.data(), nav_manifold_.get());
    }
    return true;
  }

  void AddHeadingPriors(int lo, FactorGraph* factors) {
    for (size_t k = std::max(1, lo); k < nodes_.size(); ++k)
      AddHeadingPrior(static_cast<int>(k), factors);
  }
  void AddHeadingPrior(int k, FactorGraph* factors) {
    const double floor = o_.heading_min_std_deg * M_PI / 180;
    const bool slow = o_.errors.heading_gm_std_deg > 0;
    Node& n = nodes_[k];
    if (!(n.yaw_std > 0)) return;
    const double sigma = std::max(n.yaw_std, floor);
    if (!o_.errors.any()) {
      // g2o: the prior's x, y rows are zero (heading only).
      RecordPrior(k, Eigen::Vector3d(0, 0, n.yaw_obs),
                  Eigen::Vector3d(0, 0, 1 / (sigma * sigma)).asDiagonal());
      factors->Add(NewHeadingPrior2dCost(n.yaw_obs, sigma), nullptr,
                   {n.x.data()});
      return;
    }
    std::vector<double*> blocks = {n.x.data(), nav_.data()};
    if (slow) blocks.push_back(&n.g);
    factors->Add(
        NewNavigationHeading2dCost(n.yaw_obs, sigma,
                                   NavigationErrorDraw::Basis(n.yaw_obs), slow),
        nullptr, blocks);
  }

  void AddLoopClosures(int lo, FactorGraph* factors) {
    for (const LoopConstraint& lc : constraints_) {
      if (lc.t_to > nodes_.back().t) continue;  // not arrived yet (online mode)
      const int a = NearestNode(lc.t_from), b = NearestNode(lc.t_to);
      if (a < 0 || b < 0 || a == b) {
        ++stats_.loops_skipped;
        continue;
      }
      if (a < lo && b < lo) continue;
      const Eigen::Matrix3d cov = lc.XyYawCovariance();
      const Eigen::Vector3d m = lc.XyYaw();
      RecordEdge(a, b, m, cov.inverse());
      factors->Add(NewGeodesic2dCost(m, cov.inverse()),
                   factors->Kernel(o_.robust, o_.robust_scale, 3),
                   {nodes_[a].x.data(), nodes_[b].x.data()});
      ++stats_.loops;
    }
  }

  void AddFixes(int lo, FactorGraph* factors) {
    for (size_t i = 0; i < fixes_.size(); ++i) {
      const auto& [k, f] = fixes_[i];
      if (k < lo || (i < fix_rejected_.size() && fix_rejected_[i])) continue;
      AddFix(k, f, factors);
    }
  }
  // Batch mode, fix_gate_prob > 0: the fixes whose residual at the solution,
  // r^T C^-1 r with C the fix's stated covariance (x, y), exceeds the
  // chi2(2) quantile are left out, and the graph is rebuilt without them and
  // solved again from that solution; every fix is tested again at the new
  // solution (an inlier pulled off by an outlier comes back), until the set
  // left out no longer changes (at most 10 solves; the solver summary is
  // the last solve's). fused-dr's gate (gate_prob) on its innovations, here
  // on the smoother's residuals: those are smaller than a filter's
  // innovations, so the same probability is a looser test for an inlier.
  void GateFixes(std::unique_ptr<FactorGraph>* factors, PoseGraph* graph,
                 PoseGraphSolver::Summary* solve) {
    const double gate = ChiSquareQuantile(2, o_.fix_gate_prob);
    fix_rejected_.assign(fixes_.size(), false);
    for (int round = 0; round < 10; ++round) {
      std::vector<bool> out(fixes_.size(), false);
      for (size_t i = 0; i < fixes_.size(); ++i) {
        const auto& [k, f] = fixes_[i];
        const Eigen::Vector2d r = f.position_m.head<2>() -
                                  Eigen::Vector2d(nodes_[k].x[0], nodes_[k].x[1]);
        const Eigen::Matrix2d c = f.covariance_m2.topLeftCorner<2, 2>();
        out[i] = r.dot(c.ldlt().solve(r)) > gate;
      }
      if (out == fix_rejected_) break;
      fix_rejected_ = out;
      *factors = std::make_unique<FactorGraph>();
      record_ = graph;
      Build(0, factors->get());
      record_ = nullptr;
      Solver().Solve(factors->get(), solve);
    }
    fixes_rejected_ = static_cast<double>(
        std::count(fix_rejected_.begin(), fix_rejected_.end(), true));
  }
  void AddFix(int k, const PositionFixRecord& f, FactorGraph* factors) {
    // g2o: a pose prior at heading 0 (its error is then the world-frame
    // offset) with a zero heading row.
    Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
    info.topLeftCorner<2, 2>() = f.covariance_m2.topLeftCorner<2, 2>().inverse();
    RecordPrior(k, Eigen::Vector3d(f.position_m.x(), f.position_m.y(), 0),
                info);
    factors->Add(
        NewPositionPrior2dCost(f.position_m.head<2>(),
                               f.covariance_m2.topLeftCorner<2, 2>().inverse()),
        nullptr, {nodes_[k].x.data()});
    ++stats_.fixes;
  }

  // Ranges with a Huber kernel at sqrt(chi2_0.95(1)), and the prior on the
  // shared range model.
  void AddRanges(int lo, FactorGraph* factors) {
    if (o_.beacons.any()) return AddRangesWithBeaconErrors(factors);
    for (const auto& [k, r] : ranges_) {
      if (k < lo) continue;
      AddRange(k, r, factors);
    }
    if (stats_.ranges > 0) AddRangeModelPrior(factors);
  }
  void AddRange(int k, const LblRangeRecord& r, FactorGraph* factors) {
    const Beacon* b = manifest_->FindBeacon(r.beacon_id);
    if (!b) return;
    const double dz = planar_ ? 0.0 : nodes_[k].z - b->position_m.z();
    factors->Add(NewRange2dCost(b->position_m.head<2>(), dz, r.range_m,
                                std::max(r.std_m, 1e-3)),
                 factors->Kernel("huber", 0, 1),
                 {nodes_[k].x.data(), range_model_.data()});
    ++stats_.ranges;
  }
  // Batch mode: every range with its beacon's survey error d (one block per
  // beacon, prior N(0, std^2 I)) and its own slowly varying error e (one
  // value per range, e_first ~ N(0, sigma^2), then e_k - phi e_prev ~
  // N(0, sigma^2 (1 - phi^2)) along each beacon's ranges); an error that is
  // not modelled is a constant 0 block.
  void AddRangesWithBeaconErrors(FactorGraph* factors) {
    const std::vector<Beacon>& beacons = manifest_->beacons;
    beacon_offset_.assign(beacons.size(), {0.0, 0.0});
    range_error_.assign(ranges_.size(), 0.0);
    const bool position = o_.beacons.beacon_position_std_m > 0,
               gm = o_.beacons.beacon_range_gm_std_m > 0;
    std::vector<int> previous(beacons.size(), -1);  // range index per beacon
    for (size_t i = 0; i < ranges_.size(); ++i) {
      const auto& [k, r] = ranges_[i];
      const Beacon* b = manifest_->FindBeacon(r.beacon_id);
      if (!b) continue;
      const size_t slot = static_cast<size_t>(b - beacons.data());
      const double dz = planar_ ? 0.0 : nodes_[k].z - b->position_m.z();
      double* d = beacon_offset_[slot].data();
      double* e = gm ? &range_error_[i] : &zero_;
      factors->Add(NewRangeWithBeaconErrors2dCost(
                       b->position_m.head<2>(), dz, r.range_m,
                       std::max(r.std_m, 1e-3)),
                   factors->Kernel("huber", 0, 1),
                   {nodes_[k].x.data(), range_model_.data(), d, e});
      ++stats_.ranges;
      if (!gm) continue;
      const double sg = o_.beacons.beacon_range_gm_std_m;
      const int prev = previous[slot];
      if (prev < 0) {
        factors->Add(NewScalarPrior(sg), nullptr, {e});
      } else {
        const double dt = (r.t - ranges_[prev].second.t).seconds();
        factors->Add(NewGaussMarkovCost(
                         std::exp(-std::max(dt, 0.0) / o_.beacons.beacon_range_gm_tau_s),
                         sg),
                     nullptr, {&range_error_[prev], e});
      }
      previous[slot] = static_cast<int>(i);
    }
    if (stats_.ranges == 0) return;
    AddRangeModelPrior(factors);
    if (!gm) factors->SetConstant(&zero_);
    for (auto& d : beacon_offset_) {
      if (!factors->HasBlock(d.data())) continue;
      if (!position) {
        factors->SetConstant(d.data());
        continue;
      }
      factors->Add(NewZeroMeanPrior2Cost(o_.beacons.beacon_position_std_m), nullptr,
                   {d.data()});
    }
  }
  void AddRangeModelPrior(FactorGraph* factors) {
    factors->Add(NewRangeModelPrior(std::max(o_.range_scale_std, 1e-9),
                                    std::max(o_.range_bias_std_m, 1e-9)),
                 nullptr, {range_model_.data()});
  }

  void AddLandmarkObservations(int lo, FactorGraph* factors) {
    for (const LandmarkObs& ob : landmark_obs_) {
      if (ob.node < lo) continue;
      AddLandmarkObservation(ob, factors);
    }
  }
  void AddLandmarkObservation(const LandmarkObs& ob, FactorGraph* factors) {
    factors->Add(NewLandmark2dCost(ob.z, ob.cov.inverse()), nullptr,
                 {nodes_[ob.node].x.data(), landmarks_[ob.id].p.data()});
    ++stats_.landmark_obs;
  }

  void HoldBoundary(int lo, FactorGraph* factors) {
    for (int k = 0; k < std::min<int>(lo, static_cast<int>(nodes_.size())); ++k)
      if (factors->HasBlock(nodes_[k].x.data()))
        factors->SetConstant(nodes_[k].x.data());
    if (!factors->HasBlock(nodes_[0].x.data())) return;
    // The start position is known; its heading is one attitude record's,
    // so where heading priors follow, it is free and they fix it
    // (holding it would rotate every loop closure made relative to it).
    if (lo == 0 && o_.use_heading && nodes_.size() > 1 && nodes_[1].yaw_std > 0)
      factors->SetManifold(nodes_[0].x.data(),
                           factors->Own(std::make_unique<ceres::SubsetManifold>(
                               3, std::vector<int>{0, 1})));
    else
      factors->SetConstant(nodes_[0].x.data());
  }

  // The batch solve: did it converge, or stop at max_iterations?
  static void ReportBatchSolve(const PoseGraphSolver::Summary& solve,
                               BackendSummary* summary) {
    // Ceres' count, its initial evaluation included.
    summary->counters["solver_iterations"] =
        static_cast<double>(solve.iterations + 1);
    summary->counters["solver_converged"] =
        solve.termination == "CONVERGENCE" ? 1 : 0;
    summary->counters["solver_initial_cost"] = solve.solver_initial_cost;
    summary->counters["solver_final_cost"] = solve.solver_final_cost;
    if (solve.termination != "CONVERGENCE")
      summary->message = "pose-graph solve did not converge (" +
                         solve.brief_report + "); raise max_iterations";
  }

  StampedPose FinalPose(size_t k,
                        const std::optional<Eigen::Matrix3d>& cov) const {
    const Node& n = nodes_[k];
    // Online mode reports what was known at each keyframe's time (or, with
    // window_report: smoothed, the node's last window estimate).
    const std::array<double, 3>& x =
        o_.window_s > 0 && o_.window_report == "causal" ? online_[k] : n.x;
    StampedPose p;
    p.t = n.t;
    p.pose = SE3::FromRollPitchYaw(Eigen::Vector3d(x[0], x[1], n.z), n.rp(0),
                                   n.rp(1), x[2]);
    if (cov) {
      Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
      const auto& idx = kPose6XyYaw;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) C(idx[i], idx[j]) = (*cov)(i, j);
      p.covariance = C;
    }
    return p;
  }

  void ReportCounts(BackendSummary* summary) const {
    auto& c = summary->counters;
    c["loop_closures_used"] = stats_.loops;
    c["loop_closures_skipped"] = stats_.loops_skipped;
    c["fixes_used"] = stats_.fixes;
    if (o_.fix_gate_prob > 0) c["fixes_rejected"] = fixes_rejected_;
    c["ranges_used"] = stats_.ranges;
    c["landmarks"] = static_cast<double>(landmarks_.size());
    c["landmark_observations_used"] = stats_.landmark_obs;
    c["landmark_observations_unassociated"] = unassociated_;
    c["graph_nodes"] = static_cast<double>(nodes_.size());
    c["window_solves"] = window_solves_;
    c["landmark_revisit_solves"] = revisit_solves_;
    if (stats_.ranges > 0) {
      c["range_scale"] = range_model_[0];
      c["range_bias_m"] = range_model_[1];
    }
    if (stats_.ranges > 0 && o_.beacons.beacon_position_std_m > 0) {
      // The largest estimated beacon survey error, m.
      double worst = 0;
      for (const auto& d : beacon_offset_)
        worst = std::max(worst, std::hypot(d[0], d[1]));
      c["beacon_position_error_max_m"] = worst;
    }
    ReportNavigationErrors(summary);
  }

  // The estimated navigation errors (deg; the scale factor as a fraction).
  void ReportNavigationErrors(BackendSummary* summary) const {
    const NavigationErrorOptions& e = o_.errors;
    auto& c = summary->counters;
    const double deg = 180 / M_PI;
    if (e.heading_bias_std_deg > 0) c["heading_bias_deg"] = nav_[0] * deg;
    if (e.compass_deviation_std_deg > 0) {
      c["compass_deviation_sin_deg"] = nav_[1] * deg;
      c["compass_deviation_cos_deg"] = nav_[2] * deg;
      c["compass_deviation_sin2_deg"] = nav_[3] * deg;
      c["compass_deviation_cos2_deg"] = nav_[4] * deg;
    }
    if (e.dvl_scale_std > 0) c["dvl_scale_error"] = nav_[5];
    if (e.heading_gm_std_deg > 0)
      c["heading_gm_final_deg"] = nodes_.back().g * deg;
    if (e.dvl_gm_std_mps > 0)
      c["dvl_gm_final_mps"] = std::hypot(nodes_.back().v[0], nodes_.back().v[1]);
  }

  // The shared solver with Ceres' default stopping rules (looser than
  // those `auvslam posegraph` uses to meet the SE-Sync optima).
  PoseGraphSolver Solver() const {
    PoseGraphSolver::Options so;
    so.max_iterations = o_.max_iterations;
    // One thread: Ceres sums the cost over its threads in an order that
    // depends on their number, and a run's output must not.
    so.threads = 1;
    so.function_tolerance = 1e-6;
    so.gradient_tolerance = 1e-10;
    so.parameter_tolerance = 1e-8;
    return PoseGraphSolver(so);
  }

  // Batch mode: the whole graph so far, from the current estimate (a revisit
  // of a landmark; landmark_revisit_solve_s).
  void SolveSoFar() {
    revisit_pending_ = false;
    FactorGraph factors;
    Build(0, &factors);
    PoseGraphSolver::Summary solve;
    if (factors.num_factors() > 0) Solver().Solve(&factors, &solve);
    ++revisit_solves_;
  }

  // One window solve: the nodes of the last window_s (from node 1 on;
  // node 0, the known start, is held). With window_marginalize, the window
  // is the nodes not yet marginalised and the prior of those that were;
  // after the solve the nodes now older than window_s are marginalised
  // into the next prior. Without, the nodes older than window_s are held at
  // their estimates. A row of window_solves.csv per solve.
  void SolveWindow() {
    const auto t0 = std::chrono::steady_clock::now();
    const Time t_lo = nodes_.back().t - Duration::Seconds(o_.window_s);
    int lo = static_cast<int>(nodes_.size()) - 1;
    while (lo > 1 && nodes_[lo - 1].t >= t_lo) --lo;
    FactorGraph factors;
    std::vector<std::pair<ceres::ResidualBlockId, size_t>> loop_ids;
    int64_t visited = 0;
    const int first = o_.window_marginalize ? marg_lo_ : lo;
    if (o_.window_marginalize) {
      visited = BuildWindow(&factors, &loop_ids);
    } else {
      Build(lo, &factors);
      // Build reads every list (the old window's cost grows with them).
      visited = static_cast<int64_t>(odometry_.size() + nodes_.size() +
                                     constraints_.size() + fixes_.size() +
                                     ranges_.size() + landmark_obs_.size());
    }
    PoseGraphSolver::Summary solve;
    if (factors.num_factors() > 0) Solver().Solve(&factors, &solve);
    online_.back() = nodes_.back().x;
    ++window_solves_;
    last_window_size_ = nodes_.size();
    ceres::Problem* problem = factors.problem();
    const int blocks = problem->NumParameterBlocks();
    const int residuals = problem->NumResidualBlocks();
    window_max_.blocks = std::max(window_max_.blocks, blocks);
    window_max_.residuals = std::max(window_max_.residuals, residuals);
    window_max_.visited = std::max(window_max_.visited, visited);
    if (o_.window_marginalize && lo > marg_lo_) MarginalizeUpTo(lo, &factors, loop_ids);
    const double seconds = std::chrono::duration<double>(
                               std::chrono::steady_clock::now() - t0)
                               .count();
    window_csv_ += FormatDouble((nodes_.back().t - nodes_[0].t).seconds()) +
                   "," + std::to_string(nodes_.size() - first) + "," +
                   std::to_string(blocks) + "," + std::to_string(residuals) +
                   "," + std::to_string(visited) + "," +
                   std::to_string(solve.iterations) + "," +
                   FormatDouble(seconds) + "\n";
  }

  // Window mode with marginalisation: whether node k has left the window
  // (node 0, the held start, never does).
  bool Marginalised(int k) const { return k >= 1 && k < marg_lo_; }

  // The window's factors: every factor on nodes >= marg_lo_ (and node 0,
  // held) that was not marginalised, the prior, the priors of the shared
  // blocks. Lists are read from the window's first entry (they are in node
  // order) and the loop closures from those still open, so the work does
  // not grow with the mission. A loop closure with one end marginalised
  // holds that node at its estimate with the constraint whitened by the
  // node's marginal covariance from the window it left (HeldBlockWhitening).
  // Returns the entries read (window_max_factors_visited).
  int64_t BuildWindow(
      FactorGraph* factors,
      std::vector<std::pair<ceres::ResidualBlockId, size_t>>* loop_ids) {
    const int m = marg_lo_;
    const int n = static_cast<int>(nodes_.size());
    int64_t visited = 0;
    for (int i = m == 1 ? 0 : m; i < static_cast<int>(odometry_.size()); ++i) {
      AddOdometryFactor(odometry_[i], factors);
      ++visited;
    }
    if (o_.use_heading)
      for (int k = std::max(1, m); k < n; ++k, ++visited)
        AddHeadingPrior(k, factors);
    const double slow_std = o_.errors.heading_gm_std_deg * M_PI / 180;
    if (slow_std > 0)
      for (int k = m == 1 ? 1 : m + 1; k < n; ++k, ++visited) {
        const double dt = (nodes_[k].t - nodes_[k - 1].t).seconds();
        factors->Add(
            NewGaussMarkovCost(std::exp(-dt / o_.errors.heading_gm_tau_s),
                               slow_std),
            nullptr, {&nodes_[k - 1].g, &nodes_[k].g});
      }
    std::vector<size_t> still_open;
    for (size_t i : open_loops_) {
      ++visited;
      const LoopConstraint& lc = constraints_[i];
      if (lc.t_to > nodes_.back().t) {  // not arrived yet
        still_open.push_back(i);
        continue;
      }
      const int a = NearestNode(lc.t_from), b = NearestNode(lc.t_to);
      if (a < 0 || b < 0 || a == b) continue;  // counted by Build(0)
      if (Marginalised(a) && Marginalised(b)) {
        ++window_loops_dropped_;
        continue;
      }
      still_open.push_back(i);
      const Eigen::Matrix3d info = lc.XyYawCovariance().inverse();
      ceres::CostFunction* cost = NewGeodesic2dCost(lc.XyYaw(), info);
      std::vector<double*> blocks = {nodes_[a].x.data(), nodes_[b].x.data()};
      const int held = Marginalised(a) ? 0 : Marginalised(b) ? 1 : -1;
      if (held >= 0) {
        if (late_loops_.insert(i).second) ++window_loops_late_;
        const auto cov = node_cov_.find(held == 0 ? a : b);
        if (cov != node_cov_.end()) {
          const Eigen::MatrixXd w =
              HeldBlockWhitening(*cost, blocks, held, cov->second);
          if (w.size() > 0) cost = NewWhitenedCost(cost, w);
        }
      }
      loop_ids->emplace_back(
          factors->Add(cost, factors->Kernel(o_.robust, o_.robust_scale, 3),
                       blocks),
          i);
      if (held >= 0) factors->SetConstant(blocks[held]);
    }
    open_loops_ = std::move(still_open);
    auto from = [m](const auto& list) {
      return std::lower_bound(
          list.begin(), list.end(), m,
          [](const auto& entry, int k) { return entry.first < k; });
    };
    for (auto it = from(fixes_); it != fixes_.end(); ++it, ++visited)
      AddFix(it->first, it->second, factors);
    for (auto it = from(ranges_); it != ranges_.end(); ++it, ++visited)
      AddRange(it->first, it->second, factors);
    for (auto it = std::lower_bound(
             landmark_obs_.begin(), landmark_obs_.end(), m,
             [](const LandmarkObs& ob, int k) { return ob.node < k; });
         it != landmark_obs_.end(); ++it, ++visited)
      AddLandmarkObservation(*it, factors);
    if (!prior_.empty())
      factors->Add(prior_.NewCost(), nullptr, prior_.blocks());
    // The shared blocks' priors are never marginalised (no node leaves
    // with them): they stay in every window that has the block.
    if (factors->HasBlock(range_model_.data())) AddRangeModelPrior(factors);
    if (o_.errors.any()) AddNavigationErrorPrior(factors);
    if (factors->HasBlock(nodes_[0].x.data()))
      factors->SetConstant(nodes_[0].x.data());
    if (factors->HasBlock(&nodes_[0].g)) factors->SetConstant(&nodes_[0].g);
    return visited;
  }

  // Marginalises nodes [marg_lo_, lo) of the solved window into prior_
  // (their poses, and slow heading errors); with loop closures in the run,
  // their marginal covariances are kept first, for the loop closures that
  // may reach them later.
  void MarginalizeUpTo(
      int lo, FactorGraph* factors,
      const std::vector<std::pair<ceres::ResidualBlockId, size_t>>& loop_ids) {
    ceres::Problem* problem = factors->problem();
    std::vector<double*> leaving;
    for (int k = marg_lo_; k < lo; ++k) {
      leaving.push_back(nodes_[k].x.data());
      if (problem->HasParameterBlock(&nodes_[k].g))
        leaving.push_back(&nodes_[k].g);
    }
    if (!constraints_.empty()) {
      std::vector<std::vector<const double*>> groups;
      for (int k = marg_lo_; k < lo; ++k) groups.push_back({nodes_[k].x.data()});
      MarginalsOptions mo;
      std::vector<Eigen::MatrixXd> cov;
      MarginalsSummary ms;
      if (ComputeMarginals(problem, groups, mo, &cov, &ms).ok()) {
        for (int k = marg_lo_; k < lo; ++k)
          node_cov_[k] = Eigen::Matrix3d(cov[k - marg_lo_]);
      } else {
        ++window_covariance_failures_;
      }
    }
    MarginalizationPrior prior;
    std::vector<ceres::ResidualBlockId> consumed;
    MarginalizationSummary ms;
    if (!Marginalize(problem, leaving, MarginalizationOptions(), &prior,
                     &consumed, &ms)
             .ok()) {
      ++window_marginalization_failures_;  // the window grows instead
      return;
    }
    prior_ = std::move(prior);
    window_max_.prior = std::max(window_max_.prior, ms.kept_size);
    window_marginalized_ += lo - marg_lo_;
    // Loop closures linearised into the prior are closed.
    RemoveConsumed(consumed, loop_ids, &open_loops_);
    marg_lo_ = lo;
  }

  void ReportWindow(BackendSummary* summary) const {
    auto& c = summary->counters;
    c["window_max_parameter_blocks"] = window_max_.blocks;
    c["window_max_residual_blocks"] = window_max_.residuals;
    c["window_max_factors_visited"] = static_cast<double>(window_max_.visited);
    if (!o_.window_marginalize) return;
    c["window_marginalized_nodes"] = window_marginalized_;
    c["window_prior_max_size"] = window_max_.prior;
    c["window_loop_closures_late"] = window_loops_late_;
    c["window_loop_closures_dropped"] = window_loops_dropped_;
    if (window_covariance_failures_ > 0)
      c["window_covariance_failures"] = window_covariance_failures_;
    if (window_marginalization_failures_ > 0)
      c["window_marginalization_failures"] = window_marginalization_failures_;
  }

  // The marginal covariances of the nodes' [x, y, yaw] (node 0, the known
  // start: zero, or its yaw's alone when the heading priors free it), or
  // none, with the reason in the summary: counters covariances_computed
  // (1/0), covariances_skipped_* (1 where that reason applies) and
  // covariance_factor_nonzeros, and a sentence in the message.
  void Covariances(ceres::Problem* problem,
                   std::vector<std::optional<Eigen::Matrix3d>>* cov,
                   BackendSummary* summary) const {
    auto& c = summary->counters;
    std::string absent;
    if (o_.window_s > 0) {
      c["covariances_skipped_window_mode"] = 1;
      absent = "window mode reports the online estimate, which has no joint "
               "factorisation";
    } else if (o_.dof == 6) {
      c["covariances_skipped_dof6"] = 1;
      absent = "dof: 6 has no planar [x, y, yaw] marginals";
    } else if (o_.covariance_max_nodes > 0 &&
               static_cast<int>(nodes_.size()) > o_.covariance_max_nodes) {
      c["covariances_skipped_max_nodes"] = 1;
      absent = std::to_string(nodes_.size()) +
               " nodes, above covariance_max_nodes (" +
               std::to_string(o_.covariance_max_nodes) + ")";
    } else {
      std::vector<std::vector<const double*>> groups;
      std::vector<size_t> node_of;
      for (size_t k = 0; k < nodes_.size(); ++k) {
        const double* x = nodes_[k].x.data();
        if (!problem->HasParameterBlock(x)) continue;
        if (problem->IsParameterBlockConstant(x)) {
          if (k == 0) (*cov)[k] = Eigen::Matrix3d::Zero();  // the known start
          continue;
        }
        groups.push_back({x});
        node_of.push_back(k);
      }
      MarginalsOptions mo;
      mo.algorithm = o_.covariance_algorithm;
      mo.threads = threads_;
      mo.max_factor_nonzeros = o_.covariance_max_factor_nonzeros;
      // Node 0's SubsetManifold: its x, y rows and columns zero.
      mo.ambient = true;
      std::vector<Eigen::MatrixXd> blocks;
      MarginalsSummary ms;
      const Status s = ComputeMarginals(problem, groups, mo, &blocks, &ms);
      if (mo.algorithm == "cholmod")
        c["covariance_factor_nonzeros"] = static_cast<double>(ms.factor_nonzeros);
      if (s.ok()) {
        for (size_t g = 0; g < groups.size(); ++g)
          (*cov)[node_of[g]] = Eigen::Matrix3d(blocks[g]);
        c["covariances_computed"] = 1;
        return;
      }
      for (auto& m : *cov) m.reset();
      if (ms.factor_limit_exceeded) {
        c["covariances_skipped_factor_limit"] = 1;
        absent = s.message() + " (covariance_max_factor_nonzeros)";
      } else {
        c["covariances_failed"] = 1;
        absent = s.message();
      }
    }
    const std::string note = "covariances not computed: " + absent;
    summary->message =
        summary->message.empty() ? note : summary->message + "; " + note;
  }

  PoseGraphBackendOptions o_;
  PoseGraph* record_ = nullptr;  // Build's g2o record (Finish only)
  const Manifest* manifest_ = nullptr;
  bool planar_ = false;
  int threads_ = 1;
  // A deque: the window's marginalisation prior refers to the nodes'
  // blocks, which must not move as nodes are added.
  std::deque<Node> nodes_;
  std::vector<std::array<double, 3>> online_;
  std::vector<Odo> odometry_;
  std::vector<LoopConstraint> constraints_;
  std::vector<std::pair<int, PositionFixRecord>> fixes_;
  std::vector<bool> fix_rejected_;  // by fixes_' index (fix_gate_prob)
  double fixes_rejected_ = 0;
  std::vector<std::pair<int, LblRangeRecord>> ranges_;
  std::map<int64_t, Landmark> landmarks_;
  std::vector<LandmarkObs> landmark_obs_;
  std::array<double, 2> range_model_ = {1.0, 0.0};  // s, c
  // Beacon errors (batch mode): each beacon's survey error [dx, dy] (m), in
  // the manifest's order, and each range's slowly varying error (m), in
  // ranges_' order; zero_ is the constant 0 of an error not modelled.
  std::vector<std::array<double, 2>> beacon_offset_;
  std::vector<double> range_error_;
  double zero_ = 0;
  std::array<double, 6> nav_ = {};                  // A, B, C, D, E (rad), s
  Stats stats_;
  long unassociated_ = 0;
  double window_solves_ = 0;
  // Window mode.
  size_t last_window_size_ = 0;  // nodes at the last window solve
  int marg_lo_ = 1;              // first node not marginalised
  MarginalizationPrior prior_;   // of the marginalised nodes
  std::unique_ptr<ceres::Manifold> nav_manifold_;  // outlives prior_
  std::vector<size_t> open_loops_;  // constraints_ not yet marginalised
  std::set<size_t> late_loops_;     // those that reached a marginalised node
  std::map<int, Eigen::Matrix3d> node_cov_;  // marginalised nodes' [x y yaw]
  struct {
    int blocks = 0, residuals = 0, prior = 0;
    int64_t visited = 0;
  } window_max_;
  double window_marginalized_ = 0, window_loops_late_ = 0,
         window_loops_dropped_ = 0, window_covariance_failures_ = 0,
         window_marginalization_failures_ = 0;
  std::string window_csv_ =
      "t_s,nodes,parameter_blocks,residual_blocks,factors_visited,iterations,"
      "solve_s\n";
  double revisit_solves_ = 0;
  bool revisit_pending_ = false;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND("posegraph",
                         "Ceres pose-graph smoother over DR keyframes, loop "
                         "closures, fixes, LBL ranges and landmarks",
                         PoseGraphBackend);

}  // namespace auvslam
