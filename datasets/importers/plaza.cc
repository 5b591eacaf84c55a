// CMU Plaza range-only data (Djugash & Singh; from GTSAM). `--in` is the path
// prefix (e.g. .../Plaza1): reads PREFIX_DR.txt (t, delta distance, delta
// heading), PREFIX_TD.txt (t, robot id, beacon id, range) and from
// PREFIX_.mat (MATLAB level 5) GT = [t x y theta] and TL = [id x y].
// Odometry: dx = d cos(dth/2), dy = d sin(dth/2), dyaw = dth, with the
// documented noise model sigma_t = 0.02 m + 5 % of d, sigma_r = 0.002 rad +
// 5 % of |dth| (the logs carry none); ranges get sigma = 0.25 m (UWB).
#include <cmath>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/mat5.h"
#include "datasets/importers/text_lines.h"
#include "datasets/se3.h"

namespace auvslam {

Status ImportPlaza(const ImportRequest& req, ImportSummary* sum) {
  const std::string prefix = req.in_path;
  std::map<std::string, MatMatrix> mat;
  Status s = ReadMat5(prefix + "_.mat", &mat);
  if (!s.ok()) return s;
  if (!mat.count("GT") || mat["GT"].cols < 4)
    return Status::InvalidInput(
        prefix + "_.mat: needs a matrix GT with columns [t x y theta]");
  if (!mat.count("TL") || mat["TL"].cols < 3)
    return Status::InvalidInput(
        prefix + "_.mat: needs a matrix TL with columns [id x y]");
  const MatMatrix& gt = mat["GT"];
  const MatMatrix& tl = mat["TL"];
  Manifest m;
  m.name = "plaza";
  m.description =
      "CMU Plaza range-only (UWB beacons, an LBL analogue): DR, ranges, "
      "GPS/total-station truth (imported)";
  m.world_frame = "planar";
  for (StreamKind k :
       {StreamKind::kGroundTruth, StreamKind::kOdometry2d, StreamKind::kLbl})
    m.streams.push_back(
        {k, std::string(StreamName(k)) + StreamExtension(k), {}, 0});
  for (int r = 0; r < tl.rows; ++r) {
    int id = 0;
    if (!DoubleToInt(tl.at(r, 0), &id) || m.FindBeacon(id))
      return Status::InvalidInput(prefix + "_.mat: TL row " +
                                  std::to_string(r + 1) +
                                  ": bad or duplicate beacon id");
    m.beacons.push_back({id, Eigen::Vector3d(tl.at(r, 1), tl.at(r, 2), 0)});
  }
  m.metadata["importer"] = "plaza";
  m.metadata["source"] = prefix;
  auto w = DatasetWriter::Create(req.out_dir, m, &s);
  if (!w) return s;
  long n_gt = 0, n_odo = 0, n_rng = 0;
  for (int r = 0; r < gt.rows; ++r) {
    GroundTruthPose g;
    g.t = Time::FromSeconds(gt.at(r, 0));
    g.position_m = Eigen::Vector3d(gt.at(r, 1), gt.at(r, 2), 0);
    g.orientation = QuaternionFromRollPitchYaw(0, 0, gt.at(r, 3));
    if (s = w->Write(g); !s.ok())
      return Status::InvalidInput(prefix + "_.mat: GT row " +
                                  std::to_string(r + 1) + ": " + s.message());
    ++n_gt;
  }
  {
    TextLines src;
    if (s = src.Open(prefix + "_DR.txt"); !s.ok()) return s;
    std::string line;
    while (src.Next(&line)) {
      const auto f = SplitWhitespace(line);
      if (f.empty()) continue;
      double t, d, dth;
      if (!FieldDouble(f, 0, "t", src, &t, &s) ||
          !FieldDouble(f, 1, "delta_distance", src, &d, &s) ||
          !FieldDouble(f, 2, "delta_heading", src, &dth, &s))
        return s;
      if (f.size() != 3)
        return Status::InvalidInput(src.Where() + "expected 3 fields");
      Odometry2dRecord o;
      o.t = Time::FromSeconds(t);
      o.delta =
          Eigen::Vector3d(d * std::cos(dth / 2), d * std::sin(dth / 2), dth);
      const double st = 0.02 + 0.05 * std::abs(d),
                   sr = 0.002 + 0.05 * std::abs(dth);
      o.covariance = Eigen::Vector3d(st * st, st * st, sr * sr).asDiagonal();
      if (s = w->Write(o); !s.ok())
        return Status::InvalidInput(src.Where("t") + s.message());
      ++n_odo;
    }
  }
  {
    TextLines src;
    if (s = src.Open(prefix + "_TD.txt"); !s.ok()) return s;
    // The range log is not time-ordered (e.g. Plaza1_TD.txt line 1989):
    // ranges are sorted by time (stable) before writing.
    std::vector<std::pair<double, LblRangeRecord>> all;
    std::string line;
    while (src.Next(&line)) {
      const auto f = SplitWhitespace(line);
      if (f.empty()) continue;
      double t, robot, beacon, range;
      if (!FieldDouble(f, 0, "t", src, &t, &s) ||
          !FieldDouble(f, 1, "robot_id", src, &robot, &s) ||
          !FieldDouble(f, 2, "beacon_id", src, &beacon, &s) ||
          !FieldDouble(f, 3, "range", src, &range, &s))
        return s;
      if (f.size() != 4)
        return Status::InvalidInput(src.Where() + "expected 4 fields");
      int beacon_id = 0;
      if (!DoubleToInt(beacon, &beacon_id) || !m.FindBeacon(beacon_id))
        return Status::InvalidInput(src.Where("beacon_id") + "beacon " +
                                    FormatDouble(beacon) + " is not in TL");
      if (range < 0)
        return Status::InvalidInput(src.Where("range") + "negative range");
      all.push_back(
          {t, LblRangeRecord{Time::FromSeconds(t), beacon_id, range, 0.25}});
    }
    std::stable_sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
      return a.first < b.first;
    });
    for (const auto& [t, r] : all) {
      if (s = w->Write(r); !s.ok())
        return Status::InvalidInput(prefix + "_TD.txt: " + s.message());
      ++n_rng;
    }
  }
  sum->records["groundtruth"] = n_gt;
  sum->records["odometry2d"] = n_odo;
  sum->records["lbl"] = n_rng;
  return w->Finish();
}

}  // namespace auvslam
