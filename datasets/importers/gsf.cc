// GSF (Leidos/SAIC "Generic Sensor Format Specification" v03.x) importer,
// written from the public specification. Big-endian. Each record: u32 data
// size (the record's padded length after the 8-byte header), u32 id word
// (bit 31: a u32 checksum follows; low 22 bits: the record id), the data.
// Records read:
//   1  GSF_HEADER: the version text "GSF-vMM.mm" (v02 and v03 are read).
//   2  GSF_SWATH_BATHYMETRY_PING: u32 seconds, u32 nanoseconds, i32
//      longitude and latitude (1e-7 deg), u16 number of beams (16), u16
//      ping flags (20; bit 0: ignore the ping), u16 heading (30, 0.01 deg),
//      i16 pitch and roll (32, 34, 0.01 deg); from byte 56 the subrecords,
//      each a u32 word (id in the top 8 bits, size in the low 24) and its
//      data. SCALE_FACTORS (100) gives per array subrecord a multiplier and
//      an offset, value = raw / multiplier - offset, and stays in force for
//      the following pings; the arrays used: DEPTH (1, unsigned), ACROSS
//      (2) and ALONG_TRACK (3, signed) and BEAM_FLAGS (16, u8; bit 0
//      GSF_IGNORE_BEAM). The field width is the subrecord's size over the
//      number of beams (1, 2 or 4 bytes), and must match the scale factor's
//      field-size code when that is given.
//   12 GSF_ATTITUDE: u32 seconds, u32 nanoseconds, u16 count, then per
//      sample i16 time offset (ms), i16 pitch, i16 roll, i16 heave (0.01),
//      u16 heading (0.01 deg). Samples with |pitch| or |roll| >= 90 deg
//      (the files' "no value", 99.00) are dropped and counted.
// Other records are skipped and counted. GSF soundings are motion
// compensated: depth below the surface, across-track (starboard) and
// along-track (forward) distances from the vessel's reference point in a
// level, heading-aligned frame. Each beam is rotated into the body frame by
// the ping's own roll and pitch (v_body = (Ry(pitch) Rx(roll))^T v_level),
// so that a backend applying the attitude recovers the sounding; range =
// |v_body|, across = atan(y / z), along = atan(x / z). The pings' positions
// are the navigation (the vessel at the surface).
#include <array>
#include <cmath>
#include <map>

#include "datasets/dataset.h"
#include "datasets/importers/binary_record.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/survey.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

constexpr size_t kPingFixedBytes = 56;
enum : int {
  kGsfDepth = 1,
  kGsfAcross = 2,
  kGsfAlong = 3,
  kGsfBeamFlags = 16,
  kGsfScaleFactors = 100
};

struct ScaleFactor {
  int field_bytes = 0;  // 0: not given
  double multiplier = 0, offset = 0;
};

struct GsfContent {
  SurveyNavigation nav;
  std::vector<MultibeamPing> pings;
  std::array<ScaleFactor, 256> scale{};
  std::string version;
  long ignored_pings = 0, attitude_no_value = 0;
  std::map<int, long> skipped;
};

Status ReadScaleFactors(const BinaryRecord& r, size_t at, GsfContent* c) {
  Status s;
  uint32_t n;
  if (!r.Get(at, "SCALE_FACTORS.num_factors", &n, &s)) return s;
  if (n > 255)
    return r.Error("SCALE_FACTORS.num_factors", std::to_string(n) + " > 255");
  for (uint32_t k = 0; k < n; ++k) {
    const size_t e = at + 4 + 12 * k;
    uint8_t id, flags;
    int32_t mult, off;
    if (!r.Get(e, "SCALE_FACTORS.id", &id, &s) ||
        !r.Get(e + 1, "SCALE_FACTORS.compression", &flags, &s) ||
        !r.Get(e + 4, "SCALE_FACTORS.multiplier", &mult, &s) ||
        !r.Get(e + 8, "SCALE_FACTORS.offset", &off, &s))
      return s;
    if (mult <= 0)
      return r.Error("SCALE_FACTORS.multiplier",
                     "subrecord " + std::to_string(id) + ": " +
                         std::to_string(mult) + " (must be > 0)");
    c->scale[id] = {flags >> 4, static_cast<double>(mult),
                    static_cast<double>(off)};
  }
  return Status::Ok();
}

