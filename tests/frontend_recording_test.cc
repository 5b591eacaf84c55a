// The frontend recording (frontend/frontend_recording.h) that compare makes
// once per dataset and every run replays: the replay streams the events
// Frontend::Run streams, bit for bit; a run replaying it writes the bytes of
// a run that computes its own frontend; a recording of another dataset,
// other options or constraints, or a damaged one, is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "datasets/dataset.h"
#include "frontend/constraints_io.h"
#include "frontend/frontend_recording.h"
#include "tests/cli_runner.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

const std::string kSample =
    std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey";

class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : dir_(fs::temp_directory_path() /
             (name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() { fs::remove_all(dir_); }
  fs::path operator/(const std::string& p) const { return dir_ / p; }

 private:
  fs::path dir_;
};

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
}

// The sample without its DVL and attitude streams: the odometry dead
// reckoner (increments end where odometry records end).
fs::path OdometryOnlySample(const Scratch& scratch) {
  const fs::path dir = scratch / "odometry-sample";
  fs::create_directories(dir);
  for (const auto& f : fs::directory_iterator(kSample))
    fs::copy_file(f.path(), dir / f.path().filename());
  std::string yaml = ReadAll(dir / "dataset.yaml");
  for (const char* s : {"  attitude:\n    file: \"attitude.csv\"\n",
                        "  dvl:\n    file: \"dvl.csv\"\n"}) {
    const size_t at = yaml.find(s);
    EXPECT_NE(at, std::string::npos) << s;
    if (at != std::string::npos) yaml.erase(at, std::string(s).size());
  }
  std::ofstream(dir / "dataset.yaml") << yaml;
  return dir;
}

// Constraints over the sample's 60 s: one starting before the start pose
// (its anchor is before the first event), two ending at the same time, one
// whose anchor is another's end, one at an event-free time.
std::vector<LoopConstraint> SomeConstraints() {
  std::vector<LoopConstraint> cs;
  const double times[][2] = {{-5.0, 10.25}, {3.0, 20.0}, {7.5, 20.0},
                             {20.0, 41.3},  {12.0, 55.55}};
  for (const auto& t : times) {
    LoopConstraint c;
    c.t_from = Time::FromSeconds(t[0]);
    c.t_to = Time::FromSeconds(t[1]);
    c.relative << 1, 2, 0, 0, 0, 0.1;
    c.covariance = 0.01 * Eigen::Matrix<double, 6, 6>::Identity();
    c.score = 0.75;
    cs.push_back(c);
  }
  return cs;
}

struct Stream {
  std::vector<FrontendEvent> events;
  FrontendSummary summary;
};

bool SameIncrement(const OdometryIncrement& a, const OdometryIncrement& b) {
  const PlanarIncrement &p = a.increment, &q = b.increment;
  return p.t_from == q.t_from && p.t_to == q.t_to &&
         p.delta.x() == q.delta.x() && p.delta.y() == q.delta.y() &&
         p.delta.yaw() == q.delta.yaw() && p.dz_m == q.dz_m &&
         p.covariance == q.covariance && a.rpy_rad == b.rpy_rad &&
         a.depth_m == b.depth_m && a.depth_std_m == b.depth_std_m &&
         a.yaw_std_rad == b.yaw_std_rad &&
         a.velocity_body_mps == b.velocity_body_mps && a.anchor == b.anchor;
}

// Event k of both streams: the same kind at the same time; increments and
// constraints equal in every bit.
void ExpectSameStreams(const Stream& computed, const Stream& replayed,
                       const std::string& what) {
  ASSERT_EQ(computed.events.size(), replayed.events.size()) << what;
  long increments = 0, constraints = 0;
  for (size_t k = 0; k < computed.events.size(); ++k) {
    const FrontendEvent &a = computed.events[k], &b = replayed.events[k];
    ASSERT_EQ(a.index(), b.index()) << what << " event " << k;
    ASSERT_EQ(FrontendEventTime(a), FrontendEventTime(b))
        << what << " event " << k;
    if (const auto* i = std::get_if<OdometryIncrement>(&a)) {
      ++increments;
      ASSERT_TRUE(SameIncrement(*i, std::get<OdometryIncrement>(b)))
          << what << " increment at event " << k;
    }
    if (const auto* c = std::get_if<LoopConstraint>(&a)) {
      ++constraints;
      const auto& d = std::get<LoopConstraint>(b);
      ASSERT_TRUE(c->t_from == d.t_from && c->relative == d.relative &&
                  c->covariance == d.covariance)
          << what << " constraint at event " << k;
    }
  }
  EXPECT_GT(increments, 50) << what;
  EXPECT_GT(computed.events.size(), static_cast<size_t>(increments)) << what;
  const FrontendSummary &s = computed.summary, &r = replayed.summary;
  EXPECT_EQ(s.mode, r.mode) << what;
  EXPECT_EQ(s.events_in, r.events_in) << what;
  EXPECT_EQ(s.increments, r.increments) << what;
  EXPECT_EQ(s.increments, increments) << what;
  EXPECT_EQ(s.dvl_updates, r.dvl_updates) << what;
  EXPECT_EQ(s.attitude_updates, r.attitude_updates) << what;
  EXPECT_EQ(s.depth_updates, r.depth_updates) << what;
  EXPECT_EQ(s.odometry_records, r.odometry_records) << what;
  (void)constraints;
}

