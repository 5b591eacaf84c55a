#include "datasets/stream_io.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string_view>
#include <vector>

#include "datasets/line_source.h"
#include "datasets/number_format.h"
#include "datasets/tum.h"

namespace auvslam {

Time RecordTime(const Record& r) {
  return std::visit([](const auto& rec) { return rec.t; }, r);
}

namespace {

std::string RecordWhere(const std::string& file, long record,
                        const std::string& field) {
  return file + ": record " + std::to_string(record) + ": field '" + field +
         "': ";
}

// ----------------------------------------------------------------- CSV tables

const std::vector<std::string>& CsvColumns(StreamKind kind) {
  static const std::vector<std::string> kDvl = {
      "t_s",        "vx_mps",     "vy_mps",     "vz_mps",
      "std_vx_mps", "std_vy_mps", "std_vz_mps", "valid"};
  static const std::vector<std::string> kAttitude = {
      "t_s",           "roll_rad",    "pitch_rad",     "yaw_rad",
      "p_radps",       "q_radps",     "r_radps",       "std_roll_rad",
      "std_pitch_rad", "std_yaw_rad", "std_rate_radps"};
  static const std::vector<std::string> kDepth = {"t_s", "depth_m", "std_m"};
  static const std::vector<std::string> kFix = {
      "t_s",    "x_m",    "y_m",    "z_m",    "cxx_m2",
      "cxy_m2", "cxz_m2", "cyy_m2", "cyz_m2", "czz_m2"};
  static const std::vector<std::string> kLbl = {"t_s", "beacon_id", "range_m",
                                                "std_m"};
  static const std::vector<std::string> kLandmarks = {
      "t_s", "landmark_id", "x_m", "y_m", "cxx_m2", "cxy_m2", "cyy_m2"};
  static const std::vector<std::string> kOdometry = {
      "t_s",    "dx_m",       "dy_m",   "dyaw_rad",   "cxx_m2",
      "cxy_m2", "cxyaw_mrad", "cyy_m2", "cyyaw_mrad", "cyawyaw_rad2"};
  static const std::vector<std::string> kIce = {
      "t_s",         "x_ice_m",   "y_ice_m",    "z_ice_m",
      "yaw_ice_rad", "ice_x_m",   "ice_y_m",    "ice_yaw_rad",
      "ice_u_mps",   "ice_v_mps", "ice_r_radps"};
  static const std::vector<std::string> kNone;
  switch (kind) {
    case StreamKind::kDvl:
      return kDvl;
    case StreamKind::kAttitude:
      return kAttitude;
    case StreamKind::kDepth:
      return kDepth;
    case StreamKind::kGps:
    case StreamKind::kUsbl:
      return kFix;
    case StreamKind::kLbl:
      return kLbl;
    case StreamKind::kLandmarks:
      return kLandmarks;
    case StreamKind::kOdometry2d:
      return kOdometry;
    case StreamKind::kIceTruth:
      return kIce;
    default:
      return kNone;
  }
}

// Symmetric matrix from its upper triangle, row by row.
template <int N>
Eigen::Matrix<double, N, N> FromUpper(const double* u) {
  Eigen::Matrix<double, N, N> m;
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) m(i, j) = m(j, i) = u[k++];
  return m;
}
template <int N>
void ToUpper(const Eigen::Matrix<double, N, N>& m, double* u) {
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) u[k++] = m(i, j);
}
template <int N>
bool IsPsd(const Eigen::Matrix<double, N, N>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(
      m, Eigen::EigenvaluesOnly);
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  return es.eigenvalues().minCoeff() >= -1e-9 * scale;
}

bool IsInteger(double v) { return v == std::floor(v) && std::abs(v) < 9.0e15; }

// The readers' rule for covariances, applied before writing, so that no
// writer (an importer, the simulator) makes a file that does not read back.
bool CovarianceIsPsd(const Record& r) {
  if (const auto* f = std::get_if<PositionFixRecord>(&r))
    return IsPsd<3>(f->covariance_m2);
  if (const auto* l = std::get_if<LandmarkObservation>(&r))
    return IsPsd<2>(l->covariance_m2);
  if (const auto* o = std::get_if<Odometry2dRecord>(&r))
    return IsPsd<3>(o->covariance);
  return true;
}

