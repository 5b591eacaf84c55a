// Girona abandoned marina (St Pere Pescador), Ictineu AUV at the surface
// (Ribas et al., JFR 2008). `--in` is the log folder or any of its
// _YYMMDD_HHMM_*.log files. Columns are found by name from the '%' header
// lines ("% time, [idSensor], year, ..."); the optional [idSensor] column is
// absent from these logs, and the header's run-together names
// ("bottomVelStatusrangeBottom1") are split.
//
// Conventions (checked against DGPS, see docs/BENCHMARKS.md):
//   DVL (SonTek Argonaut, XYZ instrument frame, cm/s): X forward, Y port,
//     Z up -> body FRD velocity (X, -Y, -Z) / 100; samples with
//     bottomVelStatus != 1 are invalid.
//   Heading: the DVL compass `heading` (deg, clockwise from north) by default
//     (`--heading dvl`); `--heading mti` uses the MTi yaw instead. Roll and
//     pitch from the DVL. Body rates are marked unmeasured (std 0): the MTi
//     gyro axes could not be matched to the compass frame (every sign
//     convention tried made dead reckoning worse against DGPS).
//   DGPS (NMEA ddmm.mmmm) -> UTM (zone from the longitude) -> local frame
//     x north, y east relative to the first fix; the reference has no
//     attitude, so groundtruth.tum orientations are identity.
#include <dirent.h>

#include <cmath>
#include <map>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/text_lines.h"
#include "datasets/importers/utm.h"
#include "datasets/se2.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Column names from the '%' header line that follows "% Data columns:" or
// starts with "% time".
std::vector<std::string> HeaderColumns(const std::string& header) {
  std::vector<std::string> cols;
  std::string cur;
  auto flush = [&] {
    if (cur.empty()) return;
    // Split run-together names at "Status" (the DVL header's defect).
    const size_t p = cur.find("Status");
    if (p != std::string::npos && p + 6 < cur.size()) {
      cols.push_back(cur.substr(0, p + 6));
      cols.push_back(cur.substr(p + 6));
    } else {
      cols.push_back(cur);
    }
    cur.clear();
  };
  for (char c : header) {
    if (c == ',' || c == ' ' || c == '\t' || c == '%')
      flush();
    else
      cur += c;
  }
  flush();
  return cols;
}

// A log: rows of numbers and a name -> column index map.
struct Log {
  std::string path;
  std::map<std::string, int> col;
  std::vector<std::vector<double>> rows;
  std::vector<long> lines;
};

Status ReadLog(const std::string& path, Log* log) {
  TextLines src;
  Status s = src.Open(path);
  if (!s.ok()) return s;
  log->path = path;
  std::string line;
  std::vector<std::string> names;
  while (src.Next(&line)) {
    if (!line.empty() && line[0] == '%') {
      const size_t p = line.find("time,");
      if (p != std::string::npos) names = HeaderColumns(line.substr(p));
      continue;
    }
    const auto f = SplitWhitespace(line);
    if (f.empty()) continue;
    if (names.empty())
      return Status::InvalidInput(src.Where() +
                                  "data before the '% time, ...' header line");
    std::vector<std::string> use = names;
    if (f.size() + 1 == names.size()) {
      use.erase(std::remove(use.begin(), use.end(), "[idSensor]"), use.end());
    }
    if (use.size() != f.size())
      return Status::InvalidInput(
          src.Where() + "expected " + std::to_string(use.size()) +
          " fields (from the header), got " + std::to_string(f.size()));
    if (log->col.empty())
      for (size_t i = 0; i < use.size(); ++i)
        log->col[use[i]] = static_cast<int>(i);
    std::vector<double> row(f.size());
    for (size_t i = 0; i < f.size(); ++i)
      if (!FieldDouble(f, i, use[i].c_str(), src, &row[i], &s)) return s;
    log->rows.push_back(std::move(row));
    log->lines.push_back(src.line_no());
  }
  return Status::Ok();
}

Status Column(const Log& log, const std::string& name, int* idx) {
  auto it = log.col.find(name);
  if (it == log.col.end())
    return Status::InvalidInput(log.path + ": header has no column '" + name +
                                "'");
  *idx = it->second;
  return Status::Ok();
}

std::string FindLog(const std::string& in, const std::string& suffix) {
  std::string dir = in, prefix;
  const size_t slash = in.find_last_of('/');
  if (in.size() > 4 && in.substr(in.size() - 4) == ".log") {
    dir = slash == std::string::npos ? "." : in.substr(0, slash);
  }
  DIR* d = opendir(dir.c_str());
  if (!d) return "";
  std::string found;
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > suffix.size() &&
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
      found = dir + "/" + n;
  }
  closedir(d);
  return found;
}

