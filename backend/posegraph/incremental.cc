// SolveIncremental (pose_graph_solver.h): a 2D graph in vertex order, with
// the window and marginalisation of marginalization.h.
#include <array>
#include <chrono>
#include <deque>
#include <map>
#include <set>

#include "backend/posegraph/costs.h"
#include "backend/posegraph/marginalization.h"
#include "backend/posegraph/marginals.h"
#include "backend/posegraph/pose_graph_solver.h"

namespace auvslam {

Status SolveIncremental(const PoseGraph& g,
                        const PoseGraphSolver::Options& solver_options,
                        const IncrementalOptions& io, IncrementalResult* res) {
  *res = IncrementalResult();
  if (g.dimension != 2)
    return Status::InvalidInput("incremental smoothing: 2D graphs only");
  if (!g.priors.empty())
    return Status::InvalidInput(
        "incremental smoothing: graphs with priors are not supported");
  if (solver_options.cost != "geodesic")
    return Status::InvalidInput("incremental smoothing: geodesic cost only");
  if (io.late_edges != "inflate" && io.late_edges != "hold" &&
      io.late_edges != "drop")
    return Status::InvalidInput(
        "incremental smoothing: late_edges must be inflate, hold or drop");
  if (io.window_poses < 0 || io.every < 1)
    return Status::InvalidInput(
        "incremental smoothing: window_poses must be >= 0 and every >= 1");
  const int n = g.num_poses();
  if (n == 0) return Status::Ok();
  // Edges by the vertex that brings them (their later end).
  std::vector<std::vector<int>> arriving(n);
  std::vector<int> odometry_into(n, -1);
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const PoseGraphEdge& e = g.edges[k];
    if (e.i == e.j) continue;
    arriving[std::max(e.i, e.j)].push_back(static_cast<int>(k));
    if (e.is_odometry() && odometry_into[e.j] < 0)
      odometry_into[e.j] = static_cast<int>(k);
  }
  auto to_se3 = [](const std::array<double, 3>& p) {
    return FromSE2(p[0], p[1], p[2]);
  };
  auto from_se3 = [](const SE3& p) {
    return std::array<double, 3>{p.translation().x(), p.translation().y(),
                                 Yaw(p)};
  };
  std::deque<std::array<double, 3>> x;  // blocks stay put as poses arrive
  x.push_back(from_se3(g.poses[0]));
  res->causal.assign(n, SE3());
  MarginalizationPrior prior;
  std::map<int, Eigen::Matrix3d> cov;  // marginalised poses' [x y yaw]
  std::vector<int> open;               // edges not yet marginalised
  std::set<int> late;
  int m = 1;  // first pose not marginalised (pose 0 is held)
  int solved = 0;
  const PoseGraphSolver solver(solver_options);
  const auto t0 = std::chrono::steady_clock::now();
  auto marginalised = [&m](int k) { return k >= 1 && k < m; };
  for (int t = 0; t < n; ++t) {
    if (t > 0) {
      const SE3 rel = odometry_into[t] >= 0
                          ? g.edges[odometry_into[t]].measurement
                          : g.poses[t - 1].inverse() * g.poses[t];
      x.push_back(from_se3(to_se3(x[t - 1]) * rel));
    }
    for (int k : arriving[t]) open.push_back(k);
    if ((t + 1) % io.every != 0 && t != n - 1) continue;
    const int lo = io.window_poses > 0 ? std::max(1, t - io.window_poses + 1) : 1;
    FactorGraph f;
    std::vector<std::pair<ceres::ResidualBlockId, int>> ids;
    std::vector<int> still_open;
    for (int k : open) {
      const PoseGraphEdge& e = g.edges[k];
      if ((marginalised(e.i) && marginalised(e.j)) ||
          (io.late_edges == "drop" &&
           (marginalised(e.i) || marginalised(e.j)))) {
        ++res->dropped_edges;
        continue;
      }
      still_open.push_back(k);
      const Eigen::Vector3d meas(e.measurement.translation().x(),
                                 e.measurement.translation().y(),
                                 Yaw(e.measurement));
      ceres::CostFunction* cost =
          NewGeodesic2dCost(meas, Eigen::Matrix3d(e.information));
      std::vector<double*> blocks = {x[e.i].data(), x[e.j].data()};
      const int held = marginalised(e.i) ? 0 : marginalised(e.j) ? 1 : -1;
      if (held >= 0) {
        late.insert(k);
        const auto c = cov.find(held == 0 ? e.i : e.j);
        if (c != cov.end() && io.late_edges == "inflate") {
          const Eigen::MatrixXd w = HeldBlockWhitening(*cost, blocks, held,
                                                       c->second);
          if (w.size() > 0) cost = NewWhitenedCost(cost, w);
        }
      }
      ceres::LossFunction* loss =
          e.is_odometry() ? nullptr
                          : f.Kernel(solver_options.robust,
                                     solver_options.robust_scale, 3);
      ids.emplace_back(f.Add(cost, loss, blocks), k);
      if (held >= 0) f.SetConstant(blocks[held]);
    }
    open = std::move(still_open);
    if (!prior.empty()) f.Add(prior.NewCost(), nullptr, prior.blocks());
    if (f.HasBlock(x[0].data())) f.SetConstant(x[0].data());
    if (f.num_factors() > 0) {
      PoseGraphSolver::Summary sum;
      solver.Solve(&f, &sum);
      if (sum.termination == "FAILURE")
        return Status::RunFailed("incremental smoothing: solver failed at pose " +
                                 std::to_string(t) + ": " + sum.message);
    }
    ++res->solves;
    for (int k = solved; k <= t; ++k) res->causal[k] = to_se3(x[k]);
    solved = t + 1;
    ceres::Problem* problem = f.problem();
    res->max_parameter_blocks =
        std::max(res->max_parameter_blocks, problem->NumParameterBlocks());
    res->max_residual_blocks =
        std::max(res->max_residual_blocks, problem->NumResidualBlocks());
    if (lo <= m) continue;
    // Marginalise poses [m, lo): their marginals first (for edges that
    // reach them later), then the Schur prior.
    std::vector<double*> leaving;
    std::vector<std::vector<const double*>> groups;
    std::vector<int> group_pose;
    for (int k = m; k < lo; ++k) {
      if (!problem->HasParameterBlock(x[k].data()) ||
          problem->IsParameterBlockConstant(x[k].data()))
        continue;
      leaving.push_back(x[k].data());
      groups.push_back({x[k].data()});
      group_pose.push_back(k);
    }
    std::vector<Eigen::MatrixXd> c;
    MarginalsSummary msum;
    if (!groups.empty() &&
        ComputeMarginals(problem, groups, MarginalsOptions(), &c, &msum).ok())
      for (size_t q = 0; q < groups.size(); ++q)
        cov[group_pose[q]] = Eigen::Matrix3d(c[q]);
    MarginalizationPrior next;
    std::vector<ceres::ResidualBlockId> consumed;
    MarginalizationSummary ms;
    if (Status s = Marginalize(problem, leaving, MarginalizationOptions(),
                               &next, &consumed, &ms);
        !s.ok())
      return s;
    prior = std::move(next);
    const std::set<ceres::ResidualBlockId> gone(consumed.begin(),
                                                consumed.end());
    std::set<int> closed;
    for (const auto& [id, k] : ids)
      if (gone.count(id)) closed.insert(k);
    std::vector<int> keep;
    for (int k : open)
      if (!closed.count(k)) keep.push_back(k);
    open = std::move(keep);
    m = lo;
  }
  res->seconds = std::chrono::duration<double>(
                     std::chrono::steady_clock::now() - t0)
                     .count();
  res->late_edges = static_cast<int>(late.size());
  for (int k = 0; k < n; ++k) res->smoothed.push_back(to_se3(x[k]));
  return Status::Ok();
}

}  // namespace auvslam