// One array subrecord of `n` beams at `at` (its data after the u32 word):
// scaled values.
Status ReadArray(const BinaryRecord& r, size_t at, uint32_t size, int id,
                 bool is_signed, int n, const GsfContent& c,
                 std::vector<double>* out) {
  static const std::map<int, const char*> kNames = {
      {kGsfDepth, "DEPTH"},
      {kGsfAcross, "ACROSS_TRACK"},
      {kGsfAlong, "ALONG_TRACK"},
      {kGsfBeamFlags, "BEAM_FLAGS"}};
  const char* name = kNames.at(id);
  const ScaleFactor& sf = c.scale[id];
  const bool flags = id == kGsfBeamFlags;
  if (!flags && sf.multiplier <= 0)
    return r.Error(name, "no scale factor before the array");
  const int width = n > 0 ? static_cast<int>(size / n) : 0;
  if ((width != 1 && width != 2 && width != 4) ||
      size != static_cast<uint32_t>(width * n) ||
      (!flags && sf.field_bytes != 0 && sf.field_bytes != width))
    return r.Error(name, std::to_string(size) + " bytes for " +
                             std::to_string(n) + " beams");
  out->resize(n);
  Status s;
  for (int i = 0; i < n; ++i) {
    const size_t p = at + width * i;
    double raw = 0;
    bool ok;
    if (width == 1) {
      uint8_t u;
      ok = r.Get(p, name, &u, &s);
      raw = is_signed ? static_cast<int8_t>(u) : u;
    } else if (width == 2) {
      uint16_t u;
      ok = r.Get(p, name, &u, &s);
      raw = is_signed ? static_cast<int16_t>(u) : u;
    } else {
      uint32_t u;
      ok = r.Get(p, name, &u, &s);
      raw = is_signed ? static_cast<int32_t>(u) : u;
    }
    if (!ok) return s;
    (*out)[i] = flags ? raw : raw / sf.multiplier - sf.offset;
  }
  return Status::Ok();
}

// The beams of a ping from its level-frame soundings (file header comment).
MultibeamPing PingBeams(double t_s, double roll, double pitch,
                        const std::map<int, std::vector<double>>& a) {
  const Eigen::Matrix3d R_level_body =
      QuaternionFromRollPitchYaw(roll, pitch, 0).toRotationMatrix();
  const std::vector<double>& depth = a.at(kGsfDepth);
  MultibeamPing ping;
  ping.t = Time::FromSeconds(t_s);
  ping.beams.resize(depth.size());
  for (size_t i = 0; i < depth.size(); ++i) {
    const Eigen::Vector3d v =
        R_level_body.transpose() *
        Eigen::Vector3d(a.at(kGsfAlong)[i], a.at(kGsfAcross)[i], depth[i]);
    MultibeamBeam& b = ping.beams[i];
    b.range_m = static_cast<float>(v.norm());
    b.across_rad = static_cast<float>(std::atan2(v.y(), v.z()));
    b.along_rad = static_cast<float>(std::atan2(v.x(), v.z()));
    const bool ignored = a.count(kGsfBeamFlags) &&
                         (static_cast<int>(a.at(kGsfBeamFlags)[i]) & 1);
    b.quality = (ignored || depth[i] <= 0 || v.z() <= 0) ? 0.0f : 1.0f;
  }
  return ping;
}

