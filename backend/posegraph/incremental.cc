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
namespace {

using Pose2 = std::array<double, 3>;  // x, y, yaw
SE3 ToSe3(const Pose2& p) { return FromSE2(p[0], p[1], p[2]); }
Pose2 FromSe3(const SE3& p) {
  return {p.translation().x(), p.translation().y(), Yaw(p)};
}

class IncrementalSmoother {
 public:
  IncrementalSmoother(const PoseGraph& g, const PoseGraphSolver::Options& so,
                      const IncrementalOptions& io, IncrementalResult* res)
      : g_(g), so_(so), io_(io), res_(res), solver_(so) {}

  Status Run() {
    const int n = g_.num_poses();
    // Edges by the vertex that brings them (their later end).
    std::vector<std::vector<int>> arriving(n);
    std::vector<int> odometry_into(n, -1);
    for (size_t k = 0; k < g_.edges.size(); ++k) {
      const PoseGraphEdge& e = g_.edges[k];
      if (e.i == e.j) continue;
      arriving[std::max(e.i, e.j)].push_back(static_cast<int>(k));
      if (e.is_odometry() && odometry_into[e.j] < 0)
        odometry_into[e.j] = static_cast<int>(k);
    }
    x_.push_back(FromSe3(g_.poses[0]));
    res_->causal.assign(n, SE3());
    for (int t = 0; t < n; ++t) {
      if (t > 0) {
        const SE3 rel = odometry_into[t] >= 0
                            ? g_.edges[odometry_into[t]].measurement
                            : g_.poses[t - 1].inverse() * g_.poses[t];
        x_.push_back(FromSe3(ToSe3(x_[t - 1]) * rel));
      }
      for (int k : arriving[t]) open_.push_back(k);
      if ((t + 1) % io_.every != 0 && t != n - 1) continue;
      if (Status s = Step(t); !s.ok()) return s;
    }
    res_->late_edges = static_cast<int>(late_.size());
    for (int k = 0; k < n; ++k) res_->smoothed.push_back(ToSe3(x_[k]));
    return Status::Ok();
  }

 private:
  bool Marginalised(int k) const { return k >= 1 && k < m_; }

  // One solve with pose t the newest, then the marginalisation of the poses
  // older than the window.
  Status Step(int t) {
    FactorGraph f;
    std::vector<std::pair<ceres::ResidualBlockId, int>> ids;
    AddWindow(&f, &ids);
    if (f.num_factors() > 0) {
      PoseGraphSolver::Summary sum;
      solver_.Solve(&f, &sum);
      if (sum.termination == "FAILURE")
        return Status::RunFailed("incremental smoothing: solver failed at pose " +
                                 std::to_string(t) + ": " + sum.message);
    }
    ++res_->solves;
    for (int k = solved_; k <= t; ++k) res_->causal[k] = ToSe3(x_[k]);
    solved_ = t + 1;
    ceres::Problem* problem = f.problem();
    res_->max_parameter_blocks =
        std::max(res_->max_parameter_blocks, problem->NumParameterBlocks());
    res_->max_residual_blocks =
        std::max(res_->max_residual_blocks, problem->NumResidualBlocks());
    const int lo =
        io_.window_poses > 0 ? std::max(1, t - io_.window_poses + 1) : 1;
    return lo > m_ ? MarginalizeUpTo(lo, problem, ids) : Status::Ok();
  }