// Decodes one CSV row (values in column order). On a semantic error sets
// *bad_column and *message.
bool DecodeCsv(StreamKind kind, const double* v, const Manifest& manifest,
               Record* out, int* bad_column, std::string* message) {
  auto fail = [&](int col, const std::string& msg) {
    *bad_column = col;
    *message = msg;
    return false;
  };
  const Time t = Time::FromSeconds(v[0]);
  switch (kind) {
    case StreamKind::kDvl: {
      DvlRecord r;
      r.t = t;
      r.velocity_body_mps = Eigen::Vector3d(v[1], v[2], v[3]);
      r.velocity_std_mps = Eigen::Vector3d(v[4], v[5], v[6]);
      for (int c = 4; c <= 6; ++c)
        if (v[c] < 0) return fail(c, "standard deviation must be >= 0");
      if (v[7] != 0 && v[7] != 1) return fail(7, "must be 0 or 1");
      r.valid = v[7] == 1;
      *out = r;
      return true;
    }
    case StreamKind::kAttitude: {
      AttitudeRecord r;
      r.t = t;
      r.roll_rad = v[1];
      r.pitch_rad = v[2];
      r.yaw_rad = v[3];
      r.rate_body_radps = Eigen::Vector3d(v[4], v[5], v[6]);
      r.std_rad = Eigen::Vector3d(v[7], v[8], v[9]);
      r.rate_std_radps = v[10];
      for (int c = 7; c <= 10; ++c)
        if (v[c] < 0) return fail(c, "standard deviation must be >= 0");
      *out = r;
      return true;
    }
    case StreamKind::kDepth: {
      DepthRecord r;
      r.t = t;
      r.depth_m = v[1];
      r.std_m = v[2];
      if (v[2] < 0) return fail(2, "standard deviation must be >= 0");
      *out = r;
      return true;
    }
    case StreamKind::kGps:
    case StreamKind::kUsbl: {
      PositionFixRecord r;
      r.t = t;
      r.source = kind == StreamKind::kGps ? PositionFixRecord::Source::kGps
                                          : PositionFixRecord::Source::kUsbl;
      r.position_m = Eigen::Vector3d(v[1], v[2], v[3]);
      r.covariance_m2 = FromUpper<3>(v + 4);
      if (!IsPsd<3>(r.covariance_m2))
        return fail(4, "covariance is not positive semidefinite");
      *out = r;
      return true;
    }
    case StreamKind::kLbl: {
      LblRangeRecord r;
      r.t = t;
      if (!DoubleToInt(v[1], &r.beacon_id))
        return fail(1, "expected an integer id");
      if (!manifest.FindBeacon(r.beacon_id)) {
        return fail(1, "beacon " + std::to_string(r.beacon_id) +
                           " is not in dataset.yaml");
      }
      r.range_m = v[2];
      if (v[2] < 0) return fail(2, "range must be >= 0");
      r.std_m = v[3];
      if (v[3] < 0) return fail(3, "standard deviation must be >= 0");
      *out = r;
      return true;
    }
    case StreamKind::kLandmarks: {
      LandmarkObservation r;
      r.t = t;
      if (!IsInteger(v[1]))
        return fail(1, "expected an integer id (-1: unknown)");
      r.landmark_id = static_cast<int64_t>(v[1]);
      r.position_body_m = Eigen::Vector2d(v[2], v[3]);
      r.covariance_m2 = FromUpper<2>(v + 4);
      if (!IsPsd<2>(r.covariance_m2))
        return fail(4, "covariance is not positive semidefinite");
      *out = r;
      return true;
    }
    case StreamKind::kOdometry2d: {
      Odometry2dRecord r;
      r.t = t;
      r.delta = Eigen::Vector3d(v[1], v[2], v[3]);
      r.covariance = FromUpper<3>(v + 4);
      if (!IsPsd<3>(r.covariance))
        return fail(4, "covariance is not positive semidefinite");
      *out = r;
      return true;
    }
    case StreamKind::kIceTruth: {
      IceTruthRecord r;
      r.t = t;
      r.auv_position_ice_m = Eigen::Vector3d(v[1], v[2], v[3]);
      r.auv_yaw_ice_rad = v[4];
      r.ice_pose = Eigen::Vector3d(v[5], v[6], v[7]);
      r.ice_velocity = Eigen::Vector3d(v[8], v[9], v[10]);
      *out = r;
      return true;
    }
    default:
      return fail(0, "not a CSV stream");
  }
}

