// `ekf-landmarks`: EKF-SLAM with point landmarks (state [x, y, yaw, l1x,
// l1y, ...]). DR increments predict the robot block; each batch of
// landmark observations taken at one time (relative positions in the body
// frame, z = R(yaw)^T (l - p)) is associated by the landmark ids
// (`association: id`) or, ignoring the ids, by nearest neighbour (`nn`) or
// joint compatibility branch and bound (`jcbb`, Neira & Tardos 2001) over
// the individually compatible landmarks; the associated ones are fused in
// one update; first sightings (id unknown, or no landmark
// within the new-landmark gate) initialise landmarks.
#include <cmath>
#include <limits>
#include <map>

#include "backend/backend.h"
#include "datasets/config_binder.h"
#include "datasets/pose_layout.h"
#include "filters/data_association.h"
#include "filters/kalman.h"
#include "frontend/backend_common.h"
#include "frontend/nav_filter.h"

namespace auvslam {
namespace {

struct LandmarkEkfOptions {
  std::string association = "id";  // id | nn | jcbb
  double individual_gate_prob = 0.99;
  double joint_gate_prob = 0.99;
  double new_landmark_prob =
      0.9999;  // unassociated beyond this gate from every landmark: new one
  int max_landmarks =
      500;  // the run fails beyond (the dense EKF is O(n^2) per update)
  // Multiplies the frontend's increment covariance (1: trust it as given).
  double odometry_cov_scale = 1.0;
  template <class B>
  void Bind(B& b) {
    b.Field("odometry_cov_scale", &odometry_cov_scale);
    b.Check(odometry_cov_scale > 0, "odometry_cov_scale", "must be > 0");
    b.Field("max_landmarks", &max_landmarks);
    b.OneOf("association", &association, {"id", "nn", "jcbb"});
    auto probability = [&](const char* key, double* p) {
      b.Field(key, p);
      b.Check(*p > 0 && *p < 1, key, "must be in (0, 1)");
    };
    probability("individual_gate_prob", &individual_gate_prob);
    probability("joint_gate_prob", &joint_gate_prob);
    probability("new_landmark_prob", &new_landmark_prob);
  }
};

class LandmarkEkfBackend : public Backend {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    x_ = Eigen::VectorXd(3);
    x_ << c.start.position_m.x(), c.start.position_m.y(), c.start.rpy_rad(2);
    P_ = Eigen::MatrixXd::Zero(3, 3);
    z_ = c.start.position_m.z();
    t_ = c.start.t;
    Record();
    return Status::Ok();
  }

  void Process(const FrontendEvent& e) override {
    if (!std::holds_alternative<LandmarkObservation>(e)) Flush();
    std::visit([this](const auto& x) { Handle(x); }, e);
  }

  Status Finish(BackendResult* result) override {
    nis_.Report(&result->summary.counters);
    result->nis_over_time = nis_.series;
    Flush();
    result->trajectory = std::move(trajectory_);
    if (failed_)
      return Status::RunFailed(
          "more than max_landmarks = " + std::to_string(o_.max_landmarks) +
          " landmarks (association '" + o_.association +
          "' keeps creating new ones)");
    result->summary.counters["landmarks"] =
        static_cast<double>((x_.size() - 3) / 2);
    result->summary.counters["observations_used"] = used_;
    result->summary.counters["observations_new_landmark"] = created_;
    result->summary.counters["observations_discarded"] = discarded_;
    result->summary.counters["state_dimension"] =
        static_cast<double>(x_.size());
    if (o_.association != "id") {
      // Purity against the log's ids: the share of the used observations
      // whose id is the most frequent id of the landmark they went to, and
      // how many distinct ids got their own landmark.
      long majority = 0, total = 0;
      std::map<int64_t, int> best_of_id;
      for (const auto& [lm, counts] : seen_ids_) {
        long best = 0, sum = 0;
        int64_t best_id = -1;
        for (const auto& [id, n] : counts) {
          sum += n;
          if (n > best) best = n, best_id = id;
        }
        majority += best, total += sum;
        best_of_id[best_id] = lm;
      }
      if (total > 0)
        result->summary.counters["association_purity"] =
            double(majority) / total;
      result->summary.counters["log_ids_recovered"] =
          static_cast<double>(best_of_id.size());
    }
    return Status::Ok();
  }

