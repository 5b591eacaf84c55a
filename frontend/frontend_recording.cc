#include "frontend/frontend_recording.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "datasets/config_binder.h"
#include "datasets/fingerprint.h"
#include "datasets/number_format.h"
#include "frontend/constraints_io.h"

namespace auvslam {
namespace {

namespace fs = std::filesystem;

const char* const kTitle = "# auvslam frontend recording";

std::vector<std::string> Columns() {
  std::vector<std::string> c = {"t_from", "t_to", "dx", "dy", "dyaw", "dz"};
  for (int i = 1; i <= 4; ++i)
    for (int j = 1; j <= 4; ++j)
      c.push_back("c" + std::to_string(i) + std::to_string(j));
  for (const char* n : {"roll", "pitch", "yaw", "depth", "depth_std", "yaw_std",
                        "u", "v", "w", "anchor", "constraint", "observations"})
    c.push_back(n);
  return c;
}

std::string ColumnLine() {
  std::string s;
  for (const std::string& c : Columns()) s += (s.empty() ? "" : ",") + c;
  return s;
}

// The observation streams: what the frontend passes through unchanged.
bool IsObservation(StreamKind k) {
  switch (k) {
    case StreamKind::kGps:
    case StreamKind::kUsbl:
    case StreamKind::kLbl:
    case StreamKind::kLandmarks:
    case StreamKind::kMultibeam:
    case StreamKind::kFls:
    case StreamKind::kScan2d:
      return true;
    default:
      return false;
  }
}

// An observation record as the frontend event it passes through as.
FrontendEvent AsFrontendEvent(const Event& e) {
  return std::visit(
      [](const auto& r) -> FrontendEvent {
        using T = std::decay_t<decltype(r)>;
        if constexpr (std::is_constructible_v<FrontendEvent, T>)
          return r;
        else
          return FrontendEvent();  // not an observation (not reached)
      },
      e.record);
}

// The increment row's text (without the trailing fields).
void AppendIncrement(const OdometryIncrement& inc, std::string* s) {
  const PlanarIncrement& p = inc.increment;
  const double v[] = {p.t_from.seconds(), p.t_to.seconds(), p.delta.x(),
                      p.delta.y(),        p.delta.yaw(),    p.dz_m};
  for (double x : v) AppendDouble(x, s), *s += ',';
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) AppendDouble(p.covariance(i, j), s), *s += ',';
  const double w[] = {inc.rpy_rad(0),         inc.rpy_rad(1),
                      inc.rpy_rad(2),         inc.depth_m,
                      inc.depth_std_m,        inc.yaw_std_rad,
                      inc.velocity_body_mps(0), inc.velocity_body_mps(1),
                      inc.velocity_body_mps(2)};
  for (double x : w) AppendDouble(x, s), *s += ',';
  *s += inc.anchor ? "1," : "0,";
}

bool SameConstraint(const LoopConstraint& a, const LoopConstraint& b) {
  return a.t_from == b.t_from && a.t_to == b.t_to &&
         a.relative == b.relative && a.covariance == b.covariance &&
         a.score == b.score;
}

struct Trailer {
  std::string mode;
  long increments = 0, trailing_observations = 0;
  FrontendSummary summary;
};

std::string TrailerLine(const Trailer& t) {
  const FrontendSummary& s = t.summary;
  return "# end: mode=" + t.mode +
         " increments=" + std::to_string(t.increments) +
         " trailing_observations=" + std::to_string(t.trailing_observations) +
         " events_in=" + std::to_string(s.events_in) +
         " dvl_updates=" + std::to_string(s.dvl_updates) +
         " attitude_updates=" + std::to_string(s.attitude_updates) +
         " depth_updates=" + std::to_string(s.depth_updates) +
         " odometry_records=" + std::to_string(s.odometry_records);
}

bool ParseCount(const std::string& text, long* v) {
  if (text.empty() || text.size() > 18) return false;
  for (char c : text)
    if (c < '0' || c > '9') return false;
  *v = std::stol(text);
  return true;
}

// "# end: key=value ..." with the keys of TrailerLine in order.
Status ParseTrailer(const std::string& path, long ln, const std::string& line,
                    Trailer* t) {
  std::istringstream in(line.substr(7));
  const char* keys[] = {"mode",          "increments",       "trailing_observations",
                        "events_in",     "dvl_updates",      "attitude_updates",
                        "depth_updates", "odometry_records"};
  long* counts[] = {nullptr,
                    &t->increments,
                    &t->trailing_observations,
                    &t->summary.events_in,
                    &t->summary.dvl_updates,
                    &t->summary.attitude_updates,
                    &t->summary.depth_updates,
                    &t->summary.odometry_records};
  for (int k = 0; k < 8; ++k) {
    std::string tok;
    const std::string key = std::string(keys[k]) + "=";
    if (!(in >> tok) || tok.compare(0, key.size(), key) != 0)
      return Status::InvalidInput(Where(path, ln, keys[k]) +
                                  "expected " + key + "VALUE");
    const std::string value = tok.substr(key.size());
    if (k == 0) {
      if (value != "dvl-ekf" && value != "odometry")
        return Status::InvalidInput(Where(path, ln, "mode") +
                                    "must be dvl-ekf or odometry, not '" +
                                    value + "'");
      t->mode = value;
    } else if (!ParseCount(value, counts[k])) {
      return Status::InvalidInput(Where(path, ln, keys[k]) +
                                  "not a count: '" + value + "'");
    }
  }
  std::string extra;
  if (in >> extra)
    return Status::InvalidInput(Where(path, ln) + "unexpected '" + extra +
                                "' after odometry_records");
  return Status::Ok();
}

}  // namespace