TEST(FrontendRecording, ReplayStreamsTheEventsOfTheFrontendBitForBit) {
  const Scratch scratch("auvslam_fe_replay");
  const fs::path odometry = OdometryOnlySample(scratch);
  FrontendOptions half_second;
  half_second.keyframe_interval_s = 0.5;
  struct Case {
    std::string dir, mode;
    FrontendOptions options;
    std::vector<LoopConstraint> constraints;
  };
  const std::vector<Case> cases = {
      {kSample, "dvl-ekf", FrontendOptions(), {}},
      {kSample, "dvl-ekf", FrontendOptions(), SomeConstraints()},
      {kSample, "dvl-ekf", half_second, SomeConstraints()},
      {odometry.string(), "odometry", FrontendOptions(), {}},
      {odometry.string(), "odometry", FrontendOptions(), SomeConstraints()}};
  for (size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    const std::string what = k.dir + " case " + std::to_string(c);
    Status s;
    const std::unique_ptr<Dataset> dataset = Dataset::Open(k.dir, &s);
    ASSERT_TRUE(dataset) << s.message();
    StartPose start;
    ASSERT_TRUE(FindStartPose(*dataset, &start).ok());
    Stream computed, replayed;
    Frontend frontend(k.options, start, k.constraints);
    s = frontend.Run(
        *dataset,
        [&](const FrontendEvent& e) { computed.events.push_back(e); },
        &computed.summary);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(computed.summary.mode, k.mode);
    const std::string path = (scratch / ("rec" + std::to_string(c))).string();
    s = RecordFrontend(*dataset, k.options, start, k.constraints, path);
    ASSERT_TRUE(s.ok()) << s.message();
    s = ReplayFrontend(
        *dataset, k.options, start, k.constraints, path,
        [&](const FrontendEvent& e) { replayed.events.push_back(e); },
        &replayed.summary);
    ASSERT_TRUE(s.ok()) << s.message();
    ExpectSameStreams(computed, replayed, what);
    long constraints = 0;
    for (const FrontendEvent& e : replayed.events)
      constraints += std::holds_alternative<LoopConstraint>(e);
    // All five end after the start (one starts before it): all streamed.
    EXPECT_EQ(constraints, k.constraints.empty() ? 0 : 5) << what;
  }
}