// The three logs of one run and where they were found.
struct StPereLogs {
  std::string dvl_path, mti_path, gps_path;
  Log dvl, mti, gps;
};

// Finds the _DVL, _MTI and _DGPS logs next to (or in) `in` and reads them.
Status ReadStPereLogs(const std::string& in, StPereLogs* logs) {
  logs->dvl_path = FindLog(in, "_DVL.log");
  logs->mti_path = FindLog(in, "_MTI.log");
  logs->gps_path = FindLog(in, "_DGPS.log");
  if (logs->dvl_path.empty() || logs->mti_path.empty() ||
      logs->gps_path.empty())
    return Status::InvalidInput(
        in + ": need the _DVL.log, _MTI.log and _DGPS.log files of one run");
  Status s = ReadLog(logs->dvl_path, &logs->dvl);
  if (s.ok()) s = ReadLog(logs->mti_path, &logs->mti);
  if (s.ok()) s = ReadLog(logs->gps_path, &logs->gps);
  return s;
}

// Column indices of the fields used, c_* in the DVL log, m_* in the MTi log,
// g_* in the DGPS log.
struct StPereColumns {
  int c_t, c_vx, c_vy, c_vz, c_st, c_head, c_pitch, c_roll, m_t, m_yaw, m_p,
      m_q, m_r, g_t, g_lat, g_lon, g_status;
};

Status FindColumns(const StPereLogs& logs, StPereColumns* c) {
  const Log &dvl = logs.dvl, &mti = logs.mti, &gps = logs.gps;
  for (auto [log, name, idx] :
       std::initializer_list<std::tuple<const Log*, const char*, int*>>{
           {&dvl, "time", &c->c_t},
           {&dvl, "bottomVelX", &c->c_vx},
           {&dvl, "bottomVelY", &c->c_vy},
           {&dvl, "bottomVelZ", &c->c_vz},
           {&dvl, "bottomVelStatus", &c->c_st},
           {&dvl, "heading", &c->c_head},
           {&dvl, "pitch", &c->c_pitch},
           {&dvl, "roll", &c->c_roll},
           {&mti, "time", &c->m_t},
           {&mti, "positionZ", &c->m_yaw},
           {&mti, "velocityX", &c->m_p},
           {&mti, "velocityY", &c->m_q},
           {&mti, "velocityZ", &c->m_r},
           {&gps, "time", &c->g_t},
           {&gps, "latitude", &c->g_lat},
           {&gps, "longitude", &c->g_lon},
           {&gps, "status", &c->g_status}}) {
    if (Status s = Column(*log, name, idx); !s.ok()) return s;
  }
  return Status::Ok();
}

// NMEA ddmm.mmmm -> degrees.
double Nmea(double v) {
  return std::floor(v / 100) + std::fmod(v, 100.0) / 60.0;
}

Manifest StPereManifest(const ImportRequest& req, const std::string& dvl_path,
                        const UtmLocalFrame& origin) {
  Manifest m;
  m.name = "stpere";
  m.description =
      "Girona abandoned marina (St Pere Pescador), Ictineu AUV: DVL, "
      "compass/MTi attitude, DGPS reference (imported)";
  for (StreamKind k :
       {StreamKind::kGroundTruth, StreamKind::kAttitude, StreamKind::kDvl})
    m.streams.push_back(
        {k, std::string(StreamName(k)) + StreamExtension(k), {}, 0});
  m.metadata["importer"] = "stpere";
  m.metadata["source"] = dvl_path;
  m.metadata["heading"] = req.heading;
  origin.Describe(&m.metadata);
  return m;
}

// DGPS fixes -> groundtruth (x north, y east of the origin); rows without a
// fix are skipped, rows with a repeated time dropped and counted.
Status WriteGroundTruth(const StPereLogs& logs, const StPereColumns& c,
                        const UtmLocalFrame& origin, DatasetWriter* w,
                        long* n_gt, long* gt_dropped) {
  const Log& gps = logs.gps;
  double last_t = -1e300;
  for (size_t i = 0; i < gps.rows.size(); ++i) {
    const auto& r = gps.rows[i];
    if (r[c.g_status] < 1) continue;  // no fix
    if (r[c.g_t] <= last_t) {         // repeated time: dropped, counted
      ++*gt_dropped;
      continue;
    }
    last_t = r[c.g_t];
    const Eigen::Vector2d xy =
        origin.ToLocal(Nmea(r[c.g_lat]), Nmea(r[c.g_lon]));
    if (!xy.allFinite())
      return Status::InvalidInput(
          Where(logs.gps_path, gps.lines[i]) +
          "field 'latitude'/'longitude': not a position in UTM zone " +
          std::to_string(origin.zone) + " of the first fix");
    GroundTruthPose g;
    g.t = Time::FromSeconds(r[c.g_t]);
    g.position_m = Eigen::Vector3d(xy.x(), xy.y(), 0);
    if (Status s = w->Write(g); !s.ok())
      return Status::InvalidInput(Where(logs.gps_path, gps.lines[i]) +
                                  s.message());
    ++*n_gt;
  }
  return Status::Ok();
}

