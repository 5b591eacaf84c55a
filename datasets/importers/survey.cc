#include "datasets/importers/survey.h"

#include <algorithm>
#include <cmath>

#include "datasets/se2.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

// Index of the sample of `v` (increasing t_s) nearest to t.
template <typename T>
size_t NearestSample(const std::vector<T>& v, double t) {
  auto it = std::lower_bound(v.begin(), v.end(), t,
                             [](const T& s, double x) { return s.t_s < x; });
  if (it == v.end()) return v.size() - 1;
  if (it == v.begin()) return 0;
  const size_t k = static_cast<size_t>(it - v.begin());
  return (t - v[k - 1].t_s <= v[k].t_s - t) ? k - 1 : k;
}

template <typename T>
long DropNonIncreasing(std::vector<T>* v) {
  std::vector<T> kept;
  kept.reserve(v->size());
  for (const T& s : *v)
    if (kept.empty() || s.t_s > kept.back().t_s) kept.push_back(s);
  const long dropped = static_cast<long>(v->size() - kept.size());
  *v = std::move(kept);
  return dropped;
}

Eigen::Vector3d LocalPosition(const SurveyFix& f, const UtmLocalFrame& frame) {
  const Eigen::Vector2d xy = frame.ToLocal(f.lat_deg, f.lon_deg);
  return Eigen::Vector3d(xy.x(), xy.y(), f.depth_m);
}

// The world-frame velocity at fix k: central difference of the fixes about
// span/2 before and after (one-sided at the ends); false when the fixes
// around k do not span a positive time.
bool VelocityAt(const std::vector<Eigen::Vector3d>& p,
                const std::vector<SurveyFix>& fixes, size_t k, double span_s,
                Eigen::Vector3d* v) {
  size_t a = k, b = k;
  while (a > 0 && fixes[k].t_s - fixes[a].t_s < span_s / 2) --a;
  while (b + 1 < fixes.size() && fixes[b].t_s - fixes[k].t_s < span_s / 2) ++b;
  const double dt = fixes[b].t_s - fixes[a].t_s;
  if (a == b || dt <= 0) return false;
  *v = (p[b] - p[a]) / dt;
  return true;
}

}  // namespace

Status SurveyFrame(const std::string& path, const SurveyNavigation& nav,
                   UtmLocalFrame* frame) {
  const SurveyFix& o = nav.fixes.front();
  if (!UtmLocalFrame::At(o.lat_deg, o.lon_deg, frame))
    return Status::InvalidInput(path + ": record " + std::to_string(o.record) +
                                ": the first fix is not a geodetic position");
  for (const SurveyFix& f : nav.fixes)
    if (!frame->ToLocal(f.lat_deg, f.lon_deg).allFinite())
      return Status::InvalidInput(
          path + ": record " + std::to_string(f.record) + ": latitude " +
          std::to_string(f.lat_deg) + ", longitude " +
          std::to_string(f.lon_deg) + " deg is outside UTM zone " +
          std::to_string(frame->zone) + " of the first fix");
  return Status::Ok();
}

bool CheckLatLon(double lat_deg, double lon_deg, const std::string& where,
                 Status* status) {
  if (std::abs(lat_deg) <= 84 && std::abs(lon_deg) <= 180) return true;
  *status = Status::InvalidInput(
      where + "latitude " + std::to_string(lat_deg) + ", longitude " +
      std::to_string(lon_deg) +
      " deg: not a UTM position (|lat| <= 84, |lon| <= 180)");
  return false;
}

Status LoadSurveyOptions(const ImportRequest& request,
                         SurveyImportOptions* options) {
  return LoadOptions(request.config, options);
}

Manifest SurveyManifest(const std::string& format, const std::string& source,
                        const SurveyImportOptions& options,
                        const UtmLocalFrame& frame, bool has_depth,
                        bool multibeam) {
  Manifest m;
  m.name = format;
  m.description = format == "gsf" ? "GSF swath bathymetry survey (imported)"
                                  : "XTF sonar survey (imported)";
  std::vector<StreamKind> kinds = {StreamKind::kGroundTruth,
                                   StreamKind::kAttitude, StreamKind::kDvl};
  if (has_depth) kinds.push_back(StreamKind::kDepth);
  if (multibeam) kinds.push_back(StreamKind::kMultibeam);
  for (StreamKind k : kinds) {
    StreamInfo info{k, std::string(StreamName(k)) + StreamExtension(k), {}, 0};
    if (k == StreamKind::kMultibeam) {
      info.mount.lever_arm_m = options.multibeam_lever_arm_m;
      info.mount.rpy_rad = options.multibeam_rpy_deg * kRadPerDeg;
    }
    m.streams.push_back(info);
  }
  m.metadata["importer"] = format;
  m.metadata["source"] = source;
  m.metadata["dvl"] = "velocity over ground from the position fixes";
  frame.Describe(&m.metadata);
  return m;
}