bool EncodeCsv(StreamKind kind, const Record& rec, std::vector<double>* v) {
  v->clear();
  switch (kind) {
    case StreamKind::kDvl: {
      auto* r = std::get_if<DvlRecord>(&rec);
      if (!r) return false;
      *v = {r->t.seconds(),           r->velocity_body_mps.x(),
            r->velocity_body_mps.y(), r->velocity_body_mps.z(),
            r->velocity_std_mps.x(),  r->velocity_std_mps.y(),
            r->velocity_std_mps.z(),  r->valid ? 1.0 : 0.0};
      return true;
    }
    case StreamKind::kAttitude: {
      auto* r = std::get_if<AttitudeRecord>(&rec);
      if (!r) return false;
      *v = {r->t.seconds(),         r->roll_rad,
            r->pitch_rad,           r->yaw_rad,
            r->rate_body_radps.x(), r->rate_body_radps.y(),
            r->rate_body_radps.z(), r->std_rad.x(),
            r->std_rad.y(),         r->std_rad.z(),
            r->rate_std_radps};
      return true;
    }
    case StreamKind::kDepth: {
      auto* r = std::get_if<DepthRecord>(&rec);
      if (!r) return false;
      *v = {r->t.seconds(), r->depth_m, r->std_m};
      return true;
    }
    case StreamKind::kGps:
    case StreamKind::kUsbl: {
      auto* r = std::get_if<PositionFixRecord>(&rec);
      const auto want = kind == StreamKind::kGps
                            ? PositionFixRecord::Source::kGps
                            : PositionFixRecord::Source::kUsbl;
      if (!r || r->source != want) return false;
      v->resize(10);
      (*v)[0] = r->t.seconds();
      (*v)[1] = r->position_m.x();
      (*v)[2] = r->position_m.y();
      (*v)[3] = r->position_m.z();
      ToUpper<3>(r->covariance_m2, v->data() + 4);
      return true;
    }
    case StreamKind::kLbl: {
      auto* r = std::get_if<LblRangeRecord>(&rec);
      if (!r) return false;
      *v = {r->t.seconds(), static_cast<double>(r->beacon_id), r->range_m,
            r->std_m};
      return true;
    }
    case StreamKind::kLandmarks: {
      auto* r = std::get_if<LandmarkObservation>(&rec);
      if (!r) return false;
      v->resize(7);
      (*v)[0] = r->t.seconds();
      (*v)[1] = static_cast<double>(r->landmark_id);
      (*v)[2] = r->position_body_m.x();
      (*v)[3] = r->position_body_m.y();
      ToUpper<2>(r->covariance_m2, v->data() + 4);
      return true;
    }
    case StreamKind::kOdometry2d: {
      auto* r = std::get_if<Odometry2dRecord>(&rec);
      if (!r) return false;
      v->resize(10);
      (*v)[0] = r->t.seconds();
      (*v)[1] = r->delta.x();
      (*v)[2] = r->delta.y();
      (*v)[3] = r->delta.z();
      ToUpper<3>(r->covariance, v->data() + 4);
      return true;
    }
    case StreamKind::kIceTruth: {
      auto* r = std::get_if<IceTruthRecord>(&rec);
      if (!r) return false;
      *v = {r->t.seconds(),
            r->auv_position_ice_m.x(),
            r->auv_position_ice_m.y(),
            r->auv_position_ice_m.z(),
            r->auv_yaw_ice_rad,
            r->ice_pose.x(),
            r->ice_pose.y(),
            r->ice_pose.z(),
            r->ice_velocity.x(),
            r->ice_velocity.y(),
            r->ice_velocity.z()};
      return true;
    }
    default:
      return false;
  }
}

// ------------------------------------------------------------ line reading

