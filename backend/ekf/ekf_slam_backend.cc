// `ekf`: EKF-SLAM with forward-looking sonar as in Mu et al. 2022 (Mu et al.
// 2022). State [x, y, psi] (plus depth, observed directly): prediction from
// the frontend's DVL increments with psi = psi_I, the attitude sensor's
// heading, P = F_X P F_X^T + F_U Q F_U^T (eq. 9-12, through PlanarPoseEkf
// and SetHeading); each FLS scan's first returns (the
// feature points, §3.2) are matched against the filter's own occupancy grid
// (PSO-GA by default, §3.3), the matched pose is the measurement with H = I
// (eq. 14-15) and the matcher's covariance, and the grid is then updated
// with the corrected pose (eq. 6-8). Loop-closure constraints (the file
// every backend reads) update the filter through stochastic cloning (Roman
// & Singh 2005): the pose at each constraint's t_from (the frontend's
// anchor increments) is cloned into the state, and the constraint is the
// current pose relative to that clone, gated like the scan matches.
#include <cmath>
#include <deque>
#include <memory>
#include <unordered_map>

#include "backend/backend.h"
#include "backend/ekf/heading_options.h"
#include "datasets/config_binder.h"
#include "datasets/planar_pose.h"
#include "datasets/pose_layout.h"
#include "filters/kalman.h"
#include "frontend/backend_common.h"
#include "frontend/navigation_errors.h"
#include "frontend/occupancy_grid.h"
#include "frontend/pose_filter.h"
#include "frontend/scan_matcher.h"