void KeepIncreasingTimes(SurveyNavigation* nav, ImportSummary* summary) {
  summary->records["fixes_dropped_repeated_time"] =
      DropNonIncreasing(&nav->fixes);
  summary->records["attitude_dropped_repeated_time"] =
      DropNonIncreasing(&nav->attitude);
}

Status WriteSurveyNavigation(const SurveyNavigation& nav,
                             const UtmLocalFrame& frame,
                             const SurveyImportOptions& options,
                             DatasetWriter* writer, ImportSummary* summary) {
  std::vector<Eigen::Vector3d> p;
  p.reserve(nav.fixes.size());
  for (const SurveyFix& f : nav.fixes) p.push_back(LocalPosition(f, frame));
  long n_dvl = 0;
  for (size_t k = 0; k < nav.fixes.size(); ++k) {
    const SurveyFix& f = nav.fixes[k];
    const SurveyAttitude& a = nav.attitude[NearestSample(nav.attitude, f.t_s)];
    const Eigen::Quaterniond q =
        QuaternionFromRollPitchYaw(a.roll_rad, a.pitch_rad, a.yaw_rad);
    GroundTruthPose g{Time::FromSeconds(f.t_s), p[k], q};
    if (Status s = writer->Write(g); !s.ok()) return s;
    if (nav.has_depth) {
      if (Status s = writer->Write(DepthRecord{g.t, f.depth_m, 0.1}); !s.ok())
        return s;
    }
    DvlRecord d;
    d.t = g.t;
    Eigen::Vector3d v_world;
    d.valid = VelocityAt(p, nav.fixes, k, options.velocity_span_s, &v_world);
    if (d.valid) d.velocity_body_mps = q.conjugate() * v_world;
    d.velocity_std_mps = Eigen::Vector3d::Constant(options.velocity_std_mps);
    if (Status s = writer->Write(d); !s.ok()) return s;
    ++n_dvl;
  }
  for (const SurveyAttitude& s : nav.attitude) {
    AttitudeRecord a;
    a.t = Time::FromSeconds(s.t_s);
    a.roll_rad = s.roll_rad;
    a.pitch_rad = s.pitch_rad;
    a.yaw_rad = WrapAngle(s.yaw_rad);
    a.std_rad =
        Eigen::Vector3d(options.attitude_std_deg, options.attitude_std_deg,
                        options.heading_std_deg) *
        kRadPerDeg;
    a.rate_std_radps = 0;  // the files give no body rates
    if (Status st = writer->Write(a); !st.ok()) return st;
  }
  summary->records["groundtruth"] = static_cast<long>(nav.fixes.size());
  summary->records["attitude"] = static_cast<long>(nav.attitude.size());
  summary->records["dvl"] = n_dvl;
  if (nav.has_depth)
    summary->records["depth"] = static_cast<long>(nav.fixes.size());
  return Status::Ok();
}

double TrackLengthM(const SurveyNavigation& nav, const UtmLocalFrame& frame) {
  double len = 0;
  for (size_t k = 1; k < nav.fixes.size(); ++k)
    len += (frame.ToLocal(nav.fixes[k].lat_deg, nav.fixes[k].lon_deg) -
            frame.ToLocal(nav.fixes[k - 1].lat_deg, nav.fixes[k - 1].lon_deg))
               .norm();
  return len;
}

void AddSurveyFigures(const SurveyNavigation& nav, const UtmLocalFrame& frame,
                      Manifest* manifest) {
  manifest->metadata["duration_s"] =
      FormatDouble(nav.fixes.back().t_s - nav.fixes.front().t_s);
  manifest->metadata["track_length_m"] = FormatDouble(TrackLengthM(nav, frame));
}

Status WriteMultibeam(const std::vector<MultibeamPing>& pings,
                      DatasetWriter* writer, ImportSummary* summary) {
  long written = 0, beams = 0;
  double last = -1e300;
  for (const MultibeamPing& p : pings) {
    if (p.t.seconds() <= last) continue;
    last = p.t.seconds();
    if (Status s = writer->Write(p); !s.ok()) return s;
    ++written;
    beams += static_cast<long>(p.beams.size());
  }
  summary->records["multibeam"] = written;
  summary->records["multibeam_beams"] = beams;
  summary->records["multibeam_dropped_repeated_time"] =
      static_cast<long>(pings.size()) - written;
  return Status::Ok();
}

}  // namespace auvslam
