// Dataset format v1: write -> read round trips, merged ordering, atomic
// writing, and reader strictness on generated defects.
#include "datasets/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "datasets/number_format.h"
#include "datasets/random.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("auvslam_test_" + name + "_" +
                                                  std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

Manifest AllStreamsManifest() {
  Manifest m;
  m.name = "roundtrip";
  m.description = "every stream, random content";
  for (int k = 0; k < kNumStreamKinds; ++k) {
    StreamInfo info;
    info.kind = static_cast<StreamKind>(k);
    info.file = std::string(StreamName(info.kind)) + StreamExtension(info.kind);
    info.mount.lever_arm_m = Eigen::Vector3d(0.1 * k, -0.2, 0.3);
    info.mount.rpy_rad = Eigen::Vector3d(0, 0.01 * k, M_PI);
    m.streams.push_back(info);
  }
  m.beacons = {{3, Eigen::Vector3d(1.25, -7, 30.5)},
               {9, Eigen::Vector3d(0.1, 0.2, 0.3)}};
  m.metadata["source"] = "unit test: \"quoted\"";
  return m;
}

// Random records of every kind with awkward numbers (many digits, tiny and
// large magnitudes), as an event list in time order.
std::vector<Event> RandomEvents(uint64_t seed, int n) {
  Rng rng(seed);
  std::vector<Event> events;
  double t =
      1.0e9 + rng.Uniform();  // Unix-epoch-like times keep full precision
  auto g = [&](double s) { return rng.Gaussian(0, s); };
  for (int i = 0; i < n; ++i) {
    t += 0.001 + rng.Uniform() * 0.05;
    const Time tt = Time::FromSeconds(t);
    const StreamKind kind =
        static_cast<StreamKind>(rng.UniformInt(kNumStreamKinds));
    Event e;
    e.stream = kind;
    switch (kind) {
      case StreamKind::kGroundTruth: {
        GroundTruthPose p;
        p.t = tt;
        p.position_m = Eigen::Vector3d(g(100), g(100), g(1e-7));
        p.orientation = Eigen::Quaterniond(g(1), g(1), g(1), g(1)).normalized();
        e.record = p;
        break;
      }
      case StreamKind::kAttitude: {
        AttitudeRecord a;
        a.t = tt;
        a.roll_rad = g(0.1);
        a.pitch_rad = g(0.1);
        a.yaw_rad = g(3);
        a.rate_body_radps = Eigen::Vector3d(g(1), g(1), g(1));
        a.std_rad = Eigen::Vector3d(0.001, 1e-5, 0.5);
        a.rate_std_radps = rng.Uniform() < 0.5 ? 0.0 : 0.002;
        e.record = a;
        break;
      }
      case StreamKind::kDepth:
        e.record = DepthRecord{tt, 50 + g(10), 0.05};
        break;
      case StreamKind::kDvl: {
        DvlRecord d;
        d.t = tt;
        d.velocity_body_mps = Eigen::Vector3d(g(1), g(1), g(1));
        d.velocity_std_mps = Eigen::Vector3d(0.003, 0.003, 0.004);
        d.valid = rng.Uniform() > 0.2;
        e.record = d;
        break;
      }
      case StreamKind::kOdometry2d: {
        Odometry2dRecord o;
        o.t = tt;
        o.delta = Eigen::Vector3d(g(1), g(1), g(0.1));
        Eigen::Matrix3d A = Eigen::Matrix3d::Random();
        o.covariance = A * A.transpose() + Eigen::Matrix3d::Identity() * 1e-6;
        // Exactly symmetric (the format stores the upper triangle).
        o.covariance = o.covariance.triangularView<Eigen::Upper>()
                           .toDenseMatrix()
                           .selfadjointView<Eigen::Upper>();
        e.record = o;
        break;
      }
      case StreamKind::kGps:
      case StreamKind::kUsbl: {
        PositionFixRecord f;
        f.t = tt;
        f.source = kind == StreamKind::kGps ? PositionFixRecord::Source::kGps
                                            : PositionFixRecord::Source::kUsbl;
        f.position_m = Eigen::Vector3d(g(1000), g(1000), g(10));
        Eigen::Matrix3d A = Eigen::Matrix3d::Random();
        f.covariance_m2 = A * A.transpose();
        f.covariance_m2 = f.covariance_m2.triangularView<Eigen::Upper>()
                              .toDenseMatrix()
                              .selfadjointView<Eigen::Upper>();
        e.record = f;
        break;
      }
      case StreamKind::kLbl:
        e.record =
            LblRangeRecord{tt, rng.Uniform() < 0.5 ? 3 : 9, 100 + g(10), 0.75};
        break;
      case StreamKind::kLandmarks: {
        LandmarkObservation l;
        l.t = tt;
        l.landmark_id = static_cast<int64_t>(rng.UniformInt(100)) - 1;
        l.position_body_m = Eigen::Vector2d(g(10), g(10));
        l.covariance_m2 << 0.5, 0.1, 0.1, 0.3;
        e.record = l;
        break;
      }
      case StreamKind::kMultibeam: {
        MultibeamPing p;
        p.t = tt;
        p.beams.resize(rng.UniformInt(130));
        for (auto& b : p.beams)
          b = {static_cast<float>(20 + std::abs(g(2) * g(2))),
               static_cast<float>(g(1)), static_cast<float>(g(0.01)),
               static_cast<float>(rng.Uniform())};
        e.record = p;
        break;
      }
      case StreamKind::kFls: {
        FlsScan s;
        s.t = tt;
        s.range_min_m = 0.5f;
        s.range_max_m = 40.0f;
        const int n = static_cast<int>(rng.UniformInt(20));
        s.n_bins = static_cast<int>(rng.UniformInt(8));
        for (int b = 0; b < n; ++b) {
          s.bearing_rad.push_back(static_cast<float>(g(1)));
          s.first_return_m.push_back(static_cast<float>(rng.Uniform(0, 40)));
        }
        for (int c = 0; c < n * s.n_bins; ++c)
          s.intensity.push_back(static_cast<uint8_t>(rng.UniformInt(256)));
        e.record = s;
        break;
      }
      case StreamKind::kScan2d: {
        RangeScan2d s;
        s.t = tt;
        s.angle_min_rad = static_cast<float>(-M_PI / 2);
        s.angle_increment_rad = static_cast<float>(M_PI / 180);
        s.range_max_m = 80.0f;
        s.ranges_m.resize(181);
        for (float& r : s.ranges_m) r = static_cast<float>(rng.Uniform(0, 80));
        e.record = s;
        break;
      }
      case StreamKind::kIceTruth: {
        IceTruthRecord r;
        r.t = tt;
        r.auv_position_ice_m = Eigen::Vector3d(g(100), g(100), 50 + g(1));
        r.auv_yaw_ice_rad = g(2);
        r.ice_pose = Eigen::Vector3d(g(1000), g(1000), g(3));
        r.ice_velocity = Eigen::Vector3d(g(0.1), g(0.1), g(0.001));
        e.record = r;
        break;
      }
    }
    events.push_back(std::move(e));
  }
  return events;
}