Status MakeFrontendRecordingKey(const Dataset& dataset,
                                const FrontendOptions& options,
                                const StartPose& start,
                                const std::vector<LoopConstraint>& constraints,
                                FrontendRecordingKey* key) {
  const Manifest& m = dataset.manifest();
  uint64_t h = kFingerprintStart;
  const fs::path dir(dataset.dir());
  {
    std::ifstream in(dir / "dataset.yaml", std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    if (!in)
      return Status::InvalidInput((dir / "dataset.yaml").string() +
                                  ": cannot read");
    FoldFingerprint(bytes.str(), &h);
  }
  for (const StreamInfo& s : m.streams) {
    std::error_code ec;
    const auto size = fs::file_size(dir / s.file, ec);
    if (ec)
      return Status::InvalidInput((dir / s.file).string() +
                                  ": cannot read: " + ec.message());
    FoldFingerprint(s.file + '\n' + std::to_string(size) + '\n', &h);
  }
  key->dataset_name = m.name;
  key->dataset = FingerprintHex(h);
  h = kFingerprintStart;
  FoldFingerprint(
      "format " + std::to_string(kFrontendRecordingFormat) + "\n", &h);
  FoldFingerprint(OptionsToYaml(options), &h);
  std::string s = start.source + "\n";
  for (double v : {start.t.seconds(), start.position_m.x(),
                   start.position_m.y(), start.position_m.z(), start.rpy_rad(0),
                   start.rpy_rad(1), start.rpy_rad(2)})
    AppendDouble(v, &s), s += '\n';
  FoldFingerprint(s, &h);
  FoldFingerprint(ConstraintsToCsv(constraints), &h);
  key->frontend = FingerprintHex(h);
  return Status::Ok();
}

Status RecordFrontend(const Dataset& dataset, const FrontendOptions& options,
                      const StartPose& start,
                      const std::vector<LoopConstraint>& constraints,
                      const std::string& path) {
  FrontendRecordingKey key;
  if (Status s =
          MakeFrontendRecordingKey(dataset, options, start, constraints, &key);
      !s.ok())
    return s;
  Frontend frontend(options, start, constraints);
  const std::vector<LoopConstraint>& sorted = frontend.constraints();
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return Status::RunFailed(path + ": cannot create file");
  std::string out = std::string(kTitle) + "\n# format: " +
                    std::to_string(kFrontendRecordingFormat) +
                    "\n# dataset: " + key.dataset_name + " " + key.dataset +
                    "\n# frontend: " + key.frontend + "\n" + ColumnLine() +
                    "\n";
  // A row is complete when the event after its increment is known: a
  // constraint (it follows its increment at once) or anything else.
  std::string row;
  bool pending = false;
  long observations = 0, increments = 0;
  size_t next_constraint = 0;
  bool broken = false;
  auto flush_row = [&](int constraint) {
    out += row + std::to_string(constraint) + "," +
           std::to_string(observations) + "\n";
    observations = 0;
    pending = false;
    if (out.size() > (1 << 20)) {
      std::fwrite(out.data(), 1, out.size(), f);
      out.clear();
    }
  };
  auto sink = [&](const FrontendEvent& e) {
    if (const auto* inc = std::get_if<OdometryIncrement>(&e)) {
      if (pending) flush_row(-1);
      row.clear();
      AppendIncrement(*inc, &row);
      pending = true;
      ++increments;
      return;
    }
    if (const auto* c = std::get_if<LoopConstraint>(&e)) {
      size_t k = next_constraint;
      while (k < sorted.size() && !SameConstraint(sorted[k], *c)) ++k;
      // A constraint always follows its increment (Frontend::Merge), in
      // t_to order.
      if (!pending || k == sorted.size()) {
        broken = true;
        return;
      }
      flush_row(static_cast<int>(k));
      next_constraint = k + 1;
      return;
    }
    if (pending) flush_row(-1);
    ++observations;
  };
  FrontendSummary sum;
  Status s = frontend.Run(dataset, sink, &sum);
  if (s.ok() && broken)
    s = Status::RunFailed(path +
                          ": a constraint that does not follow an increment "
                          "(cannot be recorded)");
  if (s.ok() && pending) flush_row(-1);
  Trailer t;
  t.mode = sum.mode;
  t.increments = increments;
  t.trailing_observations = observations;
  t.summary = sum;
  out += TrailerLine(t) + "\n";
  if (s.ok() && std::fwrite(out.data(), 1, out.size(), f) != out.size())
    s = Status::RunFailed(path + ": write failed");
  if (std::fclose(f) != 0 && s.ok())
    s = Status::RunFailed(path + ": write failed");
  if (!s.ok()) {
    std::remove(tmp.c_str());
    return s;
  }
  return RenameIntoPlace(tmp, path);
}

namespace {

// The file's first lines against the run's key, before any event.
Status CheckHeader(const std::string& path, const FrontendRecordingKey& key,
                   const std::string& dataset_dir,
                   const std::function<bool(std::string*)>& next_line) {
  std::string line;
  if (!next_line(&line) || line != kTitle)
    return Status::InvalidInput(Where(path, 1) + "not a frontend recording "
                                "(expected '" + std::string(kTitle) + "')");
  const std::string format =
      "# format: " + std::to_string(kFrontendRecordingFormat);
  if (!next_line(&line) || line != format)
    return Status::InvalidInput(Where(path, 2, "format") + "expected '" +
                                format + "', got '" + line + "'");
  const std::string dataset =
      "# dataset: " + key.dataset_name + " " + key.dataset;
  if (!next_line(&line) || line != dataset)
    return Status::InvalidInput(
        Where(path, 3, "dataset") + "recorded from another dataset ('" + line +
        "'); " + dataset_dir + " is '" + dataset.substr(2) + "'");
  const std::string frontend = "# frontend: " + key.frontend;
  if (!next_line(&line) || line != frontend)
    return Status::InvalidInput(
        Where(path, 4, "frontend") +
        "recorded with other frontend options, start pose or constraints ('" +
        line + "'; this run's: '" + frontend.substr(2) + "')");
  if (!next_line(&line) || line != ColumnLine())
    return Status::InvalidInput(Where(path, 5) + "expected the column line '" +
                                ColumnLine() + "'");
  return Status::Ok();
}

// One increment row: the increment, the index of the constraint after it
// (-1: none; below `constraints`) and the observations before it.
Status ParseRow(const std::string& path, long ln, const std::string& line,
                size_t constraints, OdometryIncrement* inc, int* constraint,
                int* observations) {
  static const std::vector<std::string> columns = Columns();
  const size_t n = columns.size();
  double v[64];
  size_t k = 0, begin = 0;
  while (true) {
    const size_t end = line.find(',', begin);
    const std::string_view tok(
        line.data() + begin,
        (end == std::string::npos ? line.size() : end) - begin);
    if (k >= n)
      return Status::InvalidInput(Where(path, ln) + "more than " +
                                  std::to_string(n) + " fields");
    if (!ParseDouble(tok, &v[k]))
      return Status::InvalidInput(Where(path, ln, columns[k]) +
                                  "not a number: '" + std::string(tok) + "'");
    ++k;
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  if (k != n)
    return Status::InvalidInput(Where(path, ln) + "expected " +
                                std::to_string(n) + " fields, got " +
                                std::to_string(k));
  int anchor;
  if (!DoubleToInt(v[n - 3], &anchor) || (anchor != 0 && anchor != 1))
    return Status::InvalidInput(Where(path, ln, "anchor") + "must be 0 or 1");
  if (!DoubleToInt(v[n - 2], constraint) || *constraint < -1 ||
      *constraint >= static_cast<int>(constraints))
    return Status::InvalidInput(Where(path, ln, "constraint") +
                                "must be -1 or a constraint index below " +
                                std::to_string(constraints));
  if (!DoubleToInt(v[n - 1], observations) || *observations < 0)
    return Status::InvalidInput(Where(path, ln, "observations") +
                                "must be a count >= 0");
  PlanarIncrement& p = inc->increment;
  p.t_from = Time::FromSeconds(v[0]);
  p.t_to = Time::FromSeconds(v[1]);
  p.delta = SE2(v[2], v[3], v[4]);
  p.dz_m = v[5];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) p.covariance(i, j) = v[6 + 4 * i + j];
  inc->rpy_rad = Eigen::Vector3d(v[22], v[23], v[24]);
  inc->depth_m = v[25];
  inc->depth_std_m = v[26];
  inc->yaw_std_rad = v[27];
  inc->velocity_body_mps = Eigen::Vector3d(v[28], v[29], v[30]);
  inc->anchor = anchor == 1;
  return Status::Ok();
}

}  // namespace

namespace {

// A recording's lines, numbered from 1 for the error messages, without a
// trailing CR.
struct RecordingLines {
  std::ifstream in;
  long ln = 0;
  bool Next(std::string* line) {
    if (!std::getline(in, *line)) return false;
    ++ln;
    if (!line->empty() && line->back() == '\r') line->pop_back();
    return true;
  }
};

// Opens `path` and reads its header, which must name this dataset and
// frontend (MakeFrontendRecordingKey); `r` is then at the first row.
Status OpenRecording(const Dataset& dataset, const FrontendOptions& options,
                     const StartPose& start,
                     const std::vector<LoopConstraint>& constraints,
                     const std::string& path, RecordingLines* r) {
  FrontendRecordingKey key;
  Status s =
      MakeFrontendRecordingKey(dataset, options, start, constraints, &key);
  if (!s.ok()) return s;
  r->in.open(path, std::ios::binary);
  if (!r->in) return Status::InvalidInput(path + ": cannot open file");
  return CheckHeader(path, key, dataset.dir(),
                     [r](std::string* line) { return r->Next(line); });
}

}  // namespace

Status CheckFrontendRecording(const Dataset& dataset,
                              const FrontendOptions& options,
                              const StartPose& start,
                              const std::vector<LoopConstraint>& constraints,
                              const std::string& path) {
  RecordingLines r;
  Status s = OpenRecording(dataset, options, start, constraints, path, &r);
  if (!s.ok()) return s;
  std::ifstream& in = r.in;
  // The last line (a row is a few hundred bytes, the end line less).
  in.clear();
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff tail = std::min<std::streamoff>(size, 4096);
  std::string text(static_cast<size_t>(tail), '\0');
  in.seekg(size - tail);
  in.read(text.data(), tail);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r'))
    text.pop_back();
  const size_t nl = text.rfind('\n');
  const std::string last = nl == std::string::npos ? text : text.substr(nl + 1);
  if (!in || last.rfind("# end:", 0) != 0)
    return Status::InvalidInput(path + ": truncated: no '# end:' line");
  return Status::Ok();
}

Status ReplayFrontend(const Dataset& dataset, const FrontendOptions& options,
                      const StartPose& start,
                      const std::vector<LoopConstraint>& constraints,
                      const std::string& path, const Frontend::Sink& sink,
                      FrontendSummary* summary) {
  RecordingLines r;
  Status s = OpenRecording(dataset, options, start, constraints, path, &r);
  if (!s.ok()) return s;
  const Frontend frontend(options, start, constraints);
  const std::vector<LoopConstraint>& sorted = frontend.constraints();
  const long& ln = r.ln;
  auto next_line = [&r](std::string* line) { return r.Next(line); };

  // The observations, in the order Frontend::Run passes them through.
  std::vector<StreamKind> kinds;
  for (const StreamInfo& si : dataset.manifest().streams)
    if (IsObservation(si.kind)) kinds.push_back(si.kind);
  std::unique_ptr<DatasetReader> reader;
  if (!kinds.empty() && !(reader = dataset.Read(&s, kinds))) return s;
  // Emits the next n observations; false when the dataset has fewer.
  auto observe = [&](long n) {
    Event e;
    while (n > 0) {
      if (!reader || !reader->Next(&e)) return false;
      if (e.t() < start.t) continue;
      sink(AsFrontendEvent(e));
      --n;
    }
    return true;
  };
  auto too_few = [&](const std::string& field) {
    if (reader && !reader->status().ok()) return reader->status();
    return Status::InvalidInput(Where(path, ln, field) +
                                "more observations than " + dataset.dir() +
                                " has after the start");
  };
  long rows = 0;
  std::string line;
  while (next_line(&line)) {
    if (line.rfind("# end:", 0) != 0) {
      // The observations before the increment, the increment, its constraint.
      OdometryIncrement inc;
      int constraint = -1, observations = 0;
      if (s = ParseRow(path, ln, line, sorted.size(), &inc, &constraint,
                       &observations);
          !s.ok())
        return s;
      const PlanarIncrement& p = inc.increment;
      if (!p.t_from.IsFinite() || !p.t_to.IsFinite() || p.t_to < p.t_from)
        return Status::InvalidInput(Where(path, ln, "t_to") +
                                    "an increment has finite times and ends "
                                    "no earlier than it starts");
      if (!observe(observations)) return too_few("observations");
      ++rows;
      sink(inc);
      if (constraint >= 0) sink(sorted[constraint]);
      continue;
    }
    Trailer t;
    if (s = ParseTrailer(path, ln, line, &t); !s.ok()) return s;
    if (t.increments != rows)
      return Status::InvalidInput(Where(path, ln, "increments") +
                                  std::to_string(t.increments) + ", but " +
                                  std::to_string(rows) + " rows");
    if (!observe(t.trailing_observations))
      return too_few("trailing_observations");
    Event e;
    while (reader && reader->Next(&e))
      if (e.t() >= start.t)
        return Status::InvalidInput(Where(path, ln) + dataset.dir() +
                                    " has more observations than recorded");
    if (reader && !reader->status().ok()) return reader->status();
    if (next_line(&line))
      return Status::InvalidInput(Where(path, ln) + "text after the end line");
    *summary = t.summary;
    summary->increments = t.increments;
    summary->mode = t.mode;
    return Status::Ok();
  }
  return Status::InvalidInput(Where(path, ln + 1) +
                              "truncated: no '# end:' line");
}

}  // namespace auvslam