namespace auvslam {
namespace {

struct EkfSlamOptions {
  std::string matcher = "pso-ga";  // pso-ga | ga | exhaustive | bnb
  bool refine = false;             // Ceres sub-cell refinement after the search
  // Exhaustive search only: at most this many fitness evaluations per scan
  // (the grid is coarsened to fit; ScanMatcherOptions). 0: the full grid
  // (map resolution, yaw step of one cell at the farthest point). To
  // compare at equal cost, use PSO-GA's matcher_evaluations_per_scan.
  long exhaustive_max_evaluations = 0;
  // ekf: eq. (9)-(12) linearised; ukf: the prediction through the unscented
  // transform (Mu et al. 2022 §4.2). The scan-match update has H = I (linear),
  // so the Kalman update is the same for both.
  std::string filter = "ekf";
  // absolute: eq. (9) as written, psi = psi_I: after every prediction the
  // heading state is the attitude sensor's absolute heading (odometry-only
  // logs have none and chain it); increments: the heading is chained from
  // the DR increments like the position, so it drifts like integrated gyros.
  std::string heading = "absolute";
  // > 0 (with heading: increments): a yaw-rate bias state b with this prior
  // and stationary std, deg/h, Gauss-Markov with correlation time
  // gyro_bias_tau_s. The chained heading then loses b dt per step, and the
  // matches estimate b (PlanarPoseEkf::AddYawRateBias). 0: no bias state,
  // as in Mu et al. 2022. Use the gyro's bias spec (turn-on bias /
  // instability).
  double gyro_bias_std_degph = 0;
  double gyro_bias_tau_s = 3600;
  double map_size_m = 300;  // square map centred on the start
  // 0.1 m cells and the range bin as the hit band (OccupancyGrid::InsertRay;
  // docs/BENCHMARKS.md, "Scan matchers").
  double resolution_m = 0.1;
  int warmup_scans = 10;  // scans inserted before matching starts
  // Search window: 3 sigma of the filter, clamped. The floor -1 (default)
  // is 0.5 m, and 1.5 m for FLS scans with the gyro bias state: the
  // filter's sigma is relative to its own map and overconfident, and before
  // the bias is learned the drift outgrew a 0.5 m window and the filter lost
  // lock for good; without the state a 1.5 m floor is worse
  // (docs/BENCHMARKS.md, "`ekf` on a gyro-integrated heading").
  double window_min_m = -1, window_max_m = 3.0;
  double window_yaw_min_rad = 0.05, window_yaw_max_rad = 0.2;
  double min_score = 0.5;
  double gate_prob = 0.999;  // Mahalanobis gate of the match (3 dof)
  double measurement_cov_scale = 1.0;
  // What a scan match measures. absolute (default): the pose in the map's
  // frame, H = I (Mu et al. 2022 eq. 14-15): the map is taken as exact, so
  // the covariance is the pose relative to the filter's own map and the
  // map's placement error is never in it. keyframe: the pose relative to
  // the keyframe whose scans the matched points hit (a delayed-state EKF,
  // Roman & Singh 2005; Eustice et al. 2006): each keyframe's pose is
  // cloned into the state, each scan entering the map remembers its
  // keyframe and its pose relative to it (with that relative pose's
  // covariance at the time, added to the match's), and the match updates
  // the current pose against the clone, so the map's placement error stays
  // a state with its correlations.
  std::string match_update = "absolute";
  // keyframe: a matched scan becomes a keyframe (its pose cloned) when the
  // last keyframe is at least this old, s.
  double keyframe_every_s = 5.0;
  // A scan enters the grid this long after it was matched (0: at once, as
  // in Mu et al. 2022). Matching only against older scans weakens the scan-to-
  // scan correlation of the matches, which the filter treats as
  // independent. -1 (default): for FLS scans, whose matches are coarse,
  // 30 s, and 15 s with the gyro bias state, which must see the drift again
  // soon to learn it; 0 for laser scans, whose matches are fine, where
  // waiting only leaves new ground unmatched (docs/BENCHMARKS.md, "EKF
  // family").
  double map_delay_s = -1;
  // The navigation errors of the heading sensor and the DVL as filter
  // states (PlanarPoseEkf::AddNavigationErrors; keys as in dr; all 0:
  // none). With filter: ekf only (the unscented prediction has no model of
  // them).
  NavigationErrorOptions errors;
  // Loop-closure constraints: used when a constraints file is given (the
  // pose at each t_from cloned into the state; from the start time, the
  // start pose, which the filter holds exactly). t_from and t_to must fall
  // this close to a cloned pose and to the current pose (the frontend cuts
  // increments at both, so they agree to rounding).
  bool use_constraints = true;
  double constraint_time_tolerance_s = 0.01;
  double constraint_gate_prob = 0.999;  // chi-square gate (3 dof); 0: none
  template <class B>
  void Bind(B& b) {
    b.OneOf("matcher", &matcher, {"exhaustive", "ga", "pso-ga", "bnb"});
    b.Field("refine", &refine);
    b.Field("exhaustive_max_evaluations", &exhaustive_max_evaluations);
    b.Check(
        exhaustive_max_evaluations == 0 || exhaustive_max_evaluations >= 300,
        "exhaustive_max_evaluations",
        "must be 0 or >= 300 (its covariance alone takes 245)");
    b.OneOf("filter", &filter, {"ekf", "ukf"});
    errors.Bind(b);
    errors.BindDvlVelocity(b);
    b.Check(filter == "ekf" || !errors.any(), "filter",
            "the navigation-error states need filter: ekf");
    BindHeadingAndGyroBias(b, &heading, &gyro_bias_std_degph, &gyro_bias_tau_s);
    b.Field("map_size_m", &map_size_m);
    b.Field("resolution_m", &resolution_m);
    b.Check(map_size_m > 0 && resolution_m > 0, "map_size_m",
            "map_size_m and resolution_m must be > 0");
    b.Field("warmup_scans", &warmup_scans);
    b.Field("window_min_m", &window_min_m);
    b.Field("window_max_m", &window_max_m);
    b.Check((window_min_m >= 0 || window_min_m == -1) && window_max_m > 0,
            "window_min_m",
            "window_min_m must be >= 0, or -1 (0.5 m; FLS with "
            "gyro_bias_std_degph > 0: 1.5 m), and window_max_m > 0");
    b.Field("window_yaw_min_rad", &window_yaw_min_rad);
    b.Field("window_yaw_max_rad", &window_yaw_max_rad);
    b.Field("min_score", &min_score);
    b.Check(min_score >= 0 && min_score <= 1, "min_score", "must be in [0, 1]");
    b.Field("gate_prob", &gate_prob);
    b.Field("measurement_cov_scale", &measurement_cov_scale);
    b.OneOf("match_update", &match_update, {"absolute", "keyframe"});
    b.Field("keyframe_every_s", &keyframe_every_s);
    b.Check(keyframe_every_s > 0, "keyframe_every_s", "must be > 0");
    b.Field("map_delay_s", &map_delay_s);
    b.Check(map_delay_s >= 0 || map_delay_s == -1, "map_delay_s",
            "must be >= 0, or -1 (FLS: 30 s, 15 s with "
            "gyro_bias_std_degph > 0; laser: 0)");
    b.Field("use_constraints", &use_constraints);
    b.Field("constraint_time_tolerance_s", &constraint_time_tolerance_s);
    b.Check(constraint_time_tolerance_s >= 0, "constraint_time_tolerance_s",
            "must be >= 0");
    b.Field("constraint_gate_prob", &constraint_gate_prob);
    b.Check(constraint_gate_prob == 0 || (constraint_gate_prob > 0.9 &&
                                          constraint_gate_prob < 1),
            "constraint_gate_prob", "must be 0 (no gate) or in (0.9, 1)");
  }
};

class EkfSlamBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    ScanMatcherOptions mo;
    mo.method = o_.matcher;
    mo.min_score = o_.min_score;
    mo.refine = o_.refine;
    mo.exhaustive_max_evaluations = o_.exhaustive_max_evaluations;
    matcher_ = ScanMatcher::Create(mo);
    seed_ = c.seed;
    OccupancyGridOptions go;
    go.resolution_m = o_.resolution_m;
    const int n = static_cast<int>(o_.map_size_m / o_.resolution_m);
    grid_ = std::make_unique<OccupancyGrid>(
        go, c.start.position_m.x() - o_.map_size_m / 2,
        c.start.position_m.y() - o_.map_size_m / 2, n, n);
    if (o_.match_update == "keyframe") {
      provenance_nx_ = (n + kProvenanceCells - 1) / kProvenanceCells;
      provenance_.assign(static_cast<size_t>(provenance_nx_) * provenance_nx_,
                         -1);
    }
    filter_.Initialize(c.start.t, c.start.Planar(), Eigen::Matrix4d::Zero());
    start_t_ = c.start.t;
    const PlanarPose p0 = c.start.Planar();
    start_xy_yaw_ << p0.x_m, p0.y_m, p0.yaw_rad;
    filter_.AddYawRateBias(o_.gyro_bias_std_degph * M_PI / 180 / 3600,
                           o_.gyro_bias_tau_s);
    o_.errors.AddTo(&filter_);  // after the gyro bias: its own indices
    // The -1 defaults per sensor; with the gyro bias state, FLS scans enter
    // the map sooner and are searched wider (see the options).
    const bool bias = o_.gyro_bias_std_degph > 0;
    auto resolve = [](double v, double dflt) { return v >= 0 ? v : dflt; };
    fls_ = {resolve(o_.map_delay_s, bias ? 15.0 : 30.0),
            resolve(o_.window_min_m, bias ? 1.5 : 0.5)};
    laser_ = {resolve(o_.map_delay_s, 0.0), resolve(o_.window_min_m, 0.5)};
    rp_ = c.start.rpy_rad.head<2>();
    Record(c.start.t);
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    for (const Pending& p : pending_)
      InsertPending(p);  // the delayed scans join the output map
    pending_.clear();
    result->trajectory = std::move(trajectory_);
    GridMap m;
    m.kind = "occupancy";
    m.x0_m = grid_->x0() + grid_->resolution() / 2;
    m.y0_m = grid_->y0() + grid_->resolution() / 2;
    m.cell_m = grid_->resolution();
    m.nx = grid_->nx();
    m.ny = grid_->ny();
    m.values = grid_->ProbabilityImage();
    result->map = std::move(m);
    result->summary.counters["scans"] = scans_;
    result->summary.counters["scan_matches_used"] = used_;
    result->summary.counters["scan_matches_rejected"] =
        rejected_;  // failed + gated
    result->summary.counters["scan_matches_failed"] =
        failed_;  // the matcher found no pose above min_score
    result->summary.counters["scan_matches_gated"] =
        rejected_ - failed_;  // outside the Mahalanobis gate
    if (o_.gyro_bias_std_degph > 0)
      result->summary.counters["gyro_bias_final_degph"] =
          filter_.yaw_rate_bias() * 180 / M_PI * 3600;
    if (o_.errors.any()) {
      // The estimated errors: b(psi) at the final heading, deg, and s.
      result->summary.counters["heading_error_final_deg"] =
          filter_.heading_error(filter_.pose().yaw_rad) * 180 / M_PI;
      result->summary.counters["dvl_scale_error"] = filter_.dvl_scale_error();
    }
    result->summary.counters["time_match_s"] =
        match_seconds_;  // wall time of scan matching
    if (matches_ > 0)
      result->summary.counters["matcher_evaluations_per_scan"] =
          static_cast<double>(evaluations_) / matches_;
    if (nis_n_ > 0) result->summary.counters["nis_mean"] = nis_sum_ / nis_n_;
    if (o_.match_update == "keyframe") {
      result->summary.counters["keyframes"] = keyframes_;
      // Matches whose points hit no mapped scan (not applied).
      result->summary.counters["scan_matches_unanchored"] = unanchored_;
    }
    if (constraints_seen_ > 0 && o_.use_constraints) {
      result->summary.counters["loop_closures_used"] = lc_used_;
      // Gated out, or (of those) unplaced: no clone at t_from or the
      // current pose not at t_to.
      result->summary.counters["loop_closures_rejected"] = lc_rejected_;
      result->summary.counters["loop_closures_unplaced"] = lc_unplaced_;
      result->summary.counters["clones"] = filter_.num_clones();
      if (lc_used_ > 0)
        result->summary.counters["loop_closure_nis_mean"] =
            lc_nis_sum_ / lc_used_;
    }
    return Status::Ok();
  }