// Exact equality of records (bits, not tolerance).
bool Same(const Record& a, const Record& b) {
  if (a.index() != b.index()) return false;
  return std::visit(
      [&](const auto& ra) -> bool {
        using T = std::decay_t<decltype(ra)>;
        const T& rb = std::get<T>(b);
        if (ra.t != rb.t) return false;
        if constexpr (std::is_same_v<T, GroundTruthPose>) {
          return ra.position_m == rb.position_m &&
                 ra.orientation.coeffs() == rb.orientation.coeffs();
        } else if constexpr (std::is_same_v<T, AttitudeRecord>) {
          return ra.roll_rad == rb.roll_rad && ra.pitch_rad == rb.pitch_rad &&
                 ra.yaw_rad == rb.yaw_rad &&
                 ra.rate_body_radps == rb.rate_body_radps &&
                 ra.std_rad == rb.std_rad &&
                 ra.rate_std_radps == rb.rate_std_radps;
        } else if constexpr (std::is_same_v<T, DepthRecord>) {
          return ra.depth_m == rb.depth_m && ra.std_m == rb.std_m;
        } else if constexpr (std::is_same_v<T, DvlRecord>) {
          return ra.velocity_body_mps == rb.velocity_body_mps &&
                 ra.velocity_std_mps == rb.velocity_std_mps &&
                 ra.valid == rb.valid;
        } else if constexpr (std::is_same_v<T, Odometry2dRecord>) {
          return ra.delta == rb.delta && ra.covariance == rb.covariance;
        } else if constexpr (std::is_same_v<T, PositionFixRecord>) {
          return ra.source == rb.source && ra.position_m == rb.position_m &&
                 ra.covariance_m2 == rb.covariance_m2;
        } else if constexpr (std::is_same_v<T, LblRangeRecord>) {
          return ra.beacon_id == rb.beacon_id && ra.range_m == rb.range_m &&
                 ra.std_m == rb.std_m;
        } else if constexpr (std::is_same_v<T, LandmarkObservation>) {
          return ra.landmark_id == rb.landmark_id &&
                 ra.position_body_m == rb.position_body_m &&
                 ra.covariance_m2 == rb.covariance_m2;
        } else if constexpr (std::is_same_v<T, MultibeamPing>) {
          if (ra.beams.size() != rb.beams.size()) return false;
          for (size_t i = 0; i < ra.beams.size(); ++i) {
            const auto &x = ra.beams[i], &y = rb.beams[i];
            if (x.range_m != y.range_m || x.across_rad != y.across_rad ||
                x.along_rad != y.along_rad || x.quality != y.quality)
              return false;
          }
          return true;
        } else if constexpr (std::is_same_v<T, FlsScan>) {
          return ra.range_min_m == rb.range_min_m &&
                 ra.range_max_m == rb.range_max_m &&
                 ra.bearing_rad == rb.bearing_rad &&
                 ra.first_return_m == rb.first_return_m &&
                 ra.n_bins == rb.n_bins && ra.intensity == rb.intensity;
        } else if constexpr (std::is_same_v<T, IceTruthRecord>) {
          return ra.auv_position_ice_m == rb.auv_position_ice_m &&
                 ra.auv_yaw_ice_rad == rb.auv_yaw_ice_rad &&
                 ra.ice_pose == rb.ice_pose &&
                 ra.ice_velocity == rb.ice_velocity;
        } else {
          return ra.angle_min_rad == rb.angle_min_rad &&
                 ra.angle_increment_rad == rb.angle_increment_rad &&
                 ra.range_max_m == rb.range_max_m && ra.ranges_m == rb.ranges_m;
        }
      },
      a);
}