void Split(std::string_view line, char sep,
           std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  while (true) {
    size_t p = line.find(sep, start);
    if (p == std::string_view::npos) {
      fields->push_back(line.substr(start));
      return;
    }
    fields->push_back(line.substr(start, p - start));
    start = p + 1;
  }
}

std::string Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return std::string(s);
}

// ------------------------------------------------------------ CSV reader

class CsvStreamReader : public StreamReader {
 public:
  CsvStreamReader(StreamKind kind, const std::string& name,
                  const Manifest& manifest)
      : StreamReader(kind, name),
        manifest_(manifest),
        columns_(CsvColumns(kind)) {}

  bool OpenFile(const std::string& path) {
    if (!src_.Open(path)) {
      status_ = Status::InvalidInput(name_ + ": cannot open file");
      return false;
    }
    std::string header;
    if (!src_.Next(&header)) {
      status_ = Status::InvalidInput(name_ +
                                     ":1: empty file: expected a header line");
      return false;
    }
    std::vector<std::string_view> names;
    Split(header, ',', &names);
    file_to_col_.assign(names.size(), -1);
    std::vector<bool> seen(columns_.size(), false);
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string n = Trim(names[i]);
      int col = -1;
      for (size_t c = 0; c < columns_.size(); ++c)
        if (columns_[c] == n) col = static_cast<int>(c);
      if (col < 0) {
        status_ = Status::InvalidInput(Where(name_, 1, n) + "unknown column");
        return false;
      }
      if (seen[col]) {
        status_ = Status::InvalidInput(Where(name_, 1, n) + "duplicate column");
        return false;
      }
      seen[col] = true;
      file_to_col_[i] = col;
    }
    for (size_t c = 0; c < columns_.size(); ++c) {
      if (!seen[c]) {
        status_ = Status::InvalidInput(Where(name_, 1, columns_[c]) +
                                       "missing column");
        return false;
      }
    }
    values_.resize(columns_.size());
    return true;
  }

  bool Next(Record* record) override {
    if (!status_.ok()) return false;
    while (src_.Next(&line_)) {
      if (IsBlank(line_)) continue;
      const long ln = src_.line_no();
      Split(line_, ',', &fields_);
      if (fields_.size() != file_to_col_.size()) {
        status_ = Status::InvalidInput(Where(name_, ln) + "expected " +
                                       std::to_string(file_to_col_.size()) +
                                       " fields, got " +
                                       std::to_string(fields_.size()));
        return false;
      }
      for (size_t i = 0; i < fields_.size(); ++i) {
        const int col = file_to_col_[i];
        double v;
        if (!ParseDouble(fields_[i], &v)) {
          status_ =
              Status::InvalidInput(Where(name_, ln, columns_[col]) +
                                   "not a number: '" + Trim(fields_[i]) + "'");
          return false;
        }
        if (!std::isfinite(v)) {
          status_ = Status::InvalidInput(Where(name_, ln, columns_[col]) +
                                         "must be finite, got '" +
                                         Trim(fields_[i]) + "'");
          return false;
        }
        values_[col] = v;
      }
      int bad = 0;
      std::string msg;
      if (!DecodeCsv(kind_, values_.data(), manifest_, record, &bad, &msg)) {
        status_ = Status::InvalidInput(Where(name_, ln, columns_[bad]) + msg);
        return false;
      }
      if (!CheckTime(RecordTime(*record), Where(name_, ln, "t_s")))
        return false;
      ++count_;
      return true;
    }
    return false;
  }

 private:
  const Manifest& manifest_;
  const std::vector<std::string>& columns_;
  LineSource src_;
  std::vector<int> file_to_col_;
  std::vector<double> values_;
  std::string line_;
  std::vector<std::string_view> fields_;
};

// ------------------------------------------------------------ TUM reader

// The ground-truth stream: datasets/tum.h's reader, whose checks include the
// time order.
class TumStreamReader : public StreamReader {
 public:
  TumStreamReader(const std::string& name)
      : StreamReader(StreamKind::kGroundTruth, name) {}
  bool OpenFile(const std::string& path) {
    if (tum_.Open(path)) return true;
    status_ = tum_.status();
    return false;
  }
  bool Next(Record* record) override {
    GroundTruthPose p;
    if (!tum_.Next(&p)) {
      status_ = tum_.status();
      return false;
    }
    *record = p;
    ++count_;
    return true;
  }