 private:
  struct Pending {
    Time t;
    SE2 pose;
    std::vector<Eigen::Vector2d> pts;
    double range_resolution_m;
    int scan_id;  // match_update keyframe: its MapScan, else -1
  };
  // match_update keyframe: a scan in the map, relative to its keyframe.
  struct MapScan {
    int keyframe = -1;                           // clone id
    Eigen::Vector3d placed, delta;               // [x, y, yaw]
    Eigen::Matrix3d delta_cov = Eigen::Matrix3d::Zero();
  };
  // Provenance cells are this many grid cells wide.
  static constexpr int kProvenanceCells = 4;
  std::vector<MapScan> map_scans_;
  std::vector<int> provenance_;  // map scan first hitting each coarse cell
  int provenance_nx_ = 0;
  int keyframe_ = -1;
  Time keyframe_t_;
  long keyframes_ = 0, unanchored_ = 0;
  void Handle(const OdometryIncrement& inc) {
    if (o_.filter != "ukf" || !filter_.PredictUnscented(inc.increment))
      filter_.Predict(inc.increment);  // eq. (9)-(12)
    ApplyObservedStates(inc, o_.heading == "absolute",
                        &filter_);  // eq. (9)-(10): psi = psi_I
    rp_ = inc.rpy_rad.head<2>();
    Record(inc.increment.t_to);
    // A constraint will start here: keep this pose (stochastic cloning).
    if (inc.anchor && o_.use_constraints &&
        (clone_t_.empty() || inc.increment.t_to > clone_t_.back())) {
      clone_id_.push_back(filter_.ClonePose());
      clone_t_.push_back(inc.increment.t_to);
    }
  }
  // The current pose relative to the clone at t_from (Roman & Singh 2005).
  void Handle(const LoopConstraint& lc) {
    ++constraints_seen_;
    if (!o_.use_constraints) return;
    const double tol = 1e-6 + o_.constraint_time_tolerance_s;
    int best = -1;
    double bd = tol;
    for (size_t k = 0; k < clone_t_.size(); ++k) {
      const double dt = std::abs((clone_t_[k] - lc.t_from).seconds());
      if (dt <= bd) bd = dt, best = static_cast<int>(k);
    }
    // From the start: the start pose is exact (zero initial covariance),
    // and the frontend has no increment ending there to clone.
    const bool from_start = std::abs((start_t_ - lc.t_from).seconds()) < bd;
    if ((best < 0 && !from_start) ||
        std::abs((lc.t_to - filter_.time()).seconds()) > tol) {
      ++lc_rejected_, ++lc_unplaced_;
      return;
    }
    const Eigen::Vector3d z = lc.XyYaw();
    const Eigen::Matrix3d R = lc.XyYawCovariance();
    const double gate = o_.constraint_gate_prob > 0
                            ? ChiSquareQuantile(3, o_.constraint_gate_prob)
                            : 0.0;
    const KalmanUpdateResult u =
        from_start ? filter_.UpdateRelativeToFixedPose(start_xy_yaw_, z, R, gate)
                   : filter_.UpdateRelativePose(clone_id_[best], z, R, gate);
    if (!u.applied) {
      ++lc_rejected_;
      return;
    }
    ++lc_used_;
    lc_nis_sum_ += u.nis;
    Record(filter_.time());
  }
  void Handle(const FlsScan& f) {
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = 0; i < f.bearing_rad.size(); ++i)
      if (f.first_return_m[i] > 0)
        pts.emplace_back(f.first_return_m[i] * std::cos(f.bearing_rad[i]),
                         f.first_return_m[i] * std::sin(f.bearing_rad[i]));
    MatchAndInsert(f.t, pts, f.range_resolution_m(), fls_.map_delay_s,
                   fls_.window_min_m);
  }
  // 2-D laser or profiling-sonar scans: their returns are the feature points.
  void Handle(const RangeScan2d& r) {
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = 0; i < r.ranges_m.size(); ++i) {
      const double a = r.angle_min_rad + i * r.angle_increment_rad;
      if (r.ranges_m[i] > 0 && r.ranges_m[i] < r.range_max_m)
        pts.emplace_back(r.ranges_m[i] * std::cos(a),
                         r.ranges_m[i] * std::sin(a));
    }
    MatchAndInsert(r.t, pts, 0.0, laser_.map_delay_s, laser_.window_min_m);
  }
  // range_resolution_m: the scan's range bin (the hit band of the inverse
  // sensor model); map_delay_s, window_min_m: the resolved options.
  void MatchAndInsert(Time t, const std::vector<Eigen::Vector2d>& pts,
                      double range_resolution_m, double map_delay_s,
                      double window_min_m) {
    ++scans_;
    if (pts.size() < 10) return;
    const PlanarPose x = filter_.pose();
    SE2 pose = x.ToSe2();
    if (scans_ > o_.warmup_scans) {
      std::vector<Eigen::Vector2d> world;
      for (const auto& p : pts) world.push_back(pose * p);
      const Eigen::Matrix4d& P = filter_.covariance();
      const double wxy =
          std::clamp(3 * std::sqrt(std::max(P(0, 0), P(1, 1))), window_min_m,
                     std::max(window_min_m, o_.window_max_m));
      const double wyaw = std::clamp(
          3 * std::sqrt(P(3, 3)), o_.window_yaw_min_rad, o_.window_yaw_max_rad);
      const BinaryGrid sub =
          grid_->Binarize(0.6, world, wxy + 2.0);  // the local submap (§3.2)
      ScanMatchRequest req;
      req.points_body = &pts;
      req.prior = pose;
      req.window = Eigen::Vector3d(wxy, wxy, wyaw);
      req.seed = seed_ * 7919 + static_cast<uint64_t>(scans_);
      const ScanMatchResult m = matcher_->Match(sub, req);
      match_seconds_ += m.summary.time_s;
      evaluations_ += m.summary.evaluations;
      ++matches_;
      if (m.success && o_.match_update == "keyframe") {
        UpdateAgainstKeyframe(m, pts);
        pose = filter_.pose().ToSe2();
      } else if (m.success) {
        // eq. (14)-(15): z = [x, y, psi], H = I on those states.
        Eigen::VectorXd y(3);
        y << m.pose.x() - x.x_m, m.pose.y() - x.y_m,
            WrapAngle(m.pose.yaw() - x.yaw_rad);
        Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 4);
        H(0, 0) = H(1, 1) = H(2, 3) = 1;
        const Eigen::MatrixXd R = m.covariance * o_.measurement_cov_scale;
        const KalmanUpdateResult u =
            filter_.UpdatePose(y, H, R, ChiSquareQuantile(3, o_.gate_prob));
        (u.applied ? used_ : rejected_)++;
        if (u.applied) {
          nis_sum_ += u.nis;
          ++nis_n_;
          pose = filter_.pose().ToSe2();
          Record(t);
        }
      } else {
        ++rejected_, ++failed_;
      }
    }
    int scan_id = -1;
    if (o_.match_update == "keyframe") scan_id = RememberMapScan(t);
    // Map update with the corrected pose, map_delay_s later.
    pending_.push_back({t, pose, pts, range_resolution_m, scan_id});
    while (!pending_.empty() &&
           (t - pending_.front().t).seconds() >= map_delay_s) {
      InsertPending(pending_.front());
      pending_.pop_front();
    }
  }
  void InsertPending(const Pending& p) {
    grid_->InsertScan(p.pose, p.pts, {}, p.range_resolution_m);
    if (p.scan_id < 0) return;
    // The coarse cells this scan's returns reach first remember it.
    for (const auto& b : p.pts) {
      const int c = ProvenanceCell(p.pose * b);
      if (c >= 0 && provenance_[c] < 0) provenance_[c] = p.scan_id;
    }
  }
  int ProvenanceCell(const Eigen::Vector2d& w) const {
    int i, j;
    if (!grid_->Cell(w, &i, &j)) return -1;
    return (j / kProvenanceCells) * provenance_nx_ + i / kProvenanceCells;
  }

  // match_update: keyframe. Clones the pose when the last keyframe is
  // keyframe_every_s old, and returns the id of the scan at time t, which
  // remembers its keyframe, its pose and its pose relative to the keyframe
  // with that relative pose's covariance now.
  int RememberMapScan(Time t) {
    if (keyframe_ < 0 || (t - keyframe_t_).seconds() >= o_.keyframe_every_s) {
      keyframe_ = filter_.ClonePose();
      keyframe_t_ = t;
      ++keyframes_;
    }
    const PlanarPose p = filter_.pose();
    MapScan ms;
    ms.keyframe = keyframe_;
    ms.placed << p.x_m, p.y_m, p.yaw_rad;
    const Eigen::MatrixXd& P = filter_.full_covariance();
    const int c = filter_.clone_index(keyframe_);
    const Eigen::Vector3d k = filter_.clone(keyframe_);
    Eigen::Vector4d rel;
    Eigen::Matrix4d Ja, Jb;
    RelativePlanarPose(Eigen::Vector4d(k(0), k(1), 0, k(2)),
                       Eigen::Vector4d(p.x_m, p.y_m, 0, p.yaw_rad), &rel, &Ja,
                       &Jb);
    ms.delta << rel(0), rel(1), rel(3);
    // J = [J_keyframe, J_pose] over the states (c, c+1, c+2) and (0, 1, 3).
    const std::array<int, 3> rows = {0, 1, 3}, cols = {0, 1, 3};
    const std::array<int, 3> ik = {c, c + 1, c + 2}, ip = {0, 1, 3};
    Eigen::Matrix<double, 3, 6> J;
    std::array<int, 6> idx;
    for (int a = 0; a < 3; ++a) {
      idx[a] = ik[a];
      idx[a + 3] = ip[a];
      for (int b = 0; b < 3; ++b) {
        J(a, b) = Ja(rows[a], cols[b]);
        J(a, b + 3) = Jb(rows[a], cols[b]);
      }
    }
    Eigen::Matrix<double, 6, 6> S;
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 6; ++b) S(a, b) = P(idx[a], idx[b]);
    ms.delta_cov = J * S * J.transpose();
    ms.delta_cov = 0.5 * (ms.delta_cov + ms.delta_cov.transpose());
    map_scans_.push_back(ms);
    return static_cast<int>(map_scans_.size()) - 1;
  }

  // The match m (the pose in the map's frame) as the current pose relative
  // to the keyframe of the map scan that most of its points hit:
  // z = delta (+) (placed^-1 m.pose), R = J_r R_m J_r^T + J_d Sigma_d J_d^T.
  void UpdateAgainstKeyframe(const ScanMatchResult& m,
                             const std::vector<Eigen::Vector2d>& pts) {
    std::unordered_map<int, int> votes;
    for (const auto& b : pts) {
      const int c = ProvenanceCell(m.pose * b);
      if (c >= 0 && provenance_[c] >= 0) ++votes[provenance_[c]];
    }
    int best = -1, most = 0;
    for (const auto& [id, n] : votes)
      if (n > most || (n == most && id < best)) best = id, most = n;
    if (best < 0) {
      ++rejected_, ++unanchored_;
      return;
    }
    const MapScan& ms = map_scans_[best];
    Eigen::Vector4d r4, z4;
    Eigen::Matrix4d Ja, Jb, Jd, Jr;
    RelativePlanarPose(
        Eigen::Vector4d(ms.placed(0), ms.placed(1), 0, ms.placed(2)),
        Eigen::Vector4d(m.pose.x(), m.pose.y(), 0, m.pose.yaw()), &r4, &Ja,
        &Jb);
    ComposePlanarPose(Eigen::Vector4d(ms.delta(0), ms.delta(1), 0, ms.delta(2)),
                      r4, &z4, &Jd, &Jr);
    const std::array<int, 3> sel = {0, 1, 3};
    Eigen::Matrix3d Jb3, Jd3, Jr3;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        Jb3(a, b) = Jb(sel[a], sel[b]);
        Jd3(a, b) = Jd(sel[a], sel[b]);
        Jr3(a, b) = Jr(sel[a], sel[b]);
      }
    const Eigen::Matrix3d Rm = m.covariance * o_.measurement_cov_scale;
    const Eigen::Matrix3d Rr = Jb3 * Rm * Jb3.transpose();
    Eigen::Matrix3d R = Jr3 * Rr * Jr3.transpose() +
                        Jd3 * ms.delta_cov * Jd3.transpose();
    R = 0.5 * (R + R.transpose());
    const KalmanUpdateResult u = filter_.UpdateRelativePose(
        ms.keyframe, Eigen::Vector3d(z4(0), z4(1), z4(3)), R,
        ChiSquareQuantile(3, o_.gate_prob));
    (u.applied ? used_ : rejected_)++;
    if (!u.applied) return;
    nis_sum_ += u.nis;
    ++nis_n_;
    Record(filter_.time());
  }
  // EKF-SLAM as in Mu et al. 2022 uses navigation and scans (and here the
  // loop-closure constraints).
  void Handle(const PositionFixRecord&) {}
  void Handle(const LblRangeRecord&) {}
  void Handle(const LandmarkObservation&) {}
  void Handle(const MultibeamPing&) {}

  void Record(Time t) {
    AppendOrReplace(&trajectory_, PlanarTrajectoryPose(t, filter_, rp_));
  }

  struct SensorDefaults {
    double map_delay_s, window_min_m;  // the options with their -1 resolved
  };
  SensorDefaults fls_{30.0, 0.5}, laser_{0.0, 0.5};
  std::deque<Pending> pending_;  // matched scans waiting for map_delay_s
  EkfSlamOptions o_;
  std::unique_ptr<ScanMatcher> matcher_;
  std::unique_ptr<OccupancyGrid> grid_;
  PlanarPoseEkf filter_;
  Eigen::Vector2d rp_ = Eigen::Vector2d::Zero();
  std::vector<StampedPose> trajectory_;
  uint64_t seed_ = 1;
  long scans_ = 0, used_ = 0, rejected_ = 0, failed_ = 0, nis_n_ = 0,
       matches_ = 0, evaluations_ = 0;
  double match_seconds_ = 0, nis_sum_ = 0;
  // The constraints' clones: their times, increasing, and clone ids.
  std::vector<Time> clone_t_;
  std::vector<int> clone_id_;
  Time start_t_;
  Eigen::Vector3d start_xy_yaw_ = Eigen::Vector3d::Zero();
  long constraints_seen_ = 0, lc_used_ = 0, lc_rejected_ = 0, lc_unplaced_ = 0;
  double lc_nis_sum_ = 0;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF("ekf",
                            "EKF-SLAM with FLS or laser scan matching (PSO-GA) "
                            "against its own occupancy grid (Mu et al. 2022)",
                            EkfSlamBackend, [](const Manifest& m) {
                              return m.Has(StreamKind::kFls) ||
                                     m.Has(StreamKind::kScan2d);
                            });

}  // namespace auvslam