Status WriteEvents(const std::string& dir, const Manifest& m,
                   const std::vector<Event>& events) {
  Status s;
  auto w = DatasetWriter::Create(dir, m, &s);
  if (!w) return s;
  for (const Event& e : events) {
    s = w->Write(e.stream, e.record);
    if (!s.ok()) return s;
  }
  return w->Finish();
}

// The handle reads the manifest once (Open) and the ground truth once (first
// GroundTruth call): neither file is needed afterwards.
TEST(Dataset, HandleReadsManifestAndGroundTruthOnce) {
  const std::string dir = TempDir("handle");
  const Manifest m = AllStreamsManifest();
  const std::vector<Event> events = RandomEvents(7, 400);
  ASSERT_TRUE(WriteEvents(dir, m, events).ok());
  std::vector<GroundTruthPose> written;
  for (const Event& e : events)
    if (e.stream == StreamKind::kGroundTruth)
      written.push_back(std::get<GroundTruthPose>(e.record));
  ASSERT_GT(written.size(), 5u);

  Status s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(dir, &s);
  ASSERT_TRUE(dataset) << s.message();
  EXPECT_EQ(dataset->dir(), dir);
  EXPECT_EQ(dataset->manifest().name, m.name);
  fs::remove(fs::path(dir) / "dataset.yaml");
  EXPECT_FALSE(DatasetReader::Open(dir, &s));  // a reader by path needs it
  auto reader = dataset->Read(&s);
  ASSERT_TRUE(reader) << s.message();
  Event e;
  size_t n = 0;
  while (reader->Next(&e)) ++n;
  EXPECT_TRUE(reader->status().ok()) << reader->status().message();
  EXPECT_EQ(n, events.size());

  const std::vector<GroundTruthPose>& truth = dataset->GroundTruth(&s);
  ASSERT_TRUE(s.ok()) << s.message();
  fs::remove(fs::path(dir) / "groundtruth.tum");
  const std::vector<GroundTruthPose>& again = dataset->GroundTruth(&s);
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(&again, &truth);
  ASSERT_EQ(truth.size(), written.size());
  for (size_t i = 0; i < truth.size(); ++i)
    EXPECT_TRUE(Same(Record(truth[i]), Record(written[i]))) << i;
  EXPECT_FALSE(dataset->Read(&s, {StreamKind::kGroundTruth}));
  fs::remove_all(dir);
}

