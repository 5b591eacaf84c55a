// CARMEN laser logs (plain or gzip):
//   FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp host
//   logger_timestamp
// (180 beams over 180 degrees). ODOM/PARAM/NEFF lines are skipped: the
// FLASER odometry fields give one odometry increment per scan. The Radish
// logs are SLAM-corrected, so with `reference = flaser` the FLASER poses
// become groundtruth.tum, and `odometry_noise_seed >= 0` replaces the
// odometry by DR integrated from the reference motion with seeded noise:
//   per run: scale factor s ~ N(1, 0.01), heading drift b ~ N(0, 0.3 deg/m);
//   per step of length d and rotation a: dx, dy += N(0, (0.01 + 0.02 d)^2),
//   dth += N(0, (0.2 deg + 0.02 |a|)^2) + b d.
// The odometry covariance written is that same per-step noise model.
// FLASER lines whose timestamp does not increase are dropped and counted
// (`dropped_out_of_order_scans` in the summary); a log where more than 5 %
// do is refused, unless `time_base = index:HZ` puts FLASER record k (from
// 0) at k / HZ seconds (every record kept, the ipc_timestamp ignored; the
// manifest's metadata says `time_base: index:HZ`).
#include <algorithm>
#include <cmath>
#include <utility>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/text_lines.h"
#include "datasets/random.h"
#include "datasets/se2.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

// The synthetic clock of `time_base` ("index:HZ"): *hz > 0 scans per
// second, or 0 when time_base is empty (the log's own timestamps).
Status ParseTimeBase(const std::string& time_base, double* hz) {
  *hz = 0;
  if (time_base.empty()) return Status::Ok();
  const std::string prefix = "index:";
  if (time_base.rfind(prefix, 0) != 0 ||
      !ParseDouble(time_base.substr(prefix.size()), hz) ||
      !std::isfinite(*hz) || !(*hz > 0))
    return Status::InvalidInput(
        "--time-base must be 'index:HZ' with HZ > 0 scans per second, got '" +
        time_base + "'");
  return Status::Ok();
}

Status CheckRequest(const ImportRequest& req) {
  if (!req.reference.empty() && req.reference != "flaser")
    return Status::InvalidInput(
        "--reference must be 'flaser' (or absent), got '" + req.reference +
        "'");
  if (req.odometry_noise_seed >= 0 && req.reference != "flaser")
    return Status::InvalidInput(
        "--odometry-noise needs --reference flaser (the noise is added to the "
        "reference motion)");
  return Status::Ok();
}

Manifest CarmenManifest(const ImportRequest& req, bool with_ref) {
  Manifest m;
  m.name = "carmen";
  m.description =
      "CARMEN laser log (Radish): real 2D laser scans" +
      std::string(with_ref ? ", FLASER (SLAM-corrected) poses as reference"
                           : "") +
      " (imported)";
  m.world_frame = "planar";
  if (with_ref)
    m.streams.push_back({StreamKind::kGroundTruth, "groundtruth.tum", {}, 0});
  m.streams.push_back({StreamKind::kOdometry2d, "odometry2d.csv", {}, 0});
  m.streams.push_back({StreamKind::kScan2d, "scan2d.bin", {}, 0});
  m.metadata["importer"] = "carmen";
  m.metadata["source"] = req.in_path;
  if (req.odometry_noise_seed >= 0)
    m.metadata["odometry_noise_seed"] = std::to_string(req.odometry_noise_seed);
  if (!req.time_base.empty()) m.metadata["time_base"] = req.time_base;
  return m;
}

// One FLASER line: the ranges and the fields after them.
struct Flaser {
  std::vector<float> ranges_m;
  // x, y, theta (the SLAM-corrected pose), odom_x, odom_y, odom_theta,
  // ipc_timestamp (s).
  double v[7];
};