// One attitude and one DVL record per DVL row (repeated times dropped and
// counted); the MTi sample used is the nearest earlier one.
Status WriteAttitudeAndDvl(const ImportRequest& req, const StPereLogs& logs,
                           const StPereColumns& c, DatasetWriter* w,
                           long* n_att, long* n_dvl, long* dvl_dropped) {
  const Log &dvl = logs.dvl, &mti = logs.mti;
  size_t mi = 0;
  double last_dvl = -1e300;
  for (size_t i = 0; i < dvl.rows.size(); ++i) {
    const auto& r = dvl.rows[i];
    const double t = r[c.c_t];
    if (t <= last_dvl) {
      ++*dvl_dropped;
      continue;
    }
    last_dvl = t;
    while (mi + 1 < mti.rows.size() && mti.rows[mi + 1][c.m_t] <= t) ++mi;
    const auto& q = mti.rows[mi];
    AttitudeRecord a;
    a.t = Time::FromSeconds(t);
    a.roll_rad = r[c.c_roll] * kDeg;
    a.pitch_rad = r[c.c_pitch] * kDeg;
    a.yaw_rad =
        WrapAngle((req.heading == "dvl" ? r[c.c_head] : q[c.m_yaw]) * kDeg);
    a.rate_std_radps =
        0;  // the MTi gyro axes do not match the compass frame: rates not used
    a.std_rad = Eigen::Vector3d(1, 1, 2) * kDeg;
    if (Status s = w->Write(a); !s.ok())
      return Status::InvalidInput(Where(logs.dvl_path, dvl.lines[i]) +
                                  s.message());
    ++*n_att;
    DvlRecord d;
    d.t = a.t;
    d.valid = r[c.c_st] == 1 && std::abs(r[c.c_vx]) < 1000 &&
              std::abs(r[c.c_vy]) < 1000;
    if (d.valid)
      d.velocity_body_mps =
          Eigen::Vector3d(r[c.c_vx], -r[c.c_vy], -r[c.c_vz]) / 100.0;
    d.velocity_std_mps = Eigen::Vector3d::Constant(0.02);
    if (Status s = w->Write(d); !s.ok())
      return Status::InvalidInput(Where(logs.dvl_path, dvl.lines[i]) +
                                  s.message());
    ++*n_dvl;
  }
  return Status::Ok();
}

}  // namespace

Status ImportStPere(const ImportRequest& req, ImportSummary* sum) {
  if (req.heading != "dvl" && req.heading != "mti")
    return Status::InvalidInput("--heading must be 'dvl' or 'mti', got '" +
                                req.heading + "'");
  StPereLogs logs;
  Status s = ReadStPereLogs(req.in_path, &logs);
  if (!s.ok()) return s;
  StPereColumns c;
  if (s = FindColumns(logs, &c); !s.ok()) return s;
  if (logs.gps.rows.empty() || logs.dvl.rows.empty() || logs.mti.rows.empty())
    return Status::InvalidInput(req.in_path + ": empty logs");
  // The local frame's origin: the first DGPS row.
  UtmLocalFrame origin;
  if (!UtmLocalFrame::At(Nmea(logs.gps.rows[0][c.g_lat]),
                         Nmea(logs.gps.rows[0][c.g_lon]), &origin))
    return Status::InvalidInput(
        Where(logs.gps_path, logs.gps.lines[0]) +
        "field 'latitude'/'longitude': not a geodetic position");

  auto w = DatasetWriter::Create(
      req.out_dir, StPereManifest(req, logs.dvl_path, origin), &s);
  if (!w) return s;
  long n_gt = 0, n_att = 0, n_dvl = 0, gt_dropped = 0, dvl_dropped = 0;
  if (s = WriteGroundTruth(logs, c, origin, w.get(), &n_gt, &gt_dropped);
      !s.ok())
    return s;
  if (s = WriteAttitudeAndDvl(req, logs, c, w.get(), &n_att, &n_dvl,
                              &dvl_dropped);
      !s.ok())
    return s;
  sum->records["groundtruth"] = n_gt;
  sum->records["attitude"] = n_att;
  sum->records["dvl"] = n_dvl;
  sum->records["dvl_dropped_repeated_time"] = dvl_dropped;
  sum->records["groundtruth_dropped_repeated_time"] = gt_dropped;
  return w->Finish();
}

}  // namespace auvslam
