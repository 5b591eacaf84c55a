// `ekf-landmarks`: EKF-SLAM with point landmarks (state [x, y, yaw, l1x,
// l1y, ...]). DR increments predict the robot block; each batch of
// landmark observations taken at one time (relative positions in the body
// frame, z = R(yaw)^T (l - p)) is associated by the landmark ids
// (`association: id`) or, ignoring the ids, by nearest neighbour (`nn`) or
// joint compatibility branch and bound (`jcbb`, Neira & Tardos 2001) over
// the individually compatible landmarks; the associated ones are fused in
// one update; first sightings (id unknown, or no landmark
// within the new-landmark gate) initialise landmarks.
// Ignoring the ids, a new landmark is tentative until `confirm_sightings`
// sightings confirm it, and is removed from the state if it is predicted
// inside the sensor's footprint but not seen `tentative_misses` times first
// (landmark quality, Dissanayake et al. 2001 §V); two landmarks whose
// difference passes the chi-square gate of its covariance are merged.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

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
  // nn / jcbb only. A new landmark is tentative until this many sightings
  // (its first included) confirm it (1: every new landmark is confirmed at
  // once). A tentative landmark is removed from the state after
  // `tentative_misses` scans (batches of sightings at one time) in which its predicted position is inside the
  // footprint of the sightings so far (their largest range and |bearing|)
  // but no sighting went to it. One that is never in view again stays
  // (`landmarks_tentative_at_end`).
  int confirm_sightings = 2;
  int tentative_misses = 2;
  // nn / jcbb only. Two landmarks whose difference d has d^T S^-1 d below
  // the chi-square(2) quantile of this probability (S the covariance of d,
  // their cross covariance included) are merged into the older one; 0
  // turns merging off.
  double merge_prob = 0.99;
  // Writes associations.csv in the output folder: one row per sighting,
  // in log order, with the landmark it ended in (see docs/METRICS.md).
  bool export_associations = false;
  template <class B>
  void Bind(B& b) {
    b.Field("odometry_cov_scale", &odometry_cov_scale);
    b.Check(odometry_cov_scale > 0, "odometry_cov_scale", "must be > 0");
    b.Field("confirm_sightings", &confirm_sightings);
    b.Check(confirm_sightings >= 1, "confirm_sightings", "must be >= 1");
    b.Field("tentative_misses", &tentative_misses);
    b.Check(tentative_misses >= 1, "tentative_misses", "must be >= 1");
    b.Field("merge_prob", &merge_prob);
    b.Check(merge_prob >= 0 && merge_prob < 1, "merge_prob",
            "must be in [0, 1)");
    b.Field("export_associations", &export_associations);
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
    long tentative_left = 0;
    for (const LandmarkInfo& l : lms_) tentative_left += !l.confirmed;
    result->trajectory = std::move(trajectory_);
    if (failed_)
      return Status::RunFailed(
          "more than max_landmarks = " + std::to_string(o_.max_landmarks) +
          " landmarks (association '" + o_.association +
          "' keeps creating new ones)");
    auto& c = result->summary.counters;
    c["landmarks"] = static_cast<double>(lms_.size());
    c["observations_used"] = used_;
    c["observations_new_landmark"] = created_;
    c["observations_discarded"] = discarded_;
    c["state_dimension"] = static_cast<double>(x_.size());
    if (o_.association != "id") {
      c["landmarks_tentative_removed"] =
          static_cast<double>(tentative_removed_);
      c["landmarks_tentative_at_end"] = static_cast<double>(tentative_left);
      c["landmarks_merged"] = static_cast<double>(merged_);
      // Purity against the log's ids: the share of the sightings in a
      // final landmark whose id is the most frequent id of that landmark,
      // and how many distinct ids are the majority id of some landmark.
      std::map<long, std::map<int64_t, long>> counts;  // landmark -> id -> n
      for (const Sighting& r : sightings_) {
        const long lm = Final(r.uid);
        if (lm >= 0 && r.log_id >= 0) ++counts[lm][r.log_id];
      }
      long majority = 0, total = 0;
      std::set<int64_t> majority_ids;
      for (const auto& [lm, ids] : counts) {
        long best = 0;
        int64_t best_id = -1;
        for (const auto& [id, n] : ids) {
          total += n;
          if (n > best) best = n, best_id = id;
        }
        majority += best;
        majority_ids.insert(best_id);
      }
      if (total > 0) c["association_purity"] = double(majority) / total;
      c["log_ids_recovered"] = static_cast<double>(majority_ids.size());
    }
    if (o_.export_associations) {
      // Final landmarks numbered 0.. in order of their uid.
      std::map<long, long> number;
      for (const LandmarkInfo& l : lms_) number[l.uid] = 0;
      long k = 0;
      for (auto& [uid, n] : number) n = k++;
      std::string csv = "t_s,log_id,x_body_m,y_body_m,landmark\n";
      char buf[160];
      for (const Sighting& r : sightings_) {
        const long lm = Final(r.uid);
        std::snprintf(buf, sizeof buf, "%.3f,%lld,%.9g,%.9g,%ld\n",
                      r.t.seconds(), static_cast<long long>(r.log_id),
                      r.z.x(), r.z.y(), lm >= 0 ? number.at(lm) : -1L);
        csv += buf;
      }
      result->files.push_back({"associations.csv", std::move(csv)});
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
    if (static_cast<int>(lms_.size()) > o_.max_landmarks) {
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
          assign[i] = it->second;  // slots never move without removals
        else
          make_new[i] = true;
      }
    } else {
      Associate(&assign, &make_new);
    }
    const size_t first_row = sightings_.size();
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d& z = batch_[i].position_body_m;
      footprint_range_m_ = std::max(footprint_range_m_, z.norm());
      footprint_bearing_rad_ =
          std::max(footprint_bearing_rad_, std::abs(std::atan2(z.y(), z.x())));
    }
    for (int i = 0; i < m; ++i)
      sightings_.push_back({batch_[i].t, batch_[i].landmark_id,
                            batch_[i].position_body_m,
                            assign[i] >= 0 ? lms_[assign[i]].uid : -1});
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
      if (u.applied) {
        used_ += k;
        for (int i = 0; i < m; ++i)
          if (assign[i] >= 0) {
            LandmarkInfo& l = lms_[assign[i]];
            if (++l.sightings >= o_.confirm_sightings) l.confirmed = true;
          }
      } else {
        for (int i = 0; i < m; ++i) sightings_[first_row + i].uid = -1;
      }
    }
    std::vector<int> fresh;  // slots created or updated in this batch
    for (int i = 0; i < m; ++i)
      if (assign[i] >= 0) fresh.push_back(assign[i]);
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
      LandmarkInfo info;
      info.uid = next_uid_++;
      info.created = t_;
      info.confirmed = o_.association == "id" || o_.confirm_sightings <= 1;
      lms_.push_back(info);
      if (batch_[i].landmark_id >= 0 && o_.association == "id")
        ids_.emplace(batch_[i].landmark_id, (n - 3) / 2);
      sightings_[first_row + i].uid = info.uid;
      fresh.push_back((n - 3) / 2);
      ++created_;
    }
    batch_.clear();
    if (o_.association != "id") {
      RemoveMissedTentative(assign, &fresh);
      MergeDuplicates(fresh);
    }
    Record();
  }

  // Counts a miss for every tentative landmark not seen in this batch whose
  // predicted body-frame position is inside the footprint, and removes
  // those with `tentative_misses` misses. Deleting a landmark's rows and
  // columns of x and P marginalises it out exactly. Updates `fresh`.
  void RemoveMissedTentative(const std::vector<int>& assign,
                             std::vector<int>* fresh) {
    std::vector<bool> seen(lms_.size(), false);
    for (int a : assign)
      if (a >= 0) seen[a] = true;
    for (int j : *fresh) seen[j] = true;  // created or seen in this batch
    for (int j = static_cast<int>(lms_.size()) - 1; j >= 0; --j) {
      LandmarkInfo& l = lms_[j];
      if (l.confirmed || seen[j]) continue;
      Eigen::Vector2d h;
      Eigen::Matrix<double, 2, 5> Hb;
      PredictBlock(j, &h, &Hb);
      if (h.norm() > footprint_range_m_ ||
          std::abs(std::atan2(h.y(), h.x())) > footprint_bearing_rad_)
        continue;
      if (++l.misses < o_.tentative_misses) continue;
      removed_.insert(l.uid);
      RemoveSlot(j);
      ++tentative_removed_;
      for (int& f : *fresh)
        if (f > j) --f;
    }
  }

  void RemoveSlot(int j) {
    const int n = static_cast<int>(x_.size()), a = 3 + 2 * j,
              tail = n - a - 2;
    if (tail > 0) {
      x_.segment(a, tail) = x_.segment(a + 2, tail).eval();
      P_.block(a, 0, tail, n) = P_.block(a + 2, 0, tail, n).eval();
      P_.block(0, a, n, tail) = P_.block(0, a + 2, n, tail).eval();
    }
    x_.conservativeResize(n - 2);
    P_.conservativeResize(n - 2, n - 2);
    lms_.erase(lms_.begin() + j);
  }

  // Merges each landmark of `slots` with every other landmark whose
  // difference passes the merge gate: the update l_a - l_b = 0 (a
  // near-perfect constraint) fuses their information, then the younger one
  // is marginalised out. Its sightings count towards the older one.
  void MergeDuplicates(std::vector<int> slots) {  // by value: a work list
    if (o_.merge_prob <= 0) return;
    const double gate = ChiSquareQuantile(2, o_.merge_prob);
    while (!slots.empty()) {
      const int a = slots.back();
      slots.pop_back();
      const int ia = 3 + 2 * a;
      int best = -1;
      double best_d = gate;
      for (int b = 0; b < static_cast<int>(lms_.size()); ++b) {
        if (b == a) continue;
        const int ib = 3 + 2 * b;
        const Eigen::Vector2d d = x_.segment<2>(ia) - x_.segment<2>(ib);
        const Eigen::Matrix2d S =
            P_.block<2, 2>(ia, ia) + P_.block<2, 2>(ib, ib) -
            P_.block<2, 2>(ia, ib) - P_.block<2, 2>(ib, ia);
        const double nis = d.dot(S.ldlt().solve(d));
        if (nis < best_d) best_d = nis, best = b;
      }
      if (best < 0) continue;
      const int keep = lms_[a].uid < lms_[best].uid ? a : best,
                drop = keep == a ? best : a;
      const int ik = 3 + 2 * keep, id = 3 + 2 * drop;
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, x_.size());
      H.block<2, 2>(0, ik).setIdentity();
      H.block<2, 2>(0, id) = -Eigen::Matrix2d::Identity();
      const Eigen::VectorXd y = x_.segment<2>(id) - x_.segment<2>(ik);
      const Eigen::MatrixXd R = 1e-9 * Eigen::MatrixXd::Identity(2, 2);
      const KalmanUpdateResult u = KalmanUpdate(y, H, R, &x_, &P_);
      if (!u.applied) continue;
      x_(2) = WrapAngle(x_(2));
      LandmarkInfo& k = lms_[keep];
      k.sightings += lms_[drop].sightings;
      if (k.sightings >= o_.confirm_sightings || lms_[drop].confirmed)
        k.confirmed = true;
      merged_into_[lms_[drop].uid] = k.uid;
      ++merged_;
      RemoveSlot(drop);
      // Slots after `drop` moved down by one; the kept one may merge again.
      for (int& s : slots)
        if (s > drop) --s;
      slots.erase(std::remove(slots.begin(), slots.end(), drop), slots.end());
      slots.push_back(keep > drop ? keep - 1 : keep);
    }
  }

  // The uid of the landmark a sighting's landmark ended in (-1: removed or
  // never associated).
  long Final(long uid) const {
    while (uid >= 0) {
      auto it = merged_into_.find(uid);
      if (it == merged_into_.end()) break;
      uid = it->second;
    }
    return uid < 0 || removed_.count(uid) ? -1 : uid;
  }

  // NN or JCBB over the landmarks individually compatible with each
  // observation (NIS from the 5 x 5 robot/landmark block of P: exact, and
  // cheap for every landmark); an observation compatible with none (beyond
  // the new-landmark gate from every landmark not taken by another
  // observation of the scan: one landmark gives at most one sighting per
  // scan) starts a landmark, an ambiguous one is discarded.
  void Associate(std::vector<int>* assign, std::vector<bool>* make_new) {
    const int m = static_cast<int>(batch_.size()),
              nl = static_cast<int>((x_.size() - 3) / 2);
    AssociationProblem p;
    p.num_observations = m;
    p.P = &P_;
    const double gate = ChiSquareQuantile(2, o_.individual_gate_prob);
    const double new_gate = ChiSquareQuantile(2, o_.new_landmark_prob);
    // (landmark, NIS) inside the new-landmark gate, per observation.
    std::vector<std::vector<std::pair<int, double>>> near(m);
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
        if (nis <= new_gate) near[i].emplace_back(j, nis);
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
    std::set<int> taken;
    for (int a : *assign)
      if (a >= 0) taken.insert(a);
    for (int i = 0; i < m; ++i) {
      if ((*assign)[i] >= 0) continue;
      bool ambiguous = false;
      for (const auto& [j, nis] : near[i]) ambiguous |= !taken.count(j);
      if (ambiguous)
        ++discarded_;
      else
        (*make_new)[i] = true;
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
  struct LandmarkInfo {
    long uid = 0;  // never reused; sightings refer to landmarks by it
    Time created;
    int sightings = 1;
    int misses = 0;  // in view and not seen, while tentative
    bool confirmed = false;
  };
  struct Sighting {
    Time t;
    int64_t log_id = -1;
    Eigen::Vector2d z;
    long uid = -1;  // the landmark it was fused in or started, -1 none
  };
  std::vector<LandmarkInfo> lms_;  // per landmark slot of the state
  std::vector<Sighting> sightings_;
  std::map<long, long> merged_into_;  // uid -> uid it was merged into
  std::set<long> removed_;            // uids of removed tentative landmarks
  long next_uid_ = 0, tentative_removed_ = 0, merged_ = 0;
  double footprint_range_m_ = 0, footprint_bearing_rad_ = 0;
  bool failed_ = false;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF(
    "ekf-landmarks",
    "EKF-SLAM with point landmarks (association by id, NN or JCBB)",
    LandmarkEkfBackend,
    [](const Manifest& m) { return m.Has(StreamKind::kLandmarks); });

}  // namespace auvslam
