// `posegraph`: the pipeline's Ceres smoother. Nodes are the frontend's DR
// keyframes (one per increment) in SE(2) (depth, roll and pitch stay the
// navigation filter's: they are observed directly); edges: the DR increments
// with their covariance, loop-closure constraints (robust kernel), GPS/USBL
// position priors and LBL range factors. Solved once at the end of the
// stream (batch), initialised from dead reckoning.
#include <cmath>
#include <memory>

#include <ceres/ceres.h>

#include "backend/backend.h"
#include "backend/posegraph/costs.h"
#include "datasets/config_binder.h"
#include "filters/kalman.h"

namespace auvslam {
namespace {

struct PoseGraphBackendOptions {
  std::string robust = "cauchy";  // kernel on loop closures: none | huber | cauchy | dcs
  double robust_scale = 0;        // 0: sqrt(chi2_0.95(3)) (DCS: phi = 1)
  bool use_fixes = true;          // GPS/USBL position priors
  bool use_lbl = true;            // LBL range factors
  double constraint_time_tolerance_s = 1.0;  // a constraint end must be this close to a node
  int max_iterations = 100;
  // Shared acoustic range model h = s d + c, estimated with these priors.
  double range_scale_std = 0.02;
  double range_bias_std_m = 2.0;
  template <class B> void Bind(B& b) {
    b.Field("range_scale_std", &range_scale_std);
    b.Field("range_bias_std_m", &range_bias_std_m);
    b.Field("robust", &robust);
    b.Field("robust_scale", &robust_scale);
    b.Field("use_fixes", &use_fixes);
    b.Field("use_lbl", &use_lbl);
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Field("max_iterations", &max_iterations);
  }
};

class PoseGraphBackend : public Backend {
 public:
  Status Start(const BackendContext& c) override {
    ConfigReader reader(c.config);
    o_.Bind(reader);
    Status s = reader.Finish();
    if (!s.ok()) return s;
    if (o_.robust != "none" && o_.robust != "huber" && o_.robust != "cauchy" && o_.robust != "dcs")
      return Status::InvalidInput(c.config.Where("robust") + "expected none, huber, cauchy or dcs");
    manifest_ = c.manifest;
    planar_ = c.manifest->world_frame == "planar";
    threads_ = c.threads;
    Node n;
    n.t = c.start.t;
    n.x = {c.start.position_m.x(), c.start.position_m.y(), c.start.rpy_rad(2)};
    n.z = c.start.position_m.z();
    n.rp = c.start.rpy_rad.head<2>();
    nodes_.push_back(n);
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    std::vector<std::unique_ptr<ceres::LossFunction>> losses;  // outlive the problem
    ceres::Problem::Options popts;
    popts.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popts);
    for (const Odo& od : odometry_) {
      const Eigen::Matrix3d info = od.cov.inverse();
      problem.AddResidualBlock(NewGeodesic2dCost(od.delta, info), nullptr, nodes_[od.from].x.data(),
                               nodes_[od.to].x.data());
    }
    int loops = 0, loops_skipped = 0;
    for (const LoopConstraint& lc : constraints_) {
      const int a = NearestNode(lc.t_from), b = NearestNode(lc.t_to);
      if (a < 0 || b < 0 || a == b) {
        ++loops_skipped;
        continue;
      }
      Eigen::Matrix3d cov;
      const int idx[3] = {0, 1, 5};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) cov(i, j) = lc.covariance(idx[i], idx[j]);
      const Eigen::Vector3d m(lc.relative(0), lc.relative(1), lc.relative(5));
      ceres::LossFunction* loss = MakeLoss(&losses);
      problem.AddResidualBlock(NewGeodesic2dCost(m, cov.inverse()), loss, nodes_[a].x.data(), nodes_[b].x.data());
      ++loops;
    }
    int fixes = 0, ranges = 0;
    for (const auto& [k, f] : fixes_) {
      problem.AddResidualBlock(NewPositionPrior2dCost(f.position_m.head<2>(),
                                                      f.covariance_m2.topLeftCorner<2, 2>().inverse()),
                               nullptr, nodes_[k].x.data());
      ++fixes;
    }
    for (const auto& [k, r] : ranges_) {
      const Beacon* b = manifest_->FindBeacon(r.beacon_id);
      if (!b) continue;
      const double dz = planar_ ? 0.0 : nodes_[k].z - b->position_m.z();
      ceres::LossFunction* loss = new ceres::HuberLoss(std::sqrt(ChiSquareQuantile(1, 0.95)));
      losses.emplace_back(loss);
      problem.AddResidualBlock(NewRange2dCost(b->position_m.head<2>(), dz, r.range_m, std::max(r.std_m, 1e-3)), loss,
                               nodes_[k].x.data(), range_model_.data());
      ++ranges;
    }
    if (ranges > 0) {
      problem.AddResidualBlock(NewRangeModelPrior(std::max(o_.range_scale_std, 1e-9), std::max(o_.range_bias_std_m, 1e-9)),
                               nullptr, range_model_.data());
    }
    // Gauge: the start pose is known and the same for every backend (the
    // filters start with zero uncertainty there too), so node 0 is fixed.
    if (problem.HasParameterBlock(nodes_[0].x.data())) problem.SetParameterBlockConstant(nodes_[0].x.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    so.max_num_iterations = o_.max_iterations;
    so.num_threads = threads_;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary cs;
    if (problem.NumResidualBlocks() > 0) ceres::Solve(so, &problem, &cs);
    for (const Node& n : nodes_) {
      TrajectoryPose p;
      p.t = n.t;
      p.pose = SE3::FromRollPitchYaw(Eigen::Vector3d(n.x[0], n.x[1], n.z), n.rp(0), n.rp(1), n.x[2]);
      result->trajectory.push_back(p);
    }
    result->summary.counters["loop_closures_used"] = loops;
    result->summary.counters["loop_closures_skipped"] = loops_skipped;
    result->summary.counters["fixes_used"] = fixes;
    result->summary.counters["ranges_used"] = ranges;
    if (ranges > 0) {
      result->summary.counters["range_scale"] = range_model_[0];
      result->summary.counters["range_bias_m"] = range_model_[1];
    }
    result->summary.counters["graph_nodes"] = static_cast<double>(nodes_.size());
    result->summary.counters["solver_iterations"] = static_cast<double>(cs.iterations.size());
    if (problem.NumResidualBlocks() > 0 && cs.termination_type == ceres::FAILURE) {
      result->summary.status = BackendSummary::Status::kFailed;
      result->summary.message = "Ceres failed: " + cs.message;
    }
    return Status::Ok();
  }

