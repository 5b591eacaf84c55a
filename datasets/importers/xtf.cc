// XTF (Triton Imaging "eXtended Triton Format", rev. 40) importer, written
// from the public specification. Little-endian. A 1024-byte file header
// (XTFFILEHEADER: NavUnits at byte 164, channel counts at 166..174, six
// 128-byte CHANINFO blocks from byte 256), then packets, each starting with
// the 14-byte packet header: u16 MagicNumber 0xFACE, u8 HeaderType, u8
// SubChannelNumber, u16 NumChansToFollow, 2 x u16 reserved, u32
// NumBytesThisRecord (the whole packet). Packets read:
//   0   XTF_HEADER_SONAR: a 256-byte XTFPINGHEADER (time at 14..21, sensor
//       latitude/longitude f64 at 160/168, depth, altitude, pitch, roll,
//       heading f32 at 192/196/204/208/212), then per channel a 64-byte
//       XTFPINGCHANHEADER (NumSamples u32 at 42) and its samples (the
//       channel's BytesPerSample from CHANINFO). The sidescan samples are
//       checked and counted; the navigation is imported.
//   3   XTF_HEADER_ATTITUDE (XTFATTITUDEDATA): pitch, roll, heave, yaw f32
//       at 30..42, heading f32 at 50, time at 54..62 (ms u16 at 61).
//   65  XTF_HEADER_QUINSY_R2SONIC_BATHY: a 256-byte ping header, then the
//       R2Sonic BTH0 packet (big-endian inside the little-endian file, R2Sonic
//       "Data Formats" of the 2020/2024/2026 sonars): sections H0 (ping time,
//       sound speed, number of points), R0 (two-way travel times, scaled u16),
//       A0/A2 (beam angles, equal or arbitrary steps), Q0 (4-bit flags per
//       beam).
//   107 XTF_HEADER_POSITION (XTFPOSRAWNAVIGATION): time at 14..22 (u16 at
//       21 in units of 100 us), RawY (latitude) and RawX (longitude) f64 at
//       23/31.
// Other packet types are skipped and counted. Conventions: pitch positive
// nose up, roll positive port up (starboard down), heading clockwise from
// north: the dataset's ZYX Euler angles as they are; latitude/longitude
// (NavUnits 3) -> the local UTM frame (utm.h).
#include <algorithm>
#include <cmath>
#include <map>

#include "datasets/dataset.h"
#include "datasets/importers/binary_record.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/survey.h"