  // The open edges (one end marginalised: that pose held, the edge whitened
  // by its marginal covariance unless late_edges says otherwise), the
  // prior, pose 0 held.
  void AddWindow(FactorGraph* f,
                 std::vector<std::pair<ceres::ResidualBlockId, int>>* ids) {
    std::vector<int> still_open;
    for (int k : open_) {
      const PoseGraphEdge& e = g_.edges[k];
      const bool reaches = Marginalised(e.i) || Marginalised(e.j);
      if ((Marginalised(e.i) && Marginalised(e.j)) ||
          (reaches && io_.late_edges == "drop")) {
        ++res_->dropped_edges;
        continue;
      }
      still_open.push_back(k);
      const Eigen::Vector3d meas(e.measurement.translation().x(),
                                 e.measurement.translation().y(),
                                 Yaw(e.measurement));
      ceres::CostFunction* cost =
          NewGeodesic2dCost(meas, Eigen::Matrix3d(e.information));
      std::vector<double*> blocks = {x_[e.i].data(), x_[e.j].data()};
      const int held = Marginalised(e.i) ? 0 : Marginalised(e.j) ? 1 : -1;
      if (held >= 0) {
        late_.insert(k);
        const auto c = cov_.find(held == 0 ? e.i : e.j);
        if (c != cov_.end() && io_.late_edges == "inflate") {
          const Eigen::MatrixXd w =
              HeldBlockWhitening(*cost, blocks, held, c->second);
          if (w.size() > 0) cost = NewWhitenedCost(cost, w);
        }
      }
      ceres::LossFunction* loss =
          e.is_odometry() ? nullptr
                          : f->Kernel(so_.robust, so_.robust_scale, 3);
      ids->emplace_back(f->Add(cost, loss, blocks), k);
      if (held >= 0) f->SetConstant(blocks[held]);
    }
    open_ = std::move(still_open);
    if (!prior_.empty()) f->Add(prior_.NewCost(), nullptr, prior_.blocks());
    if (f->HasBlock(x_[0].data())) f->SetConstant(x_[0].data());
  }

  // Poses [m_, lo): their marginals first (for edges that reach them
  // later), then the Schur prior; the edges linearised into it are closed.
  Status MarginalizeUpTo(
      int lo, ceres::Problem* problem,
      const std::vector<std::pair<ceres::ResidualBlockId, int>>& ids) {
    std::vector<double*> leaving;
    std::vector<std::vector<const double*>> groups;
    std::vector<int> pose;
    for (int k = m_; k < lo; ++k) {
      if (!problem->HasParameterBlock(x_[k].data()) ||
          problem->IsParameterBlockConstant(x_[k].data()))
        continue;
      leaving.push_back(x_[k].data());
      groups.push_back({x_[k].data()});
      pose.push_back(k);
    }
    std::vector<Eigen::MatrixXd> c;
    MarginalsSummary msum;
    if (!groups.empty() &&
        ComputeMarginals(problem, groups, MarginalsOptions(), &c, &msum).ok())
      for (size_t q = 0; q < groups.size(); ++q)
        cov_[pose[q]] = Eigen::Matrix3d(c[q]);
    MarginalizationPrior next;
    std::vector<ceres::ResidualBlockId> consumed;
    MarginalizationSummary ms;
    if (Status s = Marginalize(problem, leaving, MarginalizationOptions(),
                               &next, &consumed, &ms);
        !s.ok())
      return s;
    prior_ = std::move(next);
    RemoveConsumed(consumed, ids, &open_);
    m_ = lo;
    return Status::Ok();
  }

  const PoseGraph& g_;
  const PoseGraphSolver::Options& so_;
  const IncrementalOptions& io_;
  IncrementalResult* res_;
  const PoseGraphSolver solver_;
  std::deque<Pose2> x_;  // a deque: the blocks stay put as poses arrive
  MarginalizationPrior prior_;
  std::map<int, Eigen::Matrix3d> cov_;  // marginalised poses' [x y yaw]
  std::vector<int> open_;               // edges not yet marginalised
  std::set<int> late_;                  // edges that reached a marginalised pose
  int m_ = 1;       // first pose not marginalised (pose 0 is held)
  int solved_ = 0;  // poses with a causal estimate
};

}  // namespace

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
  if (g.num_poses() == 0) return Status::Ok();
  const auto t0 = std::chrono::steady_clock::now();
  IncrementalSmoother smoother(g, solver_options, io, res);
  if (Status s = smoother.Run(); !s.ok()) return s;
  res->seconds = std::chrono::duration<double>(
                     std::chrono::steady_clock::now() - t0)
                     .count();
  return Status::Ok();
}

}  // namespace auvslam