 private:
  TumReader tum_;
};

// ------------------------------------------------------------ binary files

// Header: 8-byte magic, u32 format version (1), u32 reserved (0).
const char* BinaryMagic(StreamKind kind) {
  switch (kind) {
    case StreamKind::kMultibeam:
      return "AUVSLMB1";
    case StreamKind::kFls:
      return "AUVSLFS1";
    case StreamKind::kScan2d:
      return "AUVSLRS1";
    default:
      return nullptr;
  }
}

constexpr uint32_t kMaxBeams = 1u << 16;
constexpr uint64_t kMaxBinCells = 1ull << 26;

void PutU32(uint32_t v, std::string* out) {
  for (int i = 0; i < 4; ++i)
    out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void PutU64(uint64_t v, std::string* out) {
  for (int i = 0; i < 8; ++i)
    out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void PutF32(float f, std::string* out) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  PutU32(u, out);
}
void PutF64(double d, std::string* out) {
  uint64_t u;
  std::memcpy(&u, &d, 8);
  PutU64(u, out);
}
uint32_t GetU32(const unsigned char* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
         uint32_t(p[3]) << 24;
}
uint64_t GetU64(const unsigned char* p) {
  return uint64_t(GetU32(p)) | uint64_t(GetU32(p + 4)) << 32;
}
float GetF32(const unsigned char* p) {
  const uint32_t u = GetU32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
double GetF64(const unsigned char* p) {
  const uint64_t u = GetU64(p);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}

class BinaryStreamReader : public StreamReader {
 public:
  BinaryStreamReader(StreamKind kind, const std::string& name)
      : StreamReader(kind, name) {}

  bool OpenFile(const std::string& path) {
    in_.rdbuf()->pubsetbuf(iobuf_.data(), iobuf_.size());
    in_.open(path, std::ios::binary);
    if (!in_) {
      status_ = Status::InvalidInput(name_ + ": cannot open file");
      return false;
    }
    unsigned char h[16];
    if (!ReadBytes(h, 16)) {
      status_ = Status::InvalidInput(name_ +
                                     ": file header truncated (need 16 bytes)");
      return false;
    }
    if (std::memcmp(h, BinaryMagic(kind_), 8) != 0) {
      status_ = Status::InvalidInput(
          name_ + ": bad magic: not a " + StreamName(kind_) +
          " file of format v1 (expected '" + BinaryMagic(kind_) + "')");
      return false;
    }
    if (GetU32(h + 8) != 1) {
      status_ = Status::InvalidInput(name_ + ": unsupported binary version " +
                                     std::to_string(GetU32(h + 8)));
      return false;
    }
    return true;
  }

  bool Next(Record* record) override {
    if (!status_.ok()) return false;
    record_no_ = count_ + 1;
    record_offset_ = offset_;
    // Clean end of file: nothing at all of the next record.
    if (in_.peek() == std::char_traits<char>::eof()) return false;
    bool ok = false;
    switch (kind_) {
      case StreamKind::kMultibeam:
        ok = ReadMultibeam(record);
        break;
      case StreamKind::kFls:
        ok = ReadFls(record);
        break;
      case StreamKind::kScan2d:
        ok = ReadScan2d(record);
        break;
      default:
        break;
    }
    if (!ok) return false;
    if (!CheckTime(RecordTime(*record), RecordWhere(name_, record_no_, "t_s")))
      return false;
    ++count_;
    return true;
  }

 private:
  bool ReadBytes(unsigned char* p, size_t n) {
    in_.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(n));
    offset_ += static_cast<uint64_t>(in_.gcount());
    return static_cast<size_t>(in_.gcount()) == n;
  }
  // Reads n bytes of `field`; a short read is a truncated record.
  bool Need(size_t n, const char* field) {
    buf_.resize(n);
    if (n == 0) return true;
    if (!ReadBytes(buf_.data(), n)) {
      status_ = Status::InvalidInput(RecordWhere(name_, record_no_, field) +
                                     "truncated record (starts at byte " +
                                     std::to_string(record_offset_) + ")");
      return false;
    }
    return true;
  }
  bool Bad(const char* field, const std::string& msg) {
    status_ = Status::InvalidInput(RecordWhere(name_, record_no_, field) + msg);
    return false;
  }
  bool Finite(float v, const char* field) {
    return std::isfinite(v) ? true : Bad(field, "must be finite");
  }

  bool ReadMultibeam(Record* record) {
    MultibeamPing p;
    if (!Need(12, "t_s")) return false;
    const double t = GetF64(buf_.data());
    if (!std::isfinite(t)) return Bad("t_s", "must be finite");
    p.t = Time::FromSeconds(t);
    const uint32_t n = GetU32(buf_.data() + 8);
    if (n > kMaxBeams)
      return Bad("n_beams", "implausible beam count " + std::to_string(n));
    if (!Need(size_t(n) * 16, "beams")) return false;
    p.beams.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
      const unsigned char* b = buf_.data() + 16 * i;
      MultibeamBeam& beam = p.beams[i];
      beam.range_m = GetF32(b);
      beam.across_rad = GetF32(b + 4);
      beam.along_rad = GetF32(b + 8);
      beam.quality = GetF32(b + 12);
      if (!Finite(beam.range_m, "range_m") ||
          !Finite(beam.across_rad, "across_rad") ||
          !Finite(beam.along_rad, "along_rad") ||
          !Finite(beam.quality, "quality"))
        return false;
      if (beam.range_m < 0)
        return Bad("range_m", "beam " + std::to_string(i) + ": negative range");
      if (beam.quality < 0 || beam.quality > 1)
        return Bad("quality",
                   "beam " + std::to_string(i) + ": must be in [0, 1]");
    }
    *record = std::move(p);
    return true;
  }

  bool ReadFls(Record* record) {
    FlsScan s;
    if (!Need(24, "t_s")) return false;
    const double t = GetF64(buf_.data());
    if (!std::isfinite(t)) return Bad("t_s", "must be finite");
    s.t = Time::FromSeconds(t);
    s.range_min_m = GetF32(buf_.data() + 8);
    s.range_max_m = GetF32(buf_.data() + 12);
    const uint32_t n = GetU32(buf_.data() + 16);
    const uint32_t bins = GetU32(buf_.data() + 20);
    if (!Finite(s.range_min_m, "range_min_m") ||
        !Finite(s.range_max_m, "range_max_m"))
      return false;
    if (s.range_min_m < 0 || s.range_max_m <= s.range_min_m)
      return Bad("range_max_m", "need 0 <= range_min_m < range_max_m");
    if (n > kMaxBeams)
      return Bad("n_beams", "implausible beam count " + std::to_string(n));
    if (uint64_t(n) * bins > kMaxBinCells)
      return Bad("n_bins", "implausible bin count " + std::to_string(bins));
    s.n_bins = static_cast<int>(bins);
    if (!Need(size_t(n) * 8, "bearing_rad")) return false;
    s.bearing_rad.resize(n);
    s.first_return_m.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
      s.bearing_rad[i] = GetF32(buf_.data() + 4 * i);
      s.first_return_m[i] = GetF32(buf_.data() + 4 * (n + i));
      if (!Finite(s.bearing_rad[i], "bearing_rad") ||
          !Finite(s.first_return_m[i], "first_return_m"))
        return false;
    }
    if (!Need(size_t(n) * bins, "intensity")) return false;
    s.intensity.assign(buf_.begin(), buf_.begin() + size_t(n) * bins);
    *record = std::move(s);
    return true;
  }

  bool ReadScan2d(Record* record) {
    RangeScan2d s;
    if (!Need(24, "t_s")) return false;
    const double t = GetF64(buf_.data());
    if (!std::isfinite(t)) return Bad("t_s", "must be finite");
    s.t = Time::FromSeconds(t);
    s.angle_min_rad = GetF32(buf_.data() + 8);
    s.angle_increment_rad = GetF32(buf_.data() + 12);
    s.range_max_m = GetF32(buf_.data() + 16);
    const uint32_t n = GetU32(buf_.data() + 20);
    if (!Finite(s.angle_min_rad, "angle_min_rad") ||
        !Finite(s.angle_increment_rad, "angle_increment_rad") ||
        !Finite(s.range_max_m, "range_max_m"))
      return false;
    if (n > kMaxBeams)
      return Bad("n_ranges", "implausible beam count " + std::to_string(n));
    if (!Need(size_t(n) * 4, "ranges_m")) return false;
    s.ranges_m.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
      s.ranges_m[i] = GetF32(buf_.data() + 4 * i);
      if (!Finite(s.ranges_m[i], "ranges_m")) return false;
    }
    *record = std::move(s);
    return true;
  }

  std::vector<char> iobuf_ = std::vector<char>(1 << 16);
  std::ifstream in_;
  std::vector<unsigned char> buf_;
  uint64_t offset_ = 0;
  uint64_t record_offset_ = 0;
  long record_no_ = 0;
};