Status ParseFlaser(const std::vector<std::string_view>& f, const TextLines& src,
                   Flaser* fl) {
  Status s;
  double nd;
  if (!FieldDouble(f, 1, "n", src, &nd, &s)) return s;
  int n = 0;
  if (!DoubleToInt(nd, &n) || n < 1 || n > 4096)
    return Status::InvalidInput(src.Where("n") + "bad beam count");
  if (f.size() < static_cast<size_t>(2 + n + 6 + 1))
    return Status::InvalidInput(src.Where("FLASER") + "line too short for " +
                                std::to_string(n) + " ranges");
  fl->ranges_m.resize(n);
  for (int i = 0; i < n; ++i) {
    double r;
    if (!FieldDouble(f, 2 + i, "range", src, &r, &s)) return s;
    fl->ranges_m[i] = static_cast<float>(r);
  }
  static const char* kNames[7] = {
      "x", "y", "theta", "odom_x", "odom_y", "odom_theta", "ipc_timestamp"};
  for (int k = 0; k < 7; ++k)
    if (!FieldDouble(f, 2 + n + k, kNames[k], src, &fl->v[k], &s)) return s;
  return Status::Ok();
}

// The odometry written: the FLASER odometry increments, or (seed >= 0) the
// reference increments with the seeded noise of the file comment.
class OdometryModel {
 public:
  explicit OdometryModel(int64_t seed)
      : noisy_(seed >= 0),
        rng_(static_cast<uint64_t>(std::max<int64_t>(0, seed))) {
    scale_ = 1.0 + 0.01 * rng_.Gaussian();
    drift_ = 0.3 * M_PI / 180.0 * rng_.Gaussian();
  }

  // The increment from the previous scan to this one, with the per-step
  // noise model as covariance.
  Odometry2dRecord Step(Time t, const SE2& prev_ref, const SE2& prev_odo,
                        const SE2& ref, const SE2& odo) {
    SE2 d = Between(noisy_ ? prev_ref : prev_odo, noisy_ ? ref : odo);
    const double len = d.translation().norm(), rot = std::abs(d.yaw());
    const double st = 0.01 + 0.02 * len, sr = 0.2 * M_PI / 180 + 0.02 * rot;
    if (noisy_) {
      const Eigen::Vector3d n =
          GaussianVector<3>(rng_, Eigen::Vector3d(st, st, sr));
      d = SE2(scale_ * d.x() + n(0), scale_ * d.y() + n(1),
              d.yaw() + n(2) + drift_ * len);
    }
    Odometry2dRecord o;
    o.t = t;
    o.delta = Eigen::Vector3d(d.x(), d.y(), d.yaw());
    o.covariance = Eigen::Vector3d(st * st, st * st, sr * sr).asDiagonal();
    return o;
  }

 private:
  bool noisy_;
  Rng rng_;
  double scale_;  // per-run scale factor
  double drift_;  // per-run heading drift, rad per metre
};

// What the import loop carries from one FLASER line to the next.
struct ScanState {
  bool have_prev = false;
  SE2 prev_ref, prev_odo;
  double prev_t = -1e300;
  long scans = 0, dropped = 0, first_dropped_line = 0;
};

// Writes one FLASER line's records: the reference pose (with_ref), the
// odometry from the previous scan (if any) and the scan.
Status WriteScan(bool with_ref, Flaser&& fl, const TextLines& src,
                 OdometryModel* odometry, ScanState* st, DatasetWriter* w) {
  const double* v = fl.v;
  RangeScan2d scan;
  scan.ranges_m = std::move(fl.ranges_m);
  scan.t = Time::FromSeconds(v[6]);
  scan.angle_min_rad = static_cast<float>(-M_PI / 2);
  scan.angle_increment_rad =
      static_cast<float>(M_PI / static_cast<int>(scan.ranges_m.size()));
  scan.range_max_m = 80.0f;
  const SE2 ref(v[0], v[1], v[2]), odo(v[3], v[4], v[5]);
  Status s;
  if (with_ref) {
    GroundTruthPose g;
    g.t = scan.t;
    g.position_m = Eigen::Vector3d(v[0], v[1], 0);
    g.orientation = QuaternionFromRollPitchYaw(0, 0, v[2]);
    if (s = w->Write(g); !s.ok())
      return Status::InvalidInput(src.Where() + s.message());
  }
  if (st->have_prev) {
    const Odometry2dRecord o =
        odometry->Step(scan.t, st->prev_ref, st->prev_odo, ref, odo);
    if (s = w->Write(o); !s.ok())
      return Status::InvalidInput(src.Where() + s.message());
  }
  if (s = w->Write(scan); !s.ok())
    return Status::InvalidInput(src.Where() + s.message());
  st->have_prev = true;
  st->prev_ref = ref;
  st->prev_odo = odo;
  ++st->scans;
  return Status::Ok();
}