// A dataset without ground truth has none, and a bad ground-truth file is
// reported (file:line) on every call.
TEST(Dataset, HandleGroundTruthAbsentOrBad) {
  const std::string dir = TempDir("handle_bad");
  Manifest m = AllStreamsManifest();
  const std::vector<Event> events = RandomEvents(8, 200);
  ASSERT_TRUE(WriteEvents(dir, m, events).ok());
  std::ofstream(fs::path(dir) / "groundtruth.tum", std::ios::app) << "1 2 3\n";
  Status s;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(dir, &s);
  ASSERT_TRUE(dataset) << s.message();
  for (int call = 0; call < 2; ++call) {
    EXPECT_TRUE(dataset->GroundTruth(&s).empty());
    EXPECT_NE(s.message().find("groundtruth.tum:"), std::string::npos)
        << s.message();
  }
  fs::remove_all(dir);

  m.streams.erase(m.streams.begin() +
                  static_cast<int>(StreamKind::kGroundTruth));
  std::vector<Event> no_truth;
  for (const Event& e : events)
    if (e.stream != StreamKind::kGroundTruth) no_truth.push_back(e);
  ASSERT_TRUE(WriteEvents(dir, m, no_truth).ok());
  const std::unique_ptr<Dataset> plain = Dataset::Open(dir, &s);
  ASSERT_TRUE(plain) << s.message();
  EXPECT_TRUE(plain->GroundTruth(&s).empty());
  EXPECT_TRUE(s.ok()) << s.message();
  fs::remove_all(dir);
}

TEST(Dataset, RoundTripIsExact) {
  const std::string dir = TempDir("roundtrip");
  const Manifest m = AllStreamsManifest();
  const std::vector<Event> events = RandomEvents(42, 3000);
  ASSERT_TRUE(WriteEvents(dir, m, events).ok());

  // Manifest.
  Manifest back;
  ASSERT_TRUE(ReadManifest(dir, &back).ok());
  EXPECT_EQ(back.name, m.name);
  EXPECT_EQ(back.description, m.description);
  EXPECT_EQ(back.metadata, m.metadata);
  ASSERT_EQ(back.streams.size(), m.streams.size());
  for (size_t i = 0; i < m.streams.size(); ++i) {
    EXPECT_EQ(back.streams[i].kind, m.streams[i].kind);
    EXPECT_EQ(back.streams[i].file, m.streams[i].file);
    EXPECT_EQ(back.streams[i].mount.lever_arm_m,
              m.streams[i].mount.lever_arm_m);
    EXPECT_EQ(back.streams[i].mount.rpy_rad, m.streams[i].mount.rpy_rad);
  }
  ASSERT_EQ(back.beacons.size(), 2u);
  EXPECT_EQ(back.beacons[0].position_m, m.beacons[0].position_m);

  // Merged stream: the same events in the same order (times are distinct).
  Status s;
  auto reader = DatasetReader::Open(dir, &s);
  ASSERT_TRUE(reader) << s.message();
  Event e;
  size_t i = 0;
  while (reader->Next(&e)) {
    ASSERT_LT(i, events.size());
    EXPECT_EQ(e.stream, events[i].stream) << "event " << i;
    EXPECT_TRUE(Same(e.record, events[i].record))
        << "event " << i << " stream " << StreamName(e.stream);
    ++i;
  }
  EXPECT_TRUE(reader->status().ok()) << reader->status().message();
  EXPECT_EQ(i, events.size());

  // Validation accepts it and counts every record.
  std::vector<StreamSummary> sums;
  ASSERT_TRUE(ValidateDataset(dir, &sums).ok());
  long total = 0;
  for (const auto& sum : sums) total += sum.records;
  EXPECT_EQ(total, static_cast<long>(events.size()));
  fs::remove_all(dir);
}