// ------------------------------------------------------------ writers

class FileStreamWriter : public StreamWriter {
 public:
  FileStreamWriter(StreamKind kind) : StreamWriter(kind) {}

  bool OpenFile(const std::string& path, Status* status) {
    out_.rdbuf()->pubsetbuf(iobuf_.data(), iobuf_.size());
    out_.open(path, std::ios::binary | std::ios::trunc);
    if (!out_) {
      *status = Status::RunFailed(path + ": cannot create file");
      return false;
    }
    path_ = path;
    std::string header;
    if (const char* magic = BinaryMagic(kind_)) {
      header.append(magic, 8);
      PutU32(1, &header);
      PutU32(0, &header);
    } else if (kind_ == StreamKind::kGroundTruth) {
      header = kTumHeader;
    } else {
      const auto& cols = CsvColumns(kind_);
      for (size_t i = 0; i < cols.size(); ++i)
        header += (i ? "," : "") + cols[i];
      header += "\n";
    }
    out_.write(header.data(), static_cast<std::streamsize>(header.size()));
    return true;
  }

  Status Write(const Record& record) override {
    line_.clear();
    if (!Encode(record)) {
      return Status::InvalidInput(
          std::string("record type does not match stream '") +
          StreamName(kind_) + "'");
    }
    if (!CovarianceIsPsd(record))
      return Status::InvalidInput("covariance is not positive semidefinite");
    Status s = CheckTime(RecordTime(record));
    if (!s.ok()) return s;
    out_.write(line_.data(), static_cast<std::streamsize>(line_.size()));
    ++count_;
    return Status::Ok();
  }

