// Victoria Park (Kaess's iSAM text, from GTSAM):
//   ODOMETRY i j dx dy dth c_xx c_xy c_xt c_yy c_yt c_tt   (j = i + 1)
//   LANDMARK i k dx dy c_xx c_xy c_yy                      landmark k seen from
//   pose i
// Poses and landmarks share one id space (ids skip the landmarks), so
// ODOMETRY links the previous pose to the next pose id. There are no
// timestamps and no ground truth: the k-th pose is given time k * 0.1 s
// (metadata `time_per_pose_s`).
#include <cmath>
#include <map>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/text_lines.h"

namespace auvslam {

Status ImportVictoria(const ImportRequest& req, ImportSummary* sum) {
  TextLines src;
  Status s = src.Open(req.in_path);
  if (!s.ok()) return s;
  const double dt = 0.1;
  Manifest m;
  m.name = "victoria-park";
  m.description =
      "Victoria Park (ACFR): wheel odometry and tree landmarks, no ground "
      "truth (imported)";
  m.world_frame = "planar";
  for (StreamKind k : {StreamKind::kOdometry2d, StreamKind::kLandmarks})
    m.streams.push_back(
        {k, std::string(StreamName(k)) + StreamExtension(k), {}, 0});
  m.metadata["importer"] = "victoria";
  m.metadata["source"] = req.in_path;
  m.metadata["time_per_pose_s"] = "0.1";
  auto w = DatasetWriter::Create(req.out_dir, m, &s);
  if (!w) return s;
  std::string line;
  long last_pose = 0, odo = 0, lm = 0;
  std::map<long, double> pose_time = {{0, 0.0}};
  while (src.Next(&line)) {
    const auto f = SplitWhitespace(line);
    if (f.empty() || f[0][0] == '#') continue;
    if (f[0] == "ODOMETRY") {
      double v[11];
      static const char* kNames[11] = {"i",    "j",    "dx",   "dy",
                                       "dth",  "c_xx", "c_xy", "c_xt",
                                       "c_yy", "c_yt", "c_tt"};
      if (f.size() != 12)
        return Status::InvalidInput(src.Where("ODOMETRY") +
                                    "expected 11 values");
      for (int k = 0; k < 11; ++k)
        if (!FieldDouble(f, 1 + k, kNames[k], src, &v[k], &s)) return s;
      int j = 0;
      if (v[0] != last_pose || v[1] <= v[0] || !DoubleToInt(v[1], &j))
        return Status::InvalidInput(
            src.Where("i") + "odometry must start at the previous pose " +
            std::to_string(last_pose) + " and go to a later id");
      last_pose = j;
      const double t = static_cast<double>(pose_time.size()) * dt;
      pose_time[last_pose] = t;
      Odometry2dRecord o;
      o.t = Time::FromSeconds(t);
      o.delta = Eigen::Vector3d(v[2], v[3], v[4]);
      o.covariance << v[5], v[6], v[7], v[6], v[8], v[9], v[7], v[9], v[10];
      if (s = w->Write(o); !s.ok())
        return Status::InvalidInput(src.Where() + s.message());
      ++odo;
    } else if (f[0] == "LANDMARK") {
      double v[7];
      static const char* kNames[7] = {"i",    "k",    "dx",  "dy",
                                      "c_xx", "c_xy", "c_yy"};
      if (f.size() != 8)
        return Status::InvalidInput(src.Where("LANDMARK") +
                                    "expected 7 values");
      for (int k = 0; k < 7; ++k)
        if (!FieldDouble(f, 1 + k, kNames[k], src, &v[k], &s)) return s;
      int pose_id = -1;
      auto it = DoubleToInt(v[0], &pose_id) ? pose_time.find(pose_id)
                                            : pose_time.end();
      if (it == pose_time.end())
        return Status::InvalidInput(src.Where("i") +
                                    "landmark seen from an unknown pose");
      LandmarkObservation l;
      l.t = Time::FromSeconds(it->second);
      if (!(std::abs(v[1]) < 9.0e15) || v[1] != std::floor(v[1]))
        return Status::InvalidInput(src.Where("k") + "not an integer id");
      l.landmark_id = static_cast<int64_t>(v[1]);
      l.position_body_m = Eigen::Vector2d(v[2], v[3]);
      l.covariance_m2 << v[4], v[5], v[5], v[6];
      if (s = w->Write(l); !s.ok())
        return Status::InvalidInput(src.Where() + s.message());
      ++lm;
    } else {
      return Status::InvalidInput(src.Where("type") + "unknown line type '" +
                                  std::string(f[0]) + "'");
    }
  }
  sum->records["odometry2d"] = odo;
  sum->records["landmarks"] = lm;
  return w->Finish();
}

}  // namespace auvslam