 private:
  void Handle(const OdometryIncrement& inc) {
    if (failed_) return;
    const PlanarIncrement& d = inc.increment;
    Eigen::Vector4d pose(x_(0), x_(1), z_, x_(2)), out;
    const Eigen::Vector4d u(d.delta.x(), d.delta.y(), d.dz_m, d.delta.yaw());
    Eigen::Matrix4d Jp, Ju;
    ComposePlanarPose(pose, u, &out, &Jp, &Ju);
    const auto& sel = kPlanarXyYaw;
    Eigen::Matrix3d F, G;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        F(i, j) = Jp(sel[i], sel[j]);
        G(i, j) = Ju(sel[i], kIncrementDxDyDyaw[j]);
      }
    const int n = static_cast<int>(x_.size());
    P_.topRows(3) = F * P_.topRows(3);
    P_.leftCols(3) = P_.leftCols(3) * F.transpose();
    P_.topLeftCorner<3, 3>() +=
        G * d.Se2Covariance() * G.transpose() * o_.odometry_cov_scale;
    // Only the robot block changed; the cross blocks are F P_rl and its
    // transpose, symmetric by construction.
    const Eigen::Matrix3d Prr = P_.topLeftCorner<3, 3>();
    P_.topLeftCorner<3, 3>() = 0.5 * (Prr + Prr.transpose());
    (void)n;
    x_(0) = out(0);
    x_(1) = out(1);
    x_(2) = out(3);
    z_ = out(2);
    t_ = d.t_to;
    Record();
  }
  void Handle(const LandmarkObservation& l) { batch_.push_back(l); }
  void Handle(const PositionFixRecord&) {}
  void Handle(const LblRangeRecord&) {}
  void Handle(const MultibeamPing&) {}
  void Handle(const FlsScan&) {}
  void Handle(const RangeScan2d&) {}
  void Handle(const LoopConstraint&) {}

  // h = R(yaw)^T (l - p) and its Jacobian over the state.
  void Predict(int lm, Eigen::Vector2d* h, Eigen::MatrixXd* H) const {
    const double c = std::cos(x_(2)), s = std::sin(x_(2));
    Eigen::Matrix2d RT;
    RT << c, s, -s, c;
    Eigen::Matrix2d dRT;
    dRT << -s, c, -c, -s;
    const Eigen::Vector2d d(x_(3 + 2 * lm) - x_(0), x_(4 + 2 * lm) - x_(1));
    *h = RT * d;
    *H = Eigen::MatrixXd::Zero(2, x_.size());
    H->block<2, 2>(0, 0) = -RT;
    H->col(2) = dRT * d;
    H->block<2, 2>(0, 3 + 2 * lm) = RT;
  }

  // The same over [x, y, yaw, l_x, l_y] only.
  void PredictBlock(int lm, Eigen::Vector2d* h,
                    Eigen::Matrix<double, 2, 5>* H) const {
    const double c = std::cos(x_(2)), s = std::sin(x_(2));
    Eigen::Matrix2d RT, dRT;
    RT << c, s, -s, c;
    dRT << -s, c, -c, -s;
    const Eigen::Vector2d d(x_(3 + 2 * lm) - x_(0), x_(4 + 2 * lm) - x_(1));
    *h = RT * d;
    H->block<2, 2>(0, 0) = -RT;
    H->col(2) = dRT * d;
    H->block<2, 2>(0, 3) = RT;
  }