namespace auvslam {
namespace {

constexpr size_t kPacketHeaderBytes = 14;
constexpr size_t kPingHeaderBytes = 256;

// Days from 1970-01-01 to the civil date y-m-d (proleptic Gregorian).
long DaysFromCivil(int y, int m, int d) {
  y -= m <= 2;
  const long era = (y >= 0 ? y : y - 399) / 400;
  const long yoe = y - era * 400;
  const long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

// Reads year (u16), month, day, hour, minute, second (u8) at `offset` and
// returns Unix seconds (without the fraction); false on an impossible date.
bool ReadDate(const BinaryRecord& r, size_t offset, double* t, Status* s) {
  uint16_t year;
  uint8_t mo, day, h, mi, sec;
  if (!r.Get(offset, "Year", &year, s) || !r.Get(offset + 2, "Month", &mo, s) ||
      !r.Get(offset + 3, "Day", &day, s) || !r.Get(offset + 4, "Hour", &h, s) ||
      !r.Get(offset + 5, "Minute", &mi, s) ||
      !r.Get(offset + 6, "Second", &sec, s))
    return false;
  const char* bad = year < 1970 || year > 2200 ? "Year"
                    : mo < 1 || mo > 12        ? "Month"
                    : day < 1 || day > 31      ? "Day"
                    : h > 23                   ? "Hour"
                    : mi > 59                  ? "Minute"
                    : sec > 60                 ? "Second"
                                               : nullptr;
  if (bad) {
    *s = r.Error(bad, "impossible date " + std::to_string(year) + "-" +
                          std::to_string(mo) + "-" + std::to_string(day) + " " +
                          std::to_string(h) + ":" + std::to_string(mi) + ":" +
                          std::to_string(sec));
    return false;
  }
  *t = DaysFromCivil(year, mo, day) * 86400.0 + h * 3600.0 + mi * 60.0 + sec;
  return true;
}

// The file header fields the importer needs.
struct XtfFileHeader {
  int channels = 0;                   // sonar + bathymetry channels
  std::vector<int> bytes_per_sample;  // of the sonar channels, by index
  size_t header_bytes = 1024;
};

Status ReadFileHeader(const std::string& path, const std::string& bytes,
                      XtfFileHeader* h) {
  const BinaryRecord r(path, 0, 0, bytes, false);
  Status s;
  uint8_t format;
  uint16_t nav_units, n_sonar, n_bathy;
  if (!r.Get(0, "FileFormat", &format, &s) ||
      !r.Get(164, "NavUnits", &nav_units, &s) ||
      !r.Get(166, "NumberOfSonarChannels", &n_sonar, &s) ||
      !r.Get(168, "NumberOfBathymetryChannels", &n_bathy, &s))
    return s;
  if (format != 0x7B)
    return r.Error("FileFormat", std::to_string(format) +
                                     " is not 123 (0x7B): not an XTF file");
  if (nav_units != 3)
    return r.Error("NavUnits", std::to_string(nav_units) +
                                   ": only 3 (latitude/longitude) is imported");
  h->channels = n_sonar + n_bathy;
  // Channels beyond six take further 1024-byte blocks of eight CHANINFO.
  if (h->channels > 6) h->header_bytes += 1024 * ((h->channels - 6 + 7) / 8);
  if (h->header_bytes > bytes.size())
    return r.Error("NumberOfSonarChannels",
                   "the header of " + std::to_string(h->channels) +
                       " channels is longer than the file");
  for (int c = 0; c < n_sonar; ++c) {
    const size_t at = c < 6 ? 256 + 128 * c : 1024 + 128 * (c - 6);
    uint16_t bps;
    if (!r.Get(at + 6, "BytesPerSample", &bps, &s)) return s;
    if (bps != 1 && bps != 2 && bps != 4)
      return r.Error("BytesPerSample", "channel " + std::to_string(c) + ": " +
                                           std::to_string(bps) +
                                           " (expected 1, 2 or 4)");
    h->bytes_per_sample.push_back(bps);
  }
  return Status::Ok();
}

// Everything decoded from the packets.
struct XtfContent {
  SurveyNavigation nav;
  std::vector<MultibeamPing> pings;
  long sidescan_pings = 0, sidescan_samples = 0, sonar_without_nav = 0;
  std::map<int, long> skipped;  // by header type
};

// A sidescan (or other sonar) ping: navigation from the ping header, the
// channels' samples checked against the packet's length.
Status ReadSonarPacket(const BinaryRecord& r, const XtfFileHeader& h,
                       XtfContent* out) {
  Status s;
  uint16_t n_chans;
  uint8_t hsec;
  double t, lat, lon;
  float depth, pitch, roll, heading;
  if (!r.Get(4, "NumChansToFollow", &n_chans, &s) || !ReadDate(r, 14, &t, &s) ||
      !r.Get(21, "HSeconds", &hsec, &s) ||
      !r.Get(160, "SensorYcoordinate", &lat, &s) ||
      !r.Get(168, "SensorXcoordinate", &lon, &s) ||
      !r.Get(192, "SensorDepth", &depth, &s) ||
      !r.Get(204, "SensorPitch", &pitch, &s) ||
      !r.Get(208, "SensorRoll", &roll, &s) ||
      !r.Get(212, "SensorHeading", &heading, &s))
    return s;
  if (hsec > 99) return r.Error("HSeconds", std::to_string(hsec) + " > 99");
  t += hsec / 100.0;
  size_t at = kPingHeaderBytes;
  for (int c = 0; c < n_chans; ++c) {
    uint16_t chan;
    uint32_t n;
    if (!r.Get(at, "ChannelNumber", &chan, &s) ||
        !r.Get(at + 42, "NumSamples", &n, &s))
      return s;
    if (chan >= h.bytes_per_sample.size())
      return r.Error("ChannelNumber",
                     std::to_string(chan) + ": the file has " +
                         std::to_string(h.bytes_per_sample.size()) +
                         " sonar channels");
    std::string_view samples;
    if (!r.Bytes(at + 64, size_t{n} * h.bytes_per_sample[chan], "samples",
                 &samples, &s))
      return s;
    at += 64 + samples.size();
    out->sidescan_samples += n;
  }
  ++out->sidescan_pings;
  if (lat == 0 && lon == 0) {  // the ping was logged before navigation
    ++out->sonar_without_nav;
    return Status::Ok();
  }
  if (!CheckLatLon(lat, lon, r.Where("SensorYcoordinate"), &s)) return s;
  if (depth < 0 || depth > 12000)
    return r.Error("SensorDepth", std::to_string(depth) + " m");
  out->nav.fixes.push_back({t, lat, lon, depth, r.record()});
  out->nav.attitude.push_back({t, roll * kRadPerDeg, pitch * kRadPerDeg,
                               heading * kRadPerDeg, r.record()});
  out->nav.has_depth = true;
  return Status::Ok();
}

Status ReadAttitudePacket(const BinaryRecord& r, XtfContent* out) {
  Status s;
  float pitch, roll, heading;
  uint16_t ms;
  double t;
  if (!r.Get(30, "Pitch", &pitch, &s) || !r.Get(34, "Roll", &roll, &s) ||
      !r.Get(50, "Heading", &heading, &s) || !ReadDate(r, 54, &t, &s) ||
      !r.Get(61, "Milliseconds", &ms, &s))
    return s;
  if (ms > 999) return r.Error("Milliseconds", std::to_string(ms) + " > 999");
  if (std::abs(pitch) > 90 || std::abs(roll) > 180 || heading < -360 ||
      heading > 720)
    return r.Error(std::abs(pitch) > 90   ? "Pitch"
                   : std::abs(roll) > 180 ? "Roll"
                                          : "Heading",
                   "out of range (pitch " + std::to_string(pitch) + ", roll " +
                       std::to_string(roll) + ", heading " +
                       std::to_string(heading) + " deg)");
  out->nav.attitude.push_back({t + ms / 1000.0, roll * kRadPerDeg,
                               pitch * kRadPerDeg, heading * kRadPerDeg,
                               r.record()});
  return Status::Ok();
}

Status ReadPositionPacket(const BinaryRecord& r, XtfContent* out) {
  Status s;
  uint16_t tenth_ms;
  double t, lat, lon;
  if (!ReadDate(r, 14, &t, &s) || !r.Get(21, "MicroSeconds", &tenth_ms, &s) ||
      !r.Get(23, "RawYcoordinate", &lat, &s) ||
      !r.Get(31, "RawXcoordinate", &lon, &s))
    return s;
  if (tenth_ms > 9999)
    return r.Error("MicroSeconds",
                   std::to_string(tenth_ms) + " > 9999 (units of 100 us)");
  if (!CheckLatLon(lat, lon, r.Where("RawYcoordinate"), &s)) return s;
  out->nav.fixes.push_back({t + tenth_ms * 1e-4, lat, lon, 0, r.record()});
  return Status::Ok();
}

// The sections of one BTH0 packet that the import uses (offsets into the
// XTF packet of each section's first byte; 0 = absent).
struct Bth0Sections {
  size_t h0 = 0, r0 = 0, a0 = 0, a2 = 0, q0 = 0;
};

Status FindBth0Sections(const BinaryRecord& r, size_t start, Bth0Sections* x) {
  Status s;
  std::string_view name;
  uint32_t size;
  if (!r.Bytes(start, 4, "PacketName", &name, &s) ||
      !r.Get(start + 4, "PacketSize", &size, &s))
    return s;
  if (name != "BTH0")
    return r.Error("PacketName", "'" + Printable(name) + "' is not 'BTH0'");
  if (size < 12 || start + size > r.size())
    return r.Error("PacketSize",
                   std::to_string(size) + " bytes do not fit the XTF packet");
  for (size_t at = start + 12; at + 4 <= start + size;) {
    std::string_view sec;
    uint16_t sec_size;
    if (!r.Bytes(at, 2, "SectionName", &sec, &s) ||
        !r.Get(at + 2, "SectionSize", &sec_size, &s))
      return s;
    if (sec_size < 4 || at + sec_size > start + size)
      return r.Error("SectionSize", "section '" + Printable(sec) +
                                        "': " + std::to_string(sec_size) +
                                        " bytes do not fit the packet");
    if (sec == "H0") x->h0 = at;
    if (sec == "R0") x->r0 = at;
    if (sec == "A0") x->a0 = at;
    if (sec == "A2") x->a2 = at;
    if (sec == "Q0") x->q0 = at;
    at += sec_size;
  }
  if (!x->h0 || !x->r0 || (!x->a0 && !x->a2))
    return r.Error("SectionName",
                   "the BTH0 packet lacks its H0, R0 or A0/A2 section");
  return Status::Ok();
}

// Beam angles (rad, across-track, port negative) of `n` points.
Status ReadBth0Angles(const BinaryRecord& r, const Bth0Sections& x, int n,
                      std::vector<float>* angle) {
  Status s;
  float first, last_or_scale;
  const size_t a = x.a0 ? x.a0 : x.a2;
  if (!r.Get(a + 4, "AngleFirst", &first, &s) ||
      !r.Get(a + 8, x.a0 ? "AngleLast" : "ScalingFactor", &last_or_scale, &s))
    return s;
  angle->resize(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    if (x.a0) {
      (*angle)[i] =
          n > 1 ? first + (last_or_scale - first) * i / (n - 1) : first;
      continue;
    }
    uint16_t step;
    if (!r.Get(x.a2 + 36 + 2 * i, "AngleStep", &step, &s)) return s;
    sum += step;
    (*angle)[i] = static_cast<float>(first + sum * last_or_scale);
  }
  for (int i = 0; i < n; ++i)
    if (std::abs((*angle)[i]) >= M_PI / 2)
      return r.Error(x.a0 ? "AngleLast" : "AngleStep",
                     "beam " + std::to_string(i) + " at " +
                         std::to_string((*angle)[i]) +
                         " rad is not below the horizon");
  return Status::Ok();
}

// A QINSy R2Sonic bathymetry packet -> one multibeam ping: range = two-way
// travel time x sound speed / 2; across = the beam angle (starboard
// positive), along = 0; quality 1 when the Q0 flags of the beam say it
// passed the brightness and colinearity filters (bits 0 and 1), else 0.
Status ReadR2SonicPacket(const BinaryRecord& xtf, XtfContent* out) {
  const BinaryRecord r = xtf.BigEndian();
  Bth0Sections x;
  Status s = FindBth0Sections(r, kPingHeaderBytes, &x);
  if (!s.ok()) return s;
  uint32_t sec, nsec;
  float sound_speed, scale;
  uint16_t n;
  if (!r.Get(x.h0 + 28, "TimeSeconds", &sec, &s) ||
      !r.Get(x.h0 + 32, "TimeNanoseconds", &nsec, &s) ||
      !r.Get(x.h0 + 44, "SoundSpeed", &sound_speed, &s) ||
      !r.Get(x.h0 + 114, "Points", &n, &s) ||
      !r.Get(x.r0 + 4, "R0.ScalingFactor", &scale, &s))
    return s;
  if (nsec >= 1000000000u)
    return r.Error("TimeNanoseconds", std::to_string(nsec) + " >= 1e9");
  if (sound_speed < 1300 || sound_speed > 1700)
    return r.Error("SoundSpeed",
                   std::to_string(sound_speed) + " m/s is not sea water");
  if (scale <= 0) return r.Error("R0.ScalingFactor", "must be > 0");
  std::vector<float> angle;
  if (s = ReadBth0Angles(r, x, n, &angle); !s.ok()) return s;
  MultibeamPing ping;
  ping.t = Time::FromSeconds(sec + nsec * 1e-9);
  ping.beams.resize(n);
  for (int i = 0; i < n; ++i) {
    uint16_t range;
    if (!r.Get(x.r0 + 8 + 2 * i, "Range", &range, &s)) return s;
    uint32_t flags = 0xF;  // no Q0 section: every beam kept
    if (x.q0 && !r.Get(x.q0 + 4 + 4 * (i / 8), "Quality", &flags, &s)) return s;
    const uint32_t q = (flags >> (4 * (7 - i % 8))) & 0xF;
    MultibeamBeam& b = ping.beams[i];
    b.range_m = static_cast<float>(range * scale * sound_speed / 2);
    b.across_rad = angle[i];
    b.along_rad = 0;
    b.quality = ((q & 3) == 3 && range > 0) ? 1.0f : 0.0f;
  }
  out->pings.push_back(std::move(ping));
  return Status::Ok();
}

Status ReadPackets(const std::string& path, const std::string& bytes,
                   const XtfFileHeader& h, const ImportRequest& req,
                   XtfContent* out) {
  long record = 0;
  for (size_t at = h.header_bytes; at < bytes.size();) {
    ++record;
    const std::string_view rest(bytes.data() + at, bytes.size() - at);
    const BinaryRecord head(path, record, at, rest, false);
    Status s;
    uint16_t magic;
    uint8_t type;
    uint32_t n;
    if (!head.Get(0, "MagicNumber", &magic, &s) ||
        !head.Get(2, "HeaderType", &type, &s) ||
        !head.Get(10, "NumBytesThisRecord", &n, &s))
      return s;
    if (magic != 0xFACE)
      return head.Error("MagicNumber",
                        std::to_string(magic) + " is not 0xFACE (64206)");
    if (n < kPacketHeaderBytes || n > rest.size())
      return head.Error("NumBytesThisRecord",
                        std::to_string(n) + " bytes, " +
                            std::to_string(rest.size()) +
                            " left in the file (truncated?)");
    const BinaryRecord r(path, record, at, rest.substr(0, n), false);
    if (type == 0)
      s = ReadSonarPacket(r, h, out);
    else if (type == 3)
      s = ReadAttitudePacket(r, out);
    else if (type == 65)
      s = ReadR2SonicPacket(r, out);
    else if (type == 107)
      s = ReadPositionPacket(r, out);
    else
      ++out->skipped[type];
    if (!s.ok()) return s;
    at += n;
    if (req.progress && record % 1000 == 0)
      req.progress(static_cast<double>(at) / bytes.size(), "packets");
  }
  return Status::Ok();
}

}  // namespace

Status ImportXtf(const ImportRequest& req, ImportSummary* sum) {
  SurveyImportOptions options;
  Status s = LoadSurveyOptions(req, &options);
  if (!s.ok()) return s;
  std::string bytes;
  if (s = ReadWholeFile(req.in_path, &bytes); !s.ok()) return s;
  XtfFileHeader header;
  if (s = ReadFileHeader(req.in_path, bytes, &header); !s.ok()) return s;
  XtfContent c;
  if (s = ReadPackets(req.in_path, bytes, header, req, &c); !s.ok()) return s;
  KeepIncreasingTimes(&c.nav, sum);
  if (c.nav.fixes.empty() || c.nav.attitude.empty())
    return Status::InvalidInput(
        req.in_path + ": no position fixes or no attitude (need both)");
  UtmLocalFrame frame;
  if (s = SurveyFrame(req.in_path, c.nav, &frame); !s.ok()) return s;
  Manifest m = SurveyManifest("xtf", req.in_path, options, frame,
                              c.nav.has_depth, !c.pings.empty());
  AddSurveyFigures(c.nav, frame, &m);
  auto w = DatasetWriter::Create(req.out_dir, m, &s);
  if (!w) return s;
  if (s = WriteSurveyNavigation(c.nav, frame, options, w.get(), sum); !s.ok())
    return s;
  if (!c.pings.empty()) {
    if (s = WriteMultibeam(c.pings, w.get(), sum); !s.ok()) return s;
  }
  if (c.sidescan_pings > 0) {
    sum->records["sidescan_pings"] = c.sidescan_pings;
    sum->records["sidescan_samples"] = c.sidescan_samples;
    sum->records["sidescan_pings_without_navigation"] = c.sonar_without_nav;
    sum->notes.push_back(
        "sidescan samples are read and checked; dataset format v1 has no "
        "sidescan stream, so only the pings' navigation is imported");
  }
  for (const auto& [type, n] : c.skipped)
    sum->records["skipped_packets_type_" + std::to_string(type)] = n;
  return w->Finish();
}

}  // namespace auvslam