// Refuses a log with no scans or with more than 5 % of its FLASER
// timestamps not increasing.
Status CheckTimeBase(const std::string& path, const ScanState& st) {
  if (st.scans == 0) return Status::InvalidInput(path + ": no FLASER lines");
  if (st.dropped * 20 > st.scans + st.dropped) {
    // More than 5 % unusable (orebro's timestamps are all 0): refuse rather
    // than import a fraction of the log.
    return Status::InvalidInput(
        Where(path, st.first_dropped_line, "ipc_timestamp") +
        std::to_string(st.dropped) + " of " +
        std::to_string(st.scans + st.dropped) +
        " FLASER timestamps do not increase; the log has no usable time base "
        "(--time-base index:HZ imports it on a synthetic clock, record k at "
        "k / HZ s)");
  }
  return Status::Ok();
}

}  // namespace

Status ImportCarmen(const ImportRequest& req, ImportSummary* sum) {
  Status s = CheckRequest(req);
  if (!s.ok()) return s;
  double hz;
  if (s = ParseTimeBase(req.time_base, &hz); !s.ok()) return s;
  const bool with_ref = req.reference == "flaser";
  TextLines src;
  if (s = src.Open(req.in_path); !s.ok()) return s;
  auto w =
      DatasetWriter::Create(req.out_dir, CarmenManifest(req, with_ref), &s);
  if (!w) return s;
  OdometryModel odometry(req.odometry_noise_seed);
  ScanState st;
  std::string line;
  long records = 0;  // FLASER lines read
  while (src.Next(&line)) {
    if (req.progress && src.line_no() % 256 == 0)
      req.progress(src.FractionRead(), "FLASER scans");
    const auto f = SplitWhitespace(line);
    if (f.empty() || f[0] != "FLASER") continue;
    Flaser fl;
    if (s = ParseFlaser(f, src, &fl); !s.ok()) return s;
    // The synthetic clock replaces the log's timestamp.
    if (hz > 0) fl.v[6] = static_cast<double>(records) / hz;
    ++records;
    const double t = fl.v[6];
    if (t <= st.prev_t) {
      // Real logs have a few out-of-order scans (intel: 4): dropped,
      // counted and reported, never reordered silently.
      if (st.dropped == 0) st.first_dropped_line = src.line_no();
      ++st.dropped;
      continue;
    }
    st.prev_t = t;
    if (s = WriteScan(with_ref, std::move(fl), src, &odometry, &st, w.get());
        !s.ok())
      return s;
  }
  if (s = CheckTimeBase(req.in_path, st); !s.ok()) return s;
  if (req.progress) req.progress(1, "FLASER scans");
  if (hz > 0)
    sum->notes.push_back(
        req.in_path + ": synthetic clock (--time-base " + req.time_base +
        "): FLASER record k at k / " + FormatDouble(hz) +
        " s, the log's timestamps ignored; the manifest says time_base: " +
        req.time_base);
  sum->records["dropped_out_of_order_scans"] = st.dropped;
  sum->records["scan2d"] = st.scans;
  sum->records["odometry2d"] = st.scans - 1;
  if (with_ref) sum->records["groundtruth"] = st.scans;
  return w->Finish();
}

}  // namespace auvslam