  void Flush() {
    if (batch_.empty() || failed_) return;
    if ((x_.size() - 3) / 2 > o_.max_landmarks) {
      failed_ = true;
      batch_.clear();
      return;
    }
    const int m = static_cast<int>(batch_.size());
    std::vector<int> assign(m, -1);
    std::vector<bool> make_new(m, false);
    if (o_.association == "id") {
      for (int i = 0; i < m; ++i) {
        auto it = ids_.find(batch_[i].landmark_id);
        if (batch_[i].landmark_id < 0) {
          ++discarded_;
          continue;
        }
        if (it != ids_.end())
          assign[i] = it->second;
        else
          make_new[i] = true;
      }
    } else {
      Associate(&assign, &make_new);
    }
    // Which of the log's ids each landmark is seen with (association purity).
    for (int i = 0; i < m; ++i)
      if (assign[i] >= 0 && batch_[i].landmark_id >= 0)
        ++seen_ids_[assign[i]][batch_[i].landmark_id];
    // One stacked update for all associated observations.
    int k = 0;
    for (int a : assign) k += a >= 0;
    if (k > 0) {
      Eigen::VectorXd y(2 * k);
      Eigen::MatrixXd H(2 * k, x_.size()),
          R = Eigen::MatrixXd::Zero(2 * k, 2 * k);
      int r = 0;
      for (int i = 0; i < m; ++i) {
        if (assign[i] < 0) continue;
        Eigen::Vector2d h;
        Eigen::MatrixXd Hi;
        Predict(assign[i], &h, &Hi);
        y.segment<2>(r) = batch_[i].position_body_m - h;
        H.middleRows(r, 2) = Hi;
        R.block<2, 2>(r, r) = batch_[i].covariance_m2;
        r += 2;
      }
      const KalmanUpdateResult u = KalmanUpdate(y, H, R, &x_, &P_);
      nis_.Add(u, t_);
      x_(2) = WrapAngle(x_(2));
      if (u.applied) used_ += k;
    }
    // New landmarks: l = p + R(yaw) z, covariance by the Jacobians.
    for (int i = 0; i < m; ++i) {
      if (!make_new[i]) continue;
      const double c = std::cos(x_(2)), s = std::sin(x_(2));
      Eigen::Matrix2d Rm;
      Rm << c, -s, s, c;
      const Eigen::Vector2d zb = batch_[i].position_body_m;
      const Eigen::Vector2d l = x_.head<2>() + Rm * zb;
      Eigen::Matrix<double, 2, 3> Gr;
      Gr.leftCols<2>().setIdentity();
      Gr.col(2) =
          Eigen::Vector2d(-s * zb.x() - c * zb.y(), c * zb.x() - s * zb.y());
      const int n = static_cast<int>(x_.size());
      Eigen::VectorXd xn(n + 2);
      xn << x_, l;
      Eigen::MatrixXd Pn = Eigen::MatrixXd::Zero(n + 2, n + 2);
      Pn.topLeftCorner(n, n) = P_;
      Pn.block(n, 0, 2, n) = Gr * P_.topRows(3);
      Pn.block(0, n, n, 2) = Pn.block(n, 0, 2, n).transpose();
      Pn.block<2, 2>(n, n) = Gr * P_.topLeftCorner<3, 3>() * Gr.transpose() +
                             Rm * batch_[i].covariance_m2 * Rm.transpose();
      x_ = xn;
      P_ = Pn;
      if (batch_[i].landmark_id >= 0) {
        ids_.emplace(batch_[i].landmark_id, (n - 3) / 2);
        ++seen_ids_[(n - 3) / 2][batch_[i].landmark_id];
      }
      ++created_;
    }
    batch_.clear();
    Record();
  }

