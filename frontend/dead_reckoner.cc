#include "frontend/dead_reckoner.h"

#include <cmath>

#include "datasets/se3.h"

namespace auvslam {

std::unique_ptr<DeadReckoner> MakeDeadReckoner(
    const Manifest& m, const NavFilterOptions& options) {
  if (m.Has(StreamKind::kDvl) && m.Has(StreamKind::kAttitude)) {
    const StreamInfo* dvl = m.Find(StreamKind::kDvl);
    const Eigen::Matrix3d R_body_dvl =
        QuaternionFromRollPitchYaw(dvl->mount.rpy_rad(0), dvl->mount.rpy_rad(1),
                                   dvl->mount.rpy_rad(2))
            .toRotationMatrix();
    return std::make_unique<NavigationDeadReckoner>(options, R_body_dvl);
  }
  if (m.Has(StreamKind::kOdometry2d))
    return std::make_unique<OdometryDeadReckoner>();
  return nullptr;
}

void NavigationDeadReckoner::Start(const StartPose& start) {
  Eigen::Matrix<double, 6, 1> pose0;
  pose0 << start.position_m, start.rpy_rad;
  ekf_.Initialize(start.t, pose0);
  ekf_.StartIncrement();
}

bool NavigationDeadReckoner::Take(const Event& e, FrontendSummary* sum) {
  switch (e.stream) {
    case StreamKind::kDvl:
      ekf_.UpdateDvl(std::get<DvlRecord>(e.record), R_body_dvl_);
      ++sum->dvl_updates;
      break;
    case StreamKind::kAttitude:
      ekf_.UpdateAttitude(std::get<AttitudeRecord>(e.record));
      ++sum->attitude_updates;
      heading_observed_ = true;
      break;
    case StreamKind::kDepth:
      ekf_.UpdateDepth(std::get<DepthRecord>(e.record));
      ++sum->depth_updates;
      break;
    default:
      break;
  }
  return false;
}

// The cloned-pose increment (stochastic cloning) and the directly observed
// states at t: attitude, depth and body velocity (Barkby et al. 2012 §3.1).
OdometryIncrement NavigationDeadReckoner::Cut(Time t) {
  OdometryIncrement out;
  ekf_.Predict(t);
  out.increment = ekf_.Increment();
  const NavigationEkf::Vec x = ekf_.state();
  out.rpy_rad = x.segment<3>(NavigationEkf::kRoll);
  out.depth_m = x(NavigationEkf::kZ);
  out.depth_std_m =
      std::sqrt(ekf_.covariance()(NavigationEkf::kZ, NavigationEkf::kZ));
  if (heading_observed_)
    out.yaw_std_rad =
        std::sqrt(ekf_.covariance()(NavigationEkf::kYaw, NavigationEkf::kYaw));
  out.velocity_body_mps = x.segment<3>(NavigationEkf::kU);
  ekf_.StartIncrement();
  return out;
}

void OdometryDeadReckoner::Start(const StartPose& start) {
  pose_ = start.Planar();
  from_ = last_ = start.t;
}

bool OdometryDeadReckoner::Take(const Event& e, FrontendSummary* sum) {
  if (e.stream != StreamKind::kOdometry2d) return false;
  const auto& o = std::get<Odometry2dRecord>(e.record);
  ++sum->odometry_records;
  in_record_ = true;
  rest_ = SE2(o.delta(0), o.delta(1), o.delta(2));
  rest_share_ = 1.0;
  record_cov_ = o.covariance;
  record_end_ = o.t;
  return true;
}

// A cut inside the record being taken splits it at the cut's time: the
// exact SE(2) split of the motion, the covariance shared in proportion to
// time.
OdometryIncrement OdometryDeadReckoner::Cut(Time t) {
  if (in_record_ && t > last_ && record_end_ > last_) {
    const double f = (t - last_).seconds() / (record_end_ - last_).seconds();
    const SE2 part = SE2::Exp(f * rest_.Log());
    Compose(part, record_cov_ * (f * rest_share_), t);
    rest_ = part.inverse() * rest_;
    rest_share_ *= 1 - f;
  }
  return EndIncrement();
}

OdometryIncrement OdometryDeadReckoner::CloseMotion() {
  Compose(rest_, record_cov_ * rest_share_, record_end_);
  in_record_ = false;
  return EndIncrement();
}

void OdometryDeadReckoner::Compose(const SE2& motion, const Eigen::Matrix3d& Q3,
                                   Time t_end) {
  const Eigen::Vector4d u(motion.x(), motion.y(), 0.0, motion.yaw());
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  const auto& se2 = kIncrementDxDyDyaw;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Q(se2[i], se2[j]) = Q3(i, j);
  Eigen::Vector4d pose_new, inc_new;
  Eigen::Matrix4d Jp, Ju;
  ComposePlanarPose(pose_.ToVector(), u, &pose_new, &Jp, &Ju);
  pose_ = PlanarPose::FromVector(pose_new);
  // Increment since the last cut: inc (+) u, inc taken as a pose in the
  // frame of the cut (the increment's order is the pose's).
  ComposePlanarPose(inc_, u, &inc_new, &Jp, &Ju);
  const Eigen::Matrix4d Pn =
      Jp * inc_cov_ * Jp.transpose() + Ju * Q * Ju.transpose();
  inc_cov_ = Pn;
  inc_ = inc_new;
  last_ = t_end;
}

OdometryIncrement OdometryDeadReckoner::EndIncrement() {
  OdometryIncrement out;
  out.increment.t_from = from_;
  out.increment.t_to = last_;
  out.increment.delta =
      SE2(inc_(IncrementLayout::kDx), inc_(IncrementLayout::kDy),
          inc_(IncrementLayout::kDyaw));
  out.increment.dz_m = inc_(IncrementLayout::kDz);
  out.increment.covariance = inc_cov_;
  out.rpy_rad = Eigen::Vector3d(0, 0, pose_.yaw_rad);
  out.depth_m = pose_.z_m;
  inc_.setZero();
  inc_cov_.setZero();
  from_ = last_;
  return out;
}

}  // namespace auvslam