TEST(Dataset, MergedStreamIsTimeOrderedWithStableTies) {
  const std::string dir = TempDir("ties");
  Manifest m;
  m.name = "ties";
  for (StreamKind k :
       {StreamKind::kLbl, StreamKind::kDvl, StreamKind::kDepth}) {
    m.streams.push_back({k, std::string(StreamName(k)) + ".csv", {}, 0});
  }
  m.beacons = {{1, Eigen::Vector3d::Zero()}, {2, Eigen::Vector3d::Ones()}};
  std::vector<Event> ev;
  for (int k = 0; k < 50; ++k) {
    const Time t = Time::FromSeconds(k * 0.5);
    ev.push_back({StreamKind::kLbl, LblRangeRecord{t, 1, 10.0 + k, 0.1}});
    ev.push_back(
        {StreamKind::kLbl, LblRangeRecord{t, 2, 20.0 + k, 0.1}});  // same time
    DvlRecord d;
    d.t = t;
    ev.push_back({StreamKind::kDvl, d});
    ev.push_back({StreamKind::kDepth,
                  DepthRecord{t + Duration::Seconds(0.25), 5.0, 0.1}});
  }
  ASSERT_TRUE(WriteEvents(dir, m, ev).ok());
  Status s;
  auto reader = DatasetReader::Open(dir, &s);
  ASSERT_TRUE(reader) << s.message();
  Event e;
  Time last;
  int prev_kind = -1, n = 0, lbl_seen = 0;
  while (reader->Next(&e)) {
    if (n > 0) {
      ASSERT_GE(e.t(), last);
      if (e.t() == last) {
        EXPECT_GE(static_cast<int>(e.stream),
                  prev_kind);  // ties by stream kind
      }
    }
    if (e.stream == StreamKind::kLbl) {
      // Within a stream the file order is kept: beacon 1 then 2.
      EXPECT_EQ(std::get<LblRangeRecord>(e.record).beacon_id,
                1 + (lbl_seen++ % 2));
    }
    last = e.t();
    prev_kind = static_cast<int>(e.stream);
    ++n;
  }
  EXPECT_EQ(n, 200);
  // Restricting to one stream reads only it.
  auto only = DatasetReader::Open(dir, &s, {StreamKind::kDepth});
  ASSERT_TRUE(only);
  n = 0;
  while (only->Next(&e)) {
    EXPECT_EQ(e.stream, StreamKind::kDepth);
    ++n;
  }
  EXPECT_EQ(n, 50);
  fs::remove_all(dir);
}

TEST(DatasetWriter, NothingIsLeftWithoutFinish) {
  const std::string dir = TempDir("unfinished");
  {
    Status s;
    auto w = DatasetWriter::Create(dir, AllStreamsManifest(), &s);
    ASSERT_TRUE(w);
    ASSERT_TRUE(w->Write(DepthRecord{Time::FromSeconds(1), 3, 0.1}).ok());
  }
  EXPECT_FALSE(fs::exists(dir));
  // And no staging directory is left beside it.
  for (const auto& entry :
       fs::directory_iterator(fs::path(dir).parent_path())) {
    EXPECT_EQ(entry.path().filename().string().find(".auvslam_test_unfinished"),
              std::string::npos);
  }
}

