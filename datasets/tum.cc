#include "datasets/tum.h"


#include <cmath>
#include <cstdio>
#include <string>

#include "datasets/dataset.h"
#include "datasets/number_format.h"

namespace auvslam {

namespace {
constexpr const char* kTumFields[8] = {"t",  "x",  "y",  "z",
                                       "qx", "qy", "qz", "qw"};
}  // namespace

bool TumReader::Open(const std::string& path) {
  path_ = path;
  if (!src_.Open(path)) return Fail(path + ": cannot open file");
  return true;
}

bool TumReader::Fail(const std::string& message) {
  status_ = Status::InvalidInput(message);
  return false;
}

bool TumReader::Next(GroundTruthPose* pose) {
  if (!status_.ok()) return false;
  while (src_.Next(&line_)) {
    if (IsBlank(line_) || line_.find_first_not_of(" \t") == line_.find('#'))
      continue;
    const long ln = src_.line_no();
    SplitBlanks(line_, &fields_);
    if (fields_.size() != 8)
      return Fail(Where(path_, ln) +
                  "expected 8 fields 't x y z qx qy qz qw', got " +
                  std::to_string(fields_.size()));
    double v[8];
    for (int i = 0; i < 8; ++i) {
      if (!ParseDouble(fields_[i], &v[i]))
        return Fail(Where(path_, ln, kTumFields[i]) + "not a number: '" +
                    std::string(fields_[i]) + "'");
      if (!std::isfinite(v[i]))
        return Fail(Where(path_, ln, kTumFields[i]) + "must be finite");
    }
    pose->t = Time::FromSeconds(v[0]);
    pose->position_m = Eigen::Vector3d(v[1], v[2], v[3]);
    pose->orientation = Eigen::Quaterniond(v[7], v[4], v[5], v[6]);
    const double n = pose->orientation.norm();
    if (std::abs(n - 1.0) > 1e-3)
      return Fail(Where(path_, ln, "qw") + "quaternion norm is " +
                  FormatDouble(n) + ", expected 1");
    if (have_last_ && pose->t <= last_t_)
      return Fail(Where(path_, ln, "t") + "time " +
                  FormatDouble(pose->t.seconds()) +
                  " s is not increasing (previous record: " +
                  FormatDouble(last_t_.seconds()) + " s)");
    have_last_ = true;
    last_t_ = pose->t;
    return true;
  }
  return false;
}

StampedPose ToStampedPose(const GroundTruthPose& p) {
  return {p.t, SE3(p.orientation, p.position_m), std::nullopt};
}

Status ReadTum(const std::string& path, std::vector<StampedPose>* poses) {
  poses->clear();
  TumReader reader;
  if (!reader.Open(path)) return reader.status();
  GroundTruthPose p;
  while (reader.Next(&p)) poses->push_back(ToStampedPose(p));
  return reader.status();
}

void AppendTumLine(Time t, const Eigen::Vector3d& p,
                   const Eigen::Quaterniond& q, std::string* text) {
  const double v[8] = {t.seconds(), p.x(), p.y(), p.z(),
                       q.x(),       q.y(), q.z(), q.w()};
  for (int i = 0; i < 8; ++i) {
    if (i) *text += ' ';
    AppendDouble(v[i], text);
  }
  *text += '\n';
}

// As WriteFileAtomically (a temporary file renamed into place), written a
// megabyte at a time rather than held whole.
Status WriteTum(const std::string& path,
                const std::vector<StampedPose>& poses) {
  return WriteFileAtomically(
      path, kTumHeader, poses.size(), [&](size_t k, std::string* text) {
        AppendTumLine(poses[k].t, poses[k].pose.translation(),
                      poses[k].pose.quaternion(), text);
      });
}

}  // namespace auvslam