// The ping's subrecords: scale factors (kept in *c) and the arrays used.
Status ReadPingArrays(const BinaryRecord& r, int n, GsfContent* c,
                      std::map<int, std::vector<double>>* arrays) {
  Status s;
  for (size_t at = kPingFixedBytes; at + 4 <= r.size();) {
    uint32_t word;
    if (!r.Get(at, "subrecord", &word, &s)) return s;
    const int id = static_cast<int>(word >> 24);
    const uint32_t size = word & 0xFFFFFF;
    if (id == 0 && size == 0) break;  // padding to the record's 4-byte end
    if (at + 4 + size > r.size())
      return r.Error("subrecord", "subrecord " + std::to_string(id) + " of " +
                                      std::to_string(size) +
                                      " bytes runs past the record");
    if (id == kGsfScaleFactors) {
      if (s = ReadScaleFactors(r, at + 4, c); !s.ok()) return s;
    } else if (id == kGsfDepth || id == kGsfAcross || id == kGsfAlong ||
               id == kGsfBeamFlags) {
      const bool is_signed = id == kGsfAcross || id == kGsfAlong;
      if (s = ReadArray(r, at + 4, size, id, is_signed, n, *c, &(*arrays)[id]);
          !s.ok())
        return s;
    }
    at += 4 + size;
  }
  for (int id : {kGsfDepth, kGsfAcross, kGsfAlong})
    if (!arrays->count(id))
      return r.Error(id == kGsfDepth    ? "DEPTH"
                     : id == kGsfAcross ? "ACROSS_TRACK"
                                        : "ALONG_TRACK",
                     "the ping has no such array");
  return Status::Ok();
}

Status ReadPing(const BinaryRecord& r, GsfContent* c) {
  Status s;
  uint32_t sec, nsec;
  int32_t lon, lat;
  uint16_t n, ping_flags, heading;
  int16_t pitch, roll;
  if (!r.Get(0, "time.seconds", &sec, &s) ||
      !r.Get(4, "time.nanoseconds", &nsec, &s) ||
      !r.Get(8, "longitude", &lon, &s) || !r.Get(12, "latitude", &lat, &s) ||
      !r.Get(16, "number_beams", &n, &s) ||
      !r.Get(20, "ping_flags", &ping_flags, &s) ||
      !r.Get(30, "heading", &heading, &s) || !r.Get(32, "pitch", &pitch, &s) ||
      !r.Get(34, "roll", &roll, &s))
    return s;
  if (nsec >= 1000000000u)
    return r.Error("time.nanoseconds", std::to_string(nsec) + " >= 1e9");
  if (std::abs(pitch) >= 9000 || std::abs(roll) >= 9000 || heading >= 36000)
    return r.Error(std::abs(pitch) >= 9000  ? "pitch"
                   : std::abs(roll) >= 9000 ? "roll"
                                            : "heading",
                   "out of range");
  const double t = sec + nsec * 1e-9;
  if (!CheckLatLon(lat * 1e-7, lon * 1e-7, r.Where("latitude"), &s)) return s;
  std::map<int, std::vector<double>> arrays;
  if (s = ReadPingArrays(r, n, c, &arrays); !s.ok()) return s;
  if (ping_flags & 1) {  // GSF_IGNORE_PING
    ++c->ignored_pings;
    return Status::Ok();
  }
  c->nav.fixes.push_back({t, lat * 1e-7, lon * 1e-7, 0, r.record()});
  c->pings.push_back(PingBeams(t, roll * 0.01 * kRadPerDeg,
                               pitch * 0.01 * kRadPerDeg, arrays));
  return Status::Ok();
}

Status ReadAttitude(const BinaryRecord& r, GsfContent* c) {
  Status s;
  uint32_t sec, nsec;
  uint16_t n;
  if (!r.Get(0, "time.seconds", &sec, &s) ||
      !r.Get(4, "time.nanoseconds", &nsec, &s) ||
      !r.Get(8, "num_measurements", &n, &s))
    return s;
  if (nsec >= 1000000000u)
    return r.Error("time.nanoseconds", std::to_string(nsec) + " >= 1e9");
  for (int k = 0; k < n; ++k) {
    const size_t at = 10 + 10 * k;
    int16_t dt_ms, pitch, roll;
    uint16_t heading;
    if (!r.Get(at, "attitude_time", &dt_ms, &s) ||
        !r.Get(at + 2, "pitch", &pitch, &s) ||
        !r.Get(at + 4, "roll", &roll, &s) ||
        !r.Get(at + 8, "heading", &heading, &s))
      return s;
    if (std::abs(pitch) >= 9000 || std::abs(roll) >= 9000 || heading >= 36000) {
      ++c->attitude_no_value;
      continue;
    }
    c->nav.attitude.push_back(
        {sec + nsec * 1e-9 + dt_ms * 1e-3, roll * 0.01 * kRadPerDeg,
         pitch * 0.01 * kRadPerDeg, heading * 0.01 * kRadPerDeg, r.record()});
  }
  return Status::Ok();
}