// `run --frontend REC` (one and two threads) against `run`: every file of
// the run directory the same bytes (metrics.json less its wall times and memory, keys *_s and
// *_mb), for backends
// that use increments, fixes, pings, scans and constraints.
TEST(FrontendRecording, RunReplayingARecordingWritesTheSameOutputs) {
  const Scratch scratch("auvslam_fe_run");
  Status s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(kSample, &s);
  ASSERT_TRUE(dataset) << s.message();
  StartPose start;
  ASSERT_TRUE(FindStartPose(*dataset, &start).ok());
  const std::string constraints = (scratch / "lc.csv").string();
  std::ofstream(constraints) << ConstraintsToCsv(SomeConstraints());
  std::vector<LoopConstraint> read;
  ASSERT_TRUE(ReadConstraints(constraints, &read).ok());
  const std::string rec = (scratch / "frontend.csv").string();
  ASSERT_TRUE(RecordFrontend(*dataset, FrontendOptions(), start, read, rec).ok());
  const std::string config = (scratch / "run.yaml").string();
  std::ofstream(config) << "backends: {rbpf-grid: {particles: 20}, rbpf-occ: "
                           "{particles: 10}}\n";
  auto outputs = [](const fs::path& dir) {
    std::map<std::string, std::string> files;
    for (const auto& f : fs::recursive_directory_iterator(dir)) {
      if (!f.is_regular_file()) continue;
      std::string text = ReadAll(f.path());
      if (f.path().filename() == "metrics.json")
        text = MetricsWithoutTimesAndMemory(text);
      files[fs::relative(f.path(), dir).string()] = text;
    }
    return files;
  };
  for (const std::string b :
       {"dr", "fused-dr", "posegraph", "ekf", "ekf-delayed", "ekf-landmarks",
        "rbpf-grid", "rbpf-occ"}) {
    const std::string common = "run --dataset " + kSample + " --backend " + b +
                               " --config " + config + " --constraints " +
                               constraints + " --quiet --out ";
    const fs::path own = scratch / (b + "-own"), replay = scratch / (b + "-rec");
    const CliRun a = RunAuvslam(common + own.string());
    ASSERT_EQ(a.code, 0) << b << ": " << a.out;
    const CliRun r =
        RunAuvslam(common + replay.string() + " --frontend " + rec);
    ASSERT_EQ(r.code, 0) << b << ": " << r.out;
    // The determinism contract holds for a replay: two threads, same bytes.
    const fs::path two = scratch / (b + "-rec2");
    const CliRun r2 = RunAuvslam(common + two.string() + " --frontend " + rec +
                                 " --threads 2");
    ASSERT_EQ(r2.code, 0) << b << ": " << r2.out;
    const auto files = outputs(own);
    EXPECT_TRUE(files.count("trajectory.tum")) << b;
    for (const fs::path& dir : {replay, two}) {
      const auto replayed = outputs(dir);
      ASSERT_EQ(files.size(), replayed.size()) << b;
      for (const auto& [name, text] : files) {
        const auto it = replayed.find(name);
        ASSERT_NE(it, replayed.end()) << b << ": " << name;
        EXPECT_TRUE(it->second == text)
            << b << ": " << dir.filename() << "/" << name << " differs";
      }
    }
  }
}

// A recording that does not belong to the run, or is damaged, is refused
// with exit 2 naming the file, line and field, and no run directory.
TEST(FrontendRecording, MismatchedOrDamagedRecordingIsRefused) {
  const Scratch scratch("auvslam_fe_refuse");
  const fs::path odometry = OdometryOnlySample(scratch);
  Status s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(kSample, &s);
  ASSERT_TRUE(dataset) << s.message();
  StartPose start;
  ASSERT_TRUE(FindStartPose(*dataset, &start).ok());
  const std::string rec = (scratch / "frontend.csv").string();
  ASSERT_TRUE(RecordFrontend(*dataset, FrontendOptions(), start, {}, rec).ok());
  const std::string text = ReadAll(rec);
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_GT(lines.size(), 60u);
  auto variant = [&](const std::string& name,
                     const std::vector<std::string>& v) {
    std::string t;
    for (const std::string& l : v) t += l + "\n";
    const std::string p = (scratch / name).string();
    std::ofstream(p) << t;
    return p;
  };
  // Row 10 (line 15) with field k replaced.
  auto row_with = [&](size_t field, const std::string& value) {
    std::vector<std::string> v = lines;
    std::vector<std::string> f;
    std::stringstream in(v[14]);
    for (std::string x; std::getline(in, x, ',');) f.push_back(x);
    f[field] = value;
    v[14].clear();
    for (size_t i = 0; i < f.size(); ++i) v[14] += (i ? "," : "") + f[i];
    return v;
  };
  std::vector<std::string> truncated(lines.begin(), lines.end() - 1);
  std::vector<std::string> one_more = row_with(33, "");
  {
    std::stringstream in(lines[14]);
    std::string x;
    for (int i = 0; i < 34; ++i) std::getline(in, x, ',');
    one_more = row_with(33, std::to_string(std::stol(x) + 1));
  }
  const std::string cfg = (scratch / "keyframes.yaml").string();
  std::ofstream(cfg) << "frontend: {keyframe_interval_s: 2}\n";
  const std::string lc = (scratch / "lc.csv").string();
  std::ofstream(lc) << ConstraintsToCsv(SomeConstraints());

  struct Refusal {
    std::string dataset, recording, extra, where;
  };
  const std::vector<Refusal> refusals = {
      {odometry.string(), rec, "", rec + ":3: field 'dataset'"},
      {kSample, rec, " --config " + cfg, rec + ":4: field 'frontend'"},
      {kSample, rec, " --constraints " + lc, rec + ":4: field 'frontend'"},
      {kSample, variant("format", [&] {
         auto v = lines;
         v[1] = "# format: 0";
         return v;
       }()),
       "", ":2: field 'format'"},
      {kSample, variant("truncated", truncated), "", "truncated"},
      {kSample, variant("number", row_with(5, "0.1x")), "",
       ":15: field 'dz': not a number"},
      {kSample, variant("anchor", row_with(31, "2")), "",
       ":15: field 'anchor'"},
      {kSample, variant("constraint", row_with(32, "0")), "",
       ":15: field 'constraint'"},
      {kSample, variant("fields", row_with(20, "1,2")), "",
       ":15: more than 34 fields"},
      {kSample, variant("backwards", row_with(1, "-1")), "",
       ":15: field 't_to': an increment has finite times"},
      {kSample, variant("nan", row_with(0, "nan")), "",
       ":15: field 't_to': an increment has finite times"},
      {kSample, variant("observations", one_more), "",
       "more observations than"},
      {kSample, (scratch / "missing.csv").string(), "", "cannot open"},
  };
  for (const Refusal& r : refusals) {
    const fs::path out = scratch / "out";
    const CliRun run = RunAuvslam("run --dataset " + r.dataset +
                                  " --backend dr --quiet --frontend " +
                                  r.recording + r.extra + " --out " +
                                  out.string());
    EXPECT_EQ(run.code, 2) << r.where << ": " << run.out;
    EXPECT_NE(run.out.find(r.where), std::string::npos)
        << r.where << ": " << run.out;
    EXPECT_FALSE(fs::exists(out)) << r.where;
    EXPECT_FALSE(fs::exists(out.string() + ".partial")) << r.where;
  }
}

