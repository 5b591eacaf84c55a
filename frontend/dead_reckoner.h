// The dead reckoning the frontend cuts into increments, behind one
// interface with two variants:
//   NavigationDeadReckoner  the navigation EKF on DVL, attitude and depth
//                           (Barkby et al. 2012 §3.1, eq. 1): an increment
//                           can end at any time (the EKF predicts to it).
//   OdometryDeadReckoner    planar odometry records composed one after the
//                           other, for logs that only carry odometry: an
//                           increment ends where a record ends, or inside
//                           the record being taken (an exact SE(2) split).
// Frontend::Run merges the dataset's events, the cuts (constraints and
// their anchors) and the reckoner's increments into one time-ordered stream.
#ifndef AUVSLAM_FRONTEND_DEAD_RECKONER_H_
#define AUVSLAM_FRONTEND_DEAD_RECKONER_H_

#include <Eigen/Core>
#include <memory>

#include "datasets/dataset.h"
#include "datasets/planar_pose.h"
#include "frontend/frontend.h"
#include "frontend/nav_filter.h"

namespace auvslam {

class DeadReckoner {
 public:
  virtual ~DeadReckoner() = default;
  // The FrontendSummary::mode this variant reports.
  virtual const char* mode() const = 0;
  // Starts at the start pose (called at the first event at or after it).
  virtual void Start(const StartPose& start) = 0;
  // Takes a navigation record; other records are ignored. Returns true
  // when the record is a motion ending at its time that the frontend closes
  // with CloseMotion(), after cutting inside it with Cut().
  virtual bool Take(const Event& e, FrontendSummary* summary) = 0;
  // Ends the pending increment at `t` and starts the next one. Where `t`
  // cannot end an increment (odometry, no record being taken or `t` at or
  // before its last end) the pending increment ends where it can.
  virtual OdometryIncrement Cut(Time t) = 0;
  // Composes the rest of the record Take() returned true for, and ends the
  // pending increment at its time.
  virtual OdometryIncrement CloseMotion() = 0;
  // True when an increment can end at any time: then one ends before
  // every observation and at least every keyframe interval.
  virtual bool cuts_anywhere() const = 0;
  // The time of the latest navigation information.
  virtual Time time() const = 0;
};

// The variant the dataset's streams allow: the navigation EKF with dvl and
// attitude streams, else odometry with an odometry2d stream, else null.
std::unique_ptr<DeadReckoner> MakeDeadReckoner(const Manifest& manifest,
                                               const NavFilterOptions& options);

class NavigationDeadReckoner : public DeadReckoner {
 public:
  NavigationDeadReckoner(const NavFilterOptions& options,
                         const Eigen::Matrix3d& R_body_dvl)
      : ekf_(options), R_body_dvl_(R_body_dvl) {}
  const char* mode() const override { return "dvl-ekf"; }
  void Start(const StartPose& start) override;
  bool Take(const Event& e, FrontendSummary* summary) override;
  OdometryIncrement Cut(Time t) override;
  OdometryIncrement CloseMotion() override { return Cut(ekf_.time()); }
  bool cuts_anywhere() const override { return true; }
  Time time() const override { return ekf_.time(); }

 private:
  NavigationEkf ekf_;
  Eigen::Matrix3d R_body_dvl_;
  bool heading_observed_ = false;  // an attitude record has been applied
};

class OdometryDeadReckoner : public DeadReckoner {
 public:
  const char* mode() const override { return "odometry"; }
  void Start(const StartPose& start) override;
  bool Take(const Event& e, FrontendSummary* summary) override;
  OdometryIncrement Cut(Time t) override;
  OdometryIncrement CloseMotion() override;
  bool cuts_anywhere() const override { return false; }
  Time time() const override { return last_; }

 private:
  // Composes the motion u (covariance Q3 over [dx, dy, dyaw]) ending at
  // t_end into the pose and the pending increment.
  void Compose(const SE2& motion, const Eigen::Matrix3d& Q3, Time t_end);
  // The pending increment [from_, last_], then a new one from last_.
  OdometryIncrement EndIncrement();

  PlanarPose pose_;
  // The increment since the last cut, [dx, dy, dz, dyaw], and its
  // covariance.
  Eigen::Vector4d inc_ = Eigen::Vector4d::Zero();
  Eigen::Matrix4d inc_cov_ = Eigen::Matrix4d::Zero();
  Time from_, last_;
  // The record being taken: the motion not yet composed, the share of the
  // record's covariance it carries, and the record's end.
  bool in_record_ = false;
  SE2 rest_;
  double rest_share_ = 1.0;
  Eigen::Matrix3d record_cov_ = Eigen::Matrix3d::Zero();
  Time record_end_;
};

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_DEAD_RECKONER_H_