Status ReadHeader(const BinaryRecord& r, GsfContent* c) {
  Status s;
  std::string_view text;
  if (!r.Bytes(0, std::min<size_t>(r.size(), 12), "version", &text, &s))
    return s;
  c->version = std::string(text.substr(0, text.find('\0')));
  if (c->version.rfind("GSF-v02.", 0) != 0 &&
      c->version.rfind("GSF-v03.", 0) != 0)
    return r.Error("version",
                   "'" + Printable(c->version) + "' (v02.x or v03.x expected)");
  return Status::Ok();
}

Status ReadRecords(const std::string& path, const std::string& bytes,
                   const ImportRequest& req, GsfContent* c) {
  long record = 0;
  for (size_t at = 0; at < bytes.size();) {
    ++record;
    const std::string_view rest(bytes.data() + at, bytes.size() - at);
    const BinaryRecord head(path, record, at, rest, true);
    Status s;
    uint32_t size, word;
    if (!head.Get(0, "data_size", &size, &s) ||
        !head.Get(4, "record_id", &word, &s))
      return s;
    const int id = static_cast<int>(word & 0x3FFFFF);
    const size_t header = (word & 0x80000000u) ? 12 : 8;
    if (header + size > rest.size() || size > rest.size())
      return head.Error("data_size", std::to_string(size) + " bytes, " +
                                         std::to_string(rest.size() - header) +
                                         " left in the file (truncated?)");
    if (record == 1 && id != 1)
      return head.Error("record_id", std::to_string(id) +
                                         ": a GSF file starts with its "
                                         "header record (1)");
    const BinaryRecord r(path, record, at + header, rest.substr(header, size),
                         true);
    if (id == 1)
      s = ReadHeader(r, c);
    else if (id == 2)
      s = ReadPing(r, c);
    else if (id == 12)
      s = ReadAttitude(r, c);
    else
      ++c->skipped[id];
    if (!s.ok()) return s;
    at += header + size;
    if (req.progress && record % 1000 == 0)
      req.progress(static_cast<double>(at) / bytes.size(), "records");
  }
  return Status::Ok();
}

}  // namespace

Status ImportGsf(const ImportRequest& req, ImportSummary* sum) {
  SurveyImportOptions options;
  Status s = LoadSurveyOptions(req, &options);
  if (!s.ok()) return s;
  std::string bytes;
  if (s = ReadWholeFile(req.in_path, &bytes); !s.ok()) return s;
  GsfContent c;
  if (s = ReadRecords(req.in_path, bytes, req, &c); !s.ok()) return s;
  KeepIncreasingTimes(&c.nav, sum);
  if (c.nav.fixes.empty() || c.nav.attitude.empty())
    return Status::InvalidInput(req.in_path +
                                ": no swath pings or no attitude (need both)");
  UtmLocalFrame frame;
  if (s = SurveyFrame(req.in_path, c.nav, &frame); !s.ok()) return s;
  Manifest m = SurveyManifest("gsf", req.in_path, options, frame, false, true);
  m.metadata["gsf_version"] = c.version;
  AddSurveyFigures(c.nav, frame, &m);
  auto w = DatasetWriter::Create(req.out_dir, m, &s);
  if (!w) return s;
  if (s = WriteSurveyNavigation(c.nav, frame, options, w.get(), sum); !s.ok())
    return s;
  if (s = WriteMultibeam(c.pings, w.get(), sum); !s.ok()) return s;
  sum->records["ignored_pings"] = c.ignored_pings;
  sum->records["attitude_no_value"] = c.attitude_no_value;
  for (const auto& [id, n] : c.skipped)
    sum->records["skipped_records_id_" + std::to_string(id)] = n;
  return w->Finish();
}

}  // namespace auvslam