  // NN or JCBB over the landmarks individually compatible with each
  // observation (NIS from the 5 x 5 robot/landmark block of P: exact, and
  // cheap for every landmark); an observation compatible with none (beyond
  // the new-landmark gate from every landmark) starts a landmark, an
  // ambiguous one is discarded.
  void Associate(std::vector<int>* assign, std::vector<bool>* make_new) {
    const int m = static_cast<int>(batch_.size()),
              nl = static_cast<int>((x_.size() - 3) / 2);
    AssociationProblem p;
    p.num_observations = m;
    p.P = &P_;
    const double gate = ChiSquareQuantile(2, o_.individual_gate_prob);
    const double new_gate = ChiSquareQuantile(2, o_.new_landmark_prob);
    std::vector<double> min_nis(m, std::numeric_limits<double>::infinity());
    Eigen::Matrix<double, 5, 5> Pb;
    for (int i = 0; i < m; ++i) {
      p.R.push_back(batch_[i].covariance_m2);
      const Eigen::Vector2d zb = batch_[i].position_body_m;
      for (int j = 0; j < nl; ++j) {
        Eigen::Vector2d h;
        Eigen::Matrix<double, 2, 5> Hb;
        PredictBlock(j, &h, &Hb);
        const int idx[5] = {0, 1, 2, 3 + 2 * j, 4 + 2 * j};
        for (int r = 0; r < 5; ++r)
          for (int c = 0; c < 5; ++c) Pb(r, c) = P_(idx[r], idx[c]);
        const Eigen::Vector2d y = zb - h;
        const Eigen::Matrix2d S =
            Hb * Pb * Hb.transpose() + batch_[i].covariance_m2;
        const double nis = y.dot(S.ldlt().solve(y));
        min_nis[i] = std::min(min_nis[i], nis);
        if (nis > gate) continue;
        AssociationCandidate cand;
        cand.observation = i;
        cand.landmark = j;
        cand.innovation = y;
        Predict(j, &h, &cand.H);
        p.candidates.push_back(std::move(cand));
      }
    }
    // The association only involves the robot and the candidate landmarks:
    // solve it on that sub-state (the same NIS values, far smaller).
    std::vector<int> idx = {0, 1, 2};
    std::map<int, int> column;
    for (const AssociationCandidate& c : p.candidates)
      if (column.emplace(c.landmark, static_cast<int>(idx.size())).second)
        idx.push_back(3 + 2 * c.landmark), idx.push_back(4 + 2 * c.landmark);
    const int ns = static_cast<int>(idx.size());
    Eigen::MatrixXd Ps(ns, ns);
    for (int r = 0; r < ns; ++r)
      for (int c = 0; c < ns; ++c) Ps(r, c) = P_(idx[r], idx[c]);
    for (AssociationCandidate& c : p.candidates) {
      Eigen::MatrixXd Hs = Eigen::MatrixXd::Zero(2, ns);
      Hs.leftCols(3) = c.H.leftCols(3);
      Hs.middleCols(column[c.landmark], 2) =
          c.H.middleCols(3 + 2 * c.landmark, 2);
      c.H = std::move(Hs);
    }
    p.P = &Ps;
    *assign = o_.association == "nn"
                  ? NearestNeighbour(p, gate)
                  : JointCompatibility(p, gate, o_.joint_gate_prob);
    for (int i = 0; i < m; ++i) {
      if ((*assign)[i] < 0) {
        if (min_nis[i] > new_gate)
          (*make_new)[i] = true;
        else
          ++discarded_;
      }
    }
  }

  void Record() {
    AppendOrReplace(
        &trajectory_,
        PlanarTrajectoryPose(t_, Eigen::Vector3d(x_(0), x_(1), z_), 0, 0, x_(2),
                             P_.topLeftCorner(3, 3), kPose6XyYaw));
  }

  LandmarkEkfOptions o_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  double z_ = 0;
  Time t_;
  std::vector<LandmarkObservation> batch_;
  std::map<int64_t, int> ids_;
  std::vector<StampedPose> trajectory_;
  NisStats nis_;
  long used_ = 0, created_ = 0, discarded_ = 0;
  std::map<int, std::map<int64_t, long>>
      seen_ids_;  // landmark -> log id -> observations
  bool failed_ = false;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF(
    "ekf-landmarks",
    "EKF-SLAM with point landmarks (association by id, NN or JCBB)",
    LandmarkEkfBackend,
    [](const Manifest& m) { return m.Has(StreamKind::kLandmarks); });

}  // namespace auvslam