  Status Close() override {
    out_.flush();
    if (!out_) return Status::RunFailed(path_ + ": write failed (disk full?)");
    out_.close();
    return Status::Ok();
  }

 private:
  bool Encode(const Record& record) {
    switch (kind_) {
      case StreamKind::kGroundTruth: {
        auto* p = std::get_if<GroundTruthPose>(&record);
        if (!p) return false;
        AppendTumLine(p->t, p->position_m, p->orientation, &line_);
        return true;
      }
      case StreamKind::kMultibeam: {
        auto* p = std::get_if<MultibeamPing>(&record);
        if (!p) return false;
        PutF64(p->t.seconds(), &line_);
        PutU32(static_cast<uint32_t>(p->beams.size()), &line_);
        for (const MultibeamBeam& b : p->beams) {
          PutF32(b.range_m, &line_);
          PutF32(b.across_rad, &line_);
          PutF32(b.along_rad, &line_);
          PutF32(b.quality, &line_);
        }
        return true;
      }
      case StreamKind::kFls: {
        auto* s = std::get_if<FlsScan>(&record);
        if (!s) return false;
        const size_t n = s->bearing_rad.size();
        if (s->first_return_m.size() != n ||
            s->intensity.size() != n * size_t(s->n_bins))
          return false;
        PutF64(s->t.seconds(), &line_);
        PutF32(s->range_min_m, &line_);
        PutF32(s->range_max_m, &line_);
        PutU32(static_cast<uint32_t>(n), &line_);
        PutU32(static_cast<uint32_t>(s->n_bins), &line_);
        for (float b : s->bearing_rad) PutF32(b, &line_);
        for (float r : s->first_return_m) PutF32(r, &line_);
        line_.append(reinterpret_cast<const char*>(s->intensity.data()),
                     s->intensity.size());
        return true;
      }
      case StreamKind::kScan2d: {
        auto* s = std::get_if<RangeScan2d>(&record);
        if (!s) return false;
        PutF64(s->t.seconds(), &line_);
        PutF32(s->angle_min_rad, &line_);
        PutF32(s->angle_increment_rad, &line_);
        PutF32(s->range_max_m, &line_);
        PutU32(static_cast<uint32_t>(s->ranges_m.size()), &line_);
        for (float r : s->ranges_m) PutF32(r, &line_);
        return true;
      }
      default: {
        if (!EncodeCsv(kind_, record, &values_)) return false;
        for (size_t i = 0; i < values_.size(); ++i) {
          if (i) line_ += ',';
          AppendDouble(values_[i], &line_);
        }
        line_ += '\n';
        return true;
      }
    }
  }