TEST(DatasetWriter, RejectsOutOfOrderTimeAndWrongStream) {
  const std::string dir = TempDir("order");
  Manifest m;
  m.name = "order";
  m.streams.push_back({StreamKind::kDepth, "depth.csv", {}, 0});
  Status s;
  auto w = DatasetWriter::Create(dir, m, &s);
  ASSERT_TRUE(w);
  EXPECT_TRUE(w->Write(DepthRecord{Time::FromSeconds(2), 3, 0.1}).ok());
  EXPECT_FALSE(
      w->Write(DepthRecord{Time::FromSeconds(2), 3, 0.1}).ok());  // equal
  EXPECT_FALSE(
      w->Write(DepthRecord{Time::FromSeconds(1), 3, 0.1}).ok());  // earlier
  DvlRecord d;
  EXPECT_FALSE(w->Write(d).ok());  // not in the manifest
}

TEST(DatasetWriter, RefusesToReplaceANonDataset) {
  const std::string dir = TempDir("precious");
  fs::create_directories(dir);
  std::ofstream(dir + "/thesis.tex") << "do not delete";
  Manifest m;
  m.name = "x";
  Status s;
  EXPECT_FALSE(DatasetWriter::Create(dir, m, &s));
  EXPECT_EQ(s.ExitCode(), 2);
  EXPECT_TRUE(fs::exists(dir + "/thesis.tex"));
  fs::remove_all(dir);
}

TEST(DatasetWriter, ReplacesAnExistingDataset) {
  const std::string dir = TempDir("replace");
  Manifest m;
  m.name = "first";
  m.streams.push_back({StreamKind::kDepth, "depth.csv", {}, 0});
  ASSERT_TRUE(WriteEvents(dir, m,
                          {{StreamKind::kDepth,
                            DepthRecord{Time::FromSeconds(1), 3, 0.1}}})
                  .ok());
  m.name = "second";
  ASSERT_TRUE(WriteEvents(dir, m, {}).ok());
  Manifest back;
  ASSERT_TRUE(ReadManifest(dir, &back).ok());
  EXPECT_EQ(back.name, "second");
  std::vector<StreamSummary> sums;
  ASSERT_TRUE(ValidateDataset(dir, &sums).ok());
  EXPECT_EQ(sums[0].records, 0);
  fs::remove_all(dir);
}

TEST(StreamReader, TruncatedBinaryRecordNamesTheRecord) {
  const std::string dir = TempDir("trunc");
  Manifest m;
  m.name = "trunc";
  m.streams.push_back({StreamKind::kMultibeam, "multibeam.bin", {}, 0});
  std::vector<Event> ev;
  for (int k = 0; k < 4; ++k) {
    MultibeamPing p;
    p.t = Time::FromSeconds(k);
    p.beams.resize(10, MultibeamBeam{20, 0, 0, 1});
    ev.push_back({StreamKind::kMultibeam, p});
  }
  ASSERT_TRUE(WriteEvents(dir, m, ev).ok());
  const std::string f = dir + "/multibeam.bin";
  fs::resize_file(f, fs::file_size(f) - 5);  // cut into record 4
  std::vector<StreamSummary> sums;
  const Status s = ValidateDataset(dir, &sums);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find("multibeam.bin: record 4: field 'beams': truncated"),
      std::string::npos)
      << s.message();
  fs::remove_all(dir);
}

// Readers turn ids and counts into ints only through DoubleToInt: anything
// an int does not hold (a cast would be undefined) is refused.
TEST(NumberFormat, DoubleToIntTakesOnlyIntegersAnIntHolds) {
  int v = 7;
  EXPECT_TRUE(DoubleToInt(-2147483648.0, &v));
  EXPECT_EQ(v, -2147483647 - 1);
  EXPECT_TRUE(DoubleToInt(2147483647.0, &v));
  EXPECT_EQ(v, 2147483647);
  EXPECT_TRUE(DoubleToInt(-0.0, &v));
  EXPECT_EQ(v, 0);
  v = 7;
  for (double bad : {2147483648.0, -2147483649.0, 9.7e17, 5.6e30, 0.5, -1.25,
                     std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    EXPECT_FALSE(DoubleToInt(bad, &v)) << bad;
    EXPECT_EQ(v, 7) << "left unchanged";
  }
}

}  // namespace
}  // namespace auvslam