 private:
  struct Node {
    Time t;
    std::array<double, 3> x;  // x, y, yaw (optimised)
    double z = 0;
    Eigen::Vector2d rp = Eigen::Vector2d::Zero();
  };
  struct Odo {
    int from, to;
    Eigen::Vector3d delta;
    Eigen::Matrix3d cov;
  };

  void Handle(const OdometryIncrement& inc) {
    const PlanarIncrement& d = inc.increment;
    if (d.t_to <= nodes_.back().t) return;
    Node n;
    n.t = d.t_to;
    const Node& prev = nodes_.back();
    const SE2 pose = SE2(prev.x[0], prev.x[1], prev.x[2]) * d.delta;  // DR initial guess
    n.x = {pose.x(), pose.y(), pose.yaw()};
    n.z = inc.depth_m;
    n.rp = inc.rpy_rad.head<2>();
    Odo od;
    od.from = static_cast<int>(nodes_.size()) - 1;
    od.to = od.from + 1;
    od.delta = Eigen::Vector3d(d.delta.x(), d.delta.y(), d.delta.yaw());
    od.cov = d.covariance.topLeftCorner<3, 3>() + Eigen::Matrix3d::Identity() * 1e-12;
    nodes_.push_back(n);
    odometry_.push_back(od);
  }
  void Handle(const PositionFixRecord& f) {
    if (o_.use_fixes) fixes_.emplace_back(static_cast<int>(nodes_.size()) - 1, f);
  }
  void Handle(const LblRangeRecord& r) {
    if (o_.use_lbl) ranges_.emplace_back(static_cast<int>(nodes_.size()) - 1, r);
  }
  void Handle(const LoopConstraint& c) { constraints_.push_back(c); }
  // The smoother works on DR increments and constraints: raw sensor data
  // reaches it only through the frontend's constraints.
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}

  int NearestNode(Time t) const {
    auto it = std::lower_bound(nodes_.begin(), nodes_.end(), t, [](const Node& n, Time v) { return n.t < v; });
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

  ceres::LossFunction* MakeLoss(std::vector<std::unique_ptr<ceres::LossFunction>>* losses) const {
    if (o_.robust == "none") return nullptr;
    const double s = o_.robust_scale > 0 ? o_.robust_scale : (o_.robust == "dcs" ? 1.0 : std::sqrt(ChiSquareQuantile(3, 0.95)));
    ceres::LossFunction* l = o_.robust == "huber"    ? static_cast<ceres::LossFunction*>(new ceres::HuberLoss(s))
                             : o_.robust == "cauchy" ? static_cast<ceres::LossFunction*>(new ceres::CauchyLoss(s))
                                                     : new DcsLoss(s);
    losses->emplace_back(l);
    return l;
  }

  PoseGraphBackendOptions o_;
  const Manifest* manifest_ = nullptr;
  bool planar_ = false;
  int threads_ = 1;
  std::vector<Node> nodes_;
  std::vector<Odo> odometry_;
  std::vector<LoopConstraint> constraints_;
  std::vector<std::pair<int, PositionFixRecord>> fixes_;
  std::vector<std::pair<int, LblRangeRecord>> ranges_;
  std::array<double, 2> range_model_ = {1.0, 0.0};  // s, c
};

}  // namespace

AUVSLAM_REGISTER_BACKEND("posegraph",
                         "Ceres pose-graph smoother over DR keyframes, loop closures, fixes and LBL ranges",
                         PoseGraphBackend);

}  // namespace auvslam