// CheckFrontendRecording (what sweep asks before trusting a recording):
// Ok for the recording of this dataset, options, start and constraints;
// the header's refusal for another dataset, other options or constraints;
// a file without its end line (cut short) or none at all refused too.
TEST(FrontendRecording, CheckAcceptsOnlyAWholeCurrentRecording) {
  const Scratch scratch("auvslam_fe_check");
  Status s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(kSample, &s);
  ASSERT_TRUE(dataset) << s.message();
  const std::unique_ptr<Dataset> odometry =
      Dataset::Open(OdometryOnlySample(scratch).string(), &s);
  ASSERT_TRUE(odometry) << s.message();
  StartPose start;
  ASSERT_TRUE(FindStartPose(*dataset, &start).ok());
  const std::string rec = (scratch / "frontend.csv").string();
  ASSERT_TRUE(RecordFrontend(*dataset, FrontendOptions(), start, {}, rec).ok());
  EXPECT_TRUE(
      CheckFrontendRecording(*dataset, FrontendOptions(), start, {}, rec).ok());
  FrontendOptions other;
  other.keyframe_interval_s = 2;
  auto refusal = [&](const Dataset& d, const FrontendOptions& o,
                     const std::vector<LoopConstraint>& c,
                     const std::string& path) {
    const Status st = CheckFrontendRecording(d, o, start, c, path);
    EXPECT_EQ(st.code(), Status::Code::kInvalidInput) << path;
    return st.message();
  };
  EXPECT_NE(refusal(*odometry, FrontendOptions(), {}, rec)
                .find(rec + ":3: field 'dataset'"),
            std::string::npos);
  EXPECT_NE(refusal(*dataset, other, {}, rec).find(rec + ":4: field 'frontend'"),
            std::string::npos);
  EXPECT_NE(refusal(*dataset, FrontendOptions(), SomeConstraints(), rec)
                .find(rec + ":4: field 'frontend'"),
            std::string::npos);
  // Cut short: every row but without the end line, or half of the file.
  const std::string text = ReadAll(rec);
  const std::string no_end = text.substr(0, text.rfind("# end:"));
  const std::string cut = (scratch / "cut.csv").string();
  for (const std::string& t : {no_end, text.substr(0, text.size() / 2)}) {
    std::ofstream(cut, std::ios::binary) << t;
    EXPECT_NE(refusal(*dataset, FrontendOptions(), {}, cut).find("truncated"),
              std::string::npos);
  }
  EXPECT_NE(refusal(*dataset, FrontendOptions(), {},
                    (scratch / "missing.csv").string())
                .find("cannot open"),
            std::string::npos);
}

}  // namespace
}  // namespace auvslam