  std::vector<char> iobuf_ = std::vector<char>(1 << 16);
  std::ofstream out_;
  std::string path_;
  std::string line_;
  std::vector<double> values_;
};

}  // namespace

bool StreamReader::CheckTime(Time t, const std::string& where) {
  if (have_last_) {
    const bool bad = StreamAllowsEqualTimes(kind_) ? t < last_t_ : t <= last_t_;
    if (bad) {
      status_ = Status::InvalidInput(
          where + "time " + FormatDouble(t.seconds()) + " s is not " +
          (StreamAllowsEqualTimes(kind_) ? "non-decreasing" : "increasing") +
          " (previous record: " + FormatDouble(last_t_.seconds()) + " s)");
      return false;
    }
  }
  have_last_ = true;
  last_t_ = t;
  return true;
}

Status StreamWriter::CheckTime(Time t) {
  if (!t.IsFinite())
    return Status::InvalidInput(std::string(StreamName(kind_)) +
                                ": non-finite time");
  if (have_last_) {
    const bool bad = StreamAllowsEqualTimes(kind_) ? t < last_t_ : t <= last_t_;
    if (bad) {
      return Status::InvalidInput(std::string(StreamName(kind_)) + ": time " +
                                  FormatDouble(t.seconds()) +
                                  " s written after " +
                                  FormatDouble(last_t_.seconds()) + " s");
    }
  }
  have_last_ = true;
  last_t_ = t;
  return Status::Ok();
}

std::unique_ptr<StreamReader> StreamReader::Open(const std::string& dir,
                                                 const StreamInfo& info,
                                                 const Manifest& manifest,
                                                 Status* status) {
  const std::string path = dir + "/" + info.file;
  {
    std::ifstream probe(path);
    if (!probe) {
      *status = Status::InvalidInput(
          Where(dir + "/dataset.yaml", info.manifest_line,
                std::string("streams.") + StreamName(info.kind)) +
          "file '" + info.file + "' is missing");
      return nullptr;
    }
  }
  std::unique_ptr<StreamReader> reader;
  bool ok = false;
  if (BinaryMagic(info.kind)) {
    auto r = std::make_unique<BinaryStreamReader>(info.kind, path);
    ok = r->OpenFile(path);
    reader = std::move(r);
  } else if (info.kind == StreamKind::kGroundTruth) {
    auto r = std::make_unique<TumStreamReader>(path);
    ok = r->OpenFile(path);
    reader = std::move(r);
  } else {
    auto r = std::make_unique<CsvStreamReader>(info.kind, path, manifest);
    ok = r->OpenFile(path);
    reader = std::move(r);
  }
  if (!ok) {
    *status = reader->status();
    return nullptr;
  }
  *status = Status::Ok();
  return reader;
}

std::unique_ptr<StreamWriter> StreamWriter::Create(const std::string& dir,
                                                   const StreamInfo& info,
                                                   Status* status) {
  auto w = std::make_unique<FileStreamWriter>(info.kind);
  if (!w->OpenFile(dir + "/" + info.file, status)) return nullptr;
  *status = Status::Ok();
  return w;
}

}  // namespace auvslam
