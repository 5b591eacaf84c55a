// `fix-reset`: dead reckoning from the frontend's increments whose position
// is reset to every absolute position fix (GPS at the surface, USBL), the
// simplest aided navigation. Heading: the frontend's absolute heading where
// an attitude sensor observes it (yaw_std_rad > 0), else chained from the
// increments. It has no options; it ignores ranges, landmarks, pings, scans
// and constraints.
#include <utility>
#include <variant>
#include <vector>

#include "backend/backend.h"
#include "datasets/se2.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

class FixResetBackend : public Backend {
 public:
  Status Start(const BackendContext& c) override {
    if (!c.config.Keys().empty())
      return Status::InvalidInput("fix-reset has no options (got '" +
                                  c.config.Keys().front() + "')");
    pose_ = SE2(c.start.position_m.head<2>(), c.start.rpy_rad(2));
    depth_m_ = c.start.position_m.z();
    rpy_rad_ = c.start.rpy_rad;
    Record(c.start.t);
    return Status::Ok();
  }
  void Process(const FrontendEvent& e) override {
    if (const auto* inc = std::get_if<OdometryIncrement>(&e)) {
      pose_ = pose_ * inc->increment.delta;
      if (inc->yaw_std_rad > 0)
        pose_ = SE2(pose_.translation(), inc->rpy_rad(2));
      depth_m_ = inc->depth_m;
      rpy_rad_ = inc->rpy_rad;
      Record(inc->t());
    } else if (const auto* fix = std::get_if<PositionFixRecord>(&e)) {
      pose_ = SE2(fix->position_m.head<2>(), pose_.yaw());
      ++fixes_;
      Record(fix->t);
    }
  }
  Status Finish(BackendResult* result) override {
    result->trajectory = std::move(trajectory_);
    result->summary.counters["fixes_used"] = fixes_;
    return Status::Ok();
  }

 private:
  // One pose per time: a fix at an increment's time replaces its pose.
  void Record(Time t) {
    const SE3 pose =
        SE3::FromRollPitchYaw(Eigen::Vector3d(pose_.x(), pose_.y(), depth_m_),
                              rpy_rad_(0), rpy_rad_(1), pose_.yaw());
    if (!trajectory_.empty() && !(trajectory_.back().t < t))
      trajectory_.back() = {trajectory_.back().t, pose, std::nullopt};
    else
      trajectory_.push_back({t, pose, std::nullopt});
  }

  SE2 pose_;
  double depth_m_ = 0;
  Eigen::Vector3d rpy_rad_ = Eigen::Vector3d::Zero();
  double fixes_ = 0;
  std::vector<StampedPose> trajectory_;
};

}  // namespace

AUVSLAM_REGISTER_BACKEND("fix-reset",
                         "dead reckoning reset to every GPS/USBL fix (the "
                         "out-of-tree example)",
                         FixResetBackend);

}  // namespace auvslam
