// Importers on excerpts of the real files (tests/data/import/): counts,
// values, conventions, and rejection of malformed lines with file:line.
#include "datasets/importers/importers.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "datasets/dataset.h"
#include "datasets/importers/utm.h"
#include "datasets/se2.h"
#include "datasets/testing/temp_paths.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

std::string Data(const std::string& rel) {
  return std::string(AUVSLAM_SOURCE_DIR) + "/tests/data/import/" + rel;
}
std::string Tmp(const std::string& name) {
  static TempPaths temps;  // removed at exit
  return temps.Make("auvslam_imp", name);
}
std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
// Copy of `src` with line `n` (1-based) replaced.
std::string WithLine(const std::string& src, int n, const std::string& text,
                     const std::string& dst) {
  std::ifstream in(src);
  std::ofstream out(dst);
  std::string line;
  int k = 0;
  while (std::getline(in, line)) out << (++k == n ? text : line) << "\n";
  return dst;
}
Status DoImport(const std::string& format, const std::string& in,
                const std::string& out, ImportSummary* sum,
                const std::string& reference = "", int64_t noise = -1) {
  ImportRequest r;
  r.format = format;
  r.in_path = in;
  r.out_dir = out;
  r.reference = reference;
  r.odometry_noise_seed = noise;
  return Import(r, sum);
}
template <typename T>
std::vector<T> All(const std::string& dir, StreamKind k) {
  Status s;
  auto r = DatasetReader::Open(dir, &s, {k});
  std::vector<T> v;
  Event e;
  while (r && r->Next(&e)) v.push_back(std::get<T>(e.record));
  return v;
}

// Grid coordinates through GeographicLib: the worked example of its UTMUPS
// documentation (33.3 N 44.4 E: zone 38N, 444140.54 E, 3684706.36 N; the
// Krueger series to n^3 agrees to 0.1 mm), a southern point, the standard
// zone's exceptions (Norway's 32V, UPS beyond 84 N), a frame across the
// equator (one false northing: 0.002 deg of latitude is 221 m), and points
// that no grid can take.
TEST(Utm, GridCoordinatesZonesAndTheLocalFrame) {
  double e, n;
  ASSERT_TRUE(LatLonToUtm(33.3, 44.4, 38, true, &e, &n));
  EXPECT_NEAR(e, 444140.5449, 1e-3);
  EXPECT_NEAR(n, 3684706.3555, 1e-3);
  ASSERT_TRUE(LatLonToUtm(-33.9, 18.4, 34, false, &e, &n));
  EXPECT_NEAR(e, 259583.2217, 1e-3);
  EXPECT_NEAR(n, 6245888.0455, 1e-3);
  EXPECT_EQ(UtmZone(33.3, 44.4), 38);
  EXPECT_EQ(UtmZone(60, 2), 31);
  EXPECT_EQ(UtmZone(60, 4), 32);
  EXPECT_EQ(UtmZone(85, 10), 0);
  UtmLocalFrame f;
  ASSERT_TRUE(UtmLocalFrame::At(0.001, 9.0, &f));
  EXPECT_EQ(f.zone, 32);
  EXPECT_TRUE(f.north);
  const Eigen::Vector2d south = f.ToLocal(-0.001, 9.0);
  EXPECT_NEAR(south.x(), -221.1, 0.2);
  EXPECT_NEAR(south.y(), 0, 1e-6);
  EXPECT_FALSE(LatLonToUtm(95, 0, 31, true, &e, &n));
  EXPECT_TRUE(std::isnan(e));
  EXPECT_FALSE(f.ToLocal(0.0, -171.0).allFinite());
  EXPECT_FALSE(UtmLocalFrame::At(std::nan(""), 0, &f));
}

TEST(ImportGoats, ExcerptOfTheRealFile) {
  const std::string out = Tmp("goats");
  ImportSummary sum;
  ASSERT_TRUE(
      DoImport("goats", Data("goats/factor_graph.pyfg"), out, &sum).ok());
  std::vector<StreamSummary> v;
  ASSERT_TRUE(ValidateDataset(out, &v).ok());
  EXPECT_EQ(sum.records["groundtruth"], 26);
  EXPECT_EQ(sum.records["odometry2d"], 25);
  Manifest m;
  ASSERT_TRUE(ReadManifest(out, &m).ok());
  ASSERT_EQ(m.beacons.size(), 4u);
  EXPECT_EQ(m.world_frame, "planar");
  EXPECT_DOUBLE_EQ(m.FindBeacon(0)->position_m.x(), 730.1);
  const auto odo = All<Odometry2dRecord>(out, StreamKind::kOdometry2d);
  // EDGE_SE2 0 A0 A1 -0.042835889 -0.056849939 -0.0009279 0.0004 ... at A1's
  // time (1 s).
  EXPECT_DOUBLE_EQ(odo[0].t.seconds(), 1.0);
  EXPECT_DOUBLE_EQ(odo[0].delta.x(), -0.042835889);
  EXPECT_DOUBLE_EQ(odo[0].covariance(0, 0), 0.0004);
  EXPECT_DOUBLE_EQ(odo[0].covariance(2, 2), 0.000004);
  const auto lbl = All<LblRangeRecord>(out, StreamKind::kLbl);
  ASSERT_FALSE(lbl.empty());
  EXPECT_DOUBLE_EQ(lbl[0].std_m, 0.75);  // sqrt(0.5625)
  fs::remove_all(out);
}

TEST(ImportGoats, MalformedLineNamesFileLineAndField) {
  const std::string bad =
      WithLine(Data("goats/factor_graph.pyfg"), 40,
               "EDGE_SE2 0.0 A5 A6 -0.1 oops 0.0 0.0004 0 0 0.0004 0 0.000004",
               Tmp("g") + ".pyfg");
  ImportSummary sum;
  const Status s = DoImport("goats", bad, Tmp("gout"), &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.ExitCode(), 2);
  EXPECT_NE(s.message().find(bad + ":40: field 'dy'"), std::string::npos)
      << s.message();
  EXPECT_FALSE(fs::exists(Tmp("gout")));
}

TEST(ImportVictoria, PosesAndLandmarksShareAnIdSpace) {
  const std::string out = Tmp("vic");
  ImportSummary sum;
  ASSERT_TRUE(
      DoImport("victoria", Data("victoria/victoria_park.txt"), out, &sum).ok());
  EXPECT_GT(sum.records["landmarks"], 10);
  EXPECT_EQ(sum.records["odometry2d"] + sum.records["landmarks"], 300);
  // "LANDMARK 4 5 ..." is seen from pose 4, the 4th odometry record's end (0.4
  // s).
  const auto lm = All<LandmarkObservation>(out, StreamKind::kLandmarks);
  EXPECT_DOUBLE_EQ(lm[0].t.seconds(), 0.4);
  EXPECT_EQ(lm[0].landmark_id, 5);
  EXPECT_DOUBLE_EQ(lm[0].position_body_m.x(), 11.5387);
  const Status s = DoImport(
      "victoria",
      WithLine(Data("victoria/victoria_park.txt"), 7,
               "ODOMETRY 6 7 0.1 0 nan 1 0 0 1 0 1", Tmp("v") + ".txt"),
      Tmp("vout"), &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(":7: field 'dth'"), std::string::npos)
      << s.message();
  fs::remove_all(out);
}

TEST(ImportCarmen, PlainAndGzipGiveTheSameDatasetAndNoiseIsSeeded) {
  const std::string a = Tmp("ca"), b = Tmp("cb"), c = Tmp("cc"), d = Tmp("cd");
  ImportSummary sum;
  ASSERT_TRUE(
      DoImport("carmen", Data("carmen/intel-excerpt.log"), a, &sum, "flaser", 3)
          .ok());
  EXPECT_EQ(sum.records["scan2d"], 40);
  ASSERT_TRUE(DoImport("carmen", Data("carmen/intel-excerpt.log.gz"), b, &sum,
                       "flaser", 3)
                  .ok());
  ASSERT_TRUE(
      DoImport("carmen", Data("carmen/intel-excerpt.log"), c, &sum, "flaser", 4)
          .ok());
  ASSERT_TRUE(
      DoImport("carmen", Data("carmen/intel-excerpt.log"), d, &sum).ok());
  for (const char* f : {"odometry2d.csv", "scan2d.bin", "groundtruth.tum"})
    EXPECT_EQ(Slurp(a + "/" + f), Slurp(b + "/" + f)) << f;
  EXPECT_EQ(Slurp(a + "/groundtruth.tum"), Slurp(c + "/groundtruth.tum"));
  EXPECT_NE(Slurp(a + "/odometry2d.csv"), Slurp(c + "/odometry2d.csv"));
  EXPECT_FALSE(fs::exists(d + "/groundtruth.tum"));
  const auto scans = All<RangeScan2d>(a, StreamKind::kScan2d);
  ASSERT_EQ(scans[0].ranges_m.size(), 180u);
  EXPECT_FLOAT_EQ(scans[0].angle_min_rad, static_cast<float>(-M_PI / 2));
  // Noise needs the reference.
  EXPECT_FALSE(DoImport("carmen", Data("carmen/intel-excerpt.log"), Tmp("ce"),
                        &sum, "", 3)
                   .ok());
  for (const auto& p : {a, b, c, d}) fs::remove_all(p);
}

TEST(ImportCarmen, MalformedFlaserLine) {
  std::ifstream in(Data("carmen/intel-excerpt.log"));
  std::string line;
  int n = 0, target = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.rfind("FLASER", 0) == 0 && ++target == 3) break;
  }
  const std::string bad =
      WithLine(Data("carmen/intel-excerpt.log"), n, "FLASER 180 1.0 2.0 x",
               Tmp("cbad") + ".log");
  ImportSummary sum;
  const Status s = DoImport("carmen", bad, Tmp("cbout"), &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(bad + ":" + std::to_string(n) + ":"),
            std::string::npos)
      << s.message();
}

// A CARMEN log whose 30 FLASER timestamps were all printed as 1.5 (too few
// digits): refused, naming the way forward; with time_base index:10 record
// k is at k / 10 s, every record kept, and the manifest and the notes say
// so. A time base that is not index:HZ with HZ > 0 is refused.
TEST(ImportCarmen, RepeatedTimestampsImportOnASyntheticClock) {
  const std::string log = Tmp("crep") + ".log";
  {
    std::ofstream out(log);
    out << "PARAM robot_front_laser_max 80\n";
    for (int k = 0; k < 30; ++k)
      out << "FLASER 4 1.0 2.0 3.0 4.0 " << 0.1 * k << " 0 0 " << 0.1 * k
          << " 0 0 1.5 host 1.5\n";
  }
  ImportRequest r;
  r.format = "carmen";
  r.in_path = log;
  r.out_dir = Tmp("crep_out");
  ImportSummary sum;
  Status s = Import(r, &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(log + ":3: field 'ipc_timestamp': 29 of 30"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("--time-base index:HZ"), std::string::npos);
  EXPECT_FALSE(fs::exists(r.out_dir));
  r.time_base = "index:10";
  s = Import(r, &sum);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(sum.records["scan2d"], 30);
  EXPECT_EQ(sum.records["dropped_out_of_order_scans"], 0);
  ASSERT_EQ(sum.notes.size(), 1u);
  EXPECT_NE(sum.notes[0].find("synthetic clock"), std::string::npos);
  Manifest m;
  ASSERT_TRUE(ReadManifest(r.out_dir, &m).ok());
  EXPECT_EQ(m.metadata["time_base"], "index:10");
  const auto scans = All<RangeScan2d>(r.out_dir, StreamKind::kScan2d);
  ASSERT_EQ(scans.size(), 30u);
  EXPECT_DOUBLE_EQ(scans[0].t.seconds(), 0.0);
  EXPECT_DOUBLE_EQ(scans[29].t.seconds(), 2.9);
  const auto odo = All<Odometry2dRecord>(r.out_dir, StreamKind::kOdometry2d);
  ASSERT_EQ(odo.size(), 29u);
  EXPECT_NEAR(odo[4].delta.x(), 0.1, 1e-12);
  std::vector<StreamSummary> v;
  EXPECT_TRUE(ValidateDataset(r.out_dir, &v).ok());
  for (const char* bad : {"index:0", "index:", "clock:10", "index:-5"}) {
    r.time_base = bad;
    r.out_dir = Tmp("crep_bad");
    s = Import(r, &sum);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.message().find("--time-base must be 'index:HZ'"),
              std::string::npos)
        << s.message();
    EXPECT_FALSE(fs::exists(r.out_dir));
  }
}

TEST(ImportPlaza, ExcerptWithCompressedMatFile) {
  const std::string out = Tmp("plaza");
  ImportSummary sum;
  const Status s = DoImport("plaza", Data("plaza/Plaza1"), out, &sum);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(sum.records["groundtruth"], 305);
  EXPECT_EQ(sum.records["odometry2d"], 300);
  EXPECT_EQ(sum.records["lbl"], 100);
  Manifest m;
  ASSERT_TRUE(ReadManifest(out, &m).ok());
  ASSERT_EQ(m.beacons.size(), 4u);
  EXPECT_NEAR(m.FindBeacon(1)->position_m.x(), 11.0361, 1e-4);
  const auto odo = All<Odometry2dRecord>(out, StreamKind::kOdometry2d);
  EXPECT_NEAR(odo[0].delta.head<2>().norm(), 2.3483858154428326e-04,
              1e-15);                                           // d
  EXPECT_DOUBLE_EQ(odo[0].delta.z(), -5.2000000000163027e-05);  // dth
  fs::remove_all(out);
}

TEST(ImportStPere, ExcerptColumnsByHeaderAndLocalFrame) {
  const std::string out = Tmp("stpere");
  ImportSummary sum;
  const Status s = DoImport("stpere", Data("stpere"), out, &sum);
  ASSERT_TRUE(s.ok()) << s.message();
  const auto gt = All<GroundTruthPose>(out, StreamKind::kGroundTruth);
  ASSERT_GT(gt.size(), 50u);
  EXPECT_EQ(gt[0].position_m,
            Eigen::Vector3d::Zero());  // local frame at the first DGPS fix
  const auto dvl = All<DvlRecord>(out, StreamKind::kDvl);
  // 149 data lines; samples repeating the previous time are dropped and
  // counted.
  EXPECT_EQ(
      static_cast<long>(dvl.size()) + sum.records["dvl_dropped_repeated_time"],
      149);
  // First line: bottomVel 6.10 -4.90 2.80 cm/s, status 1 -> FRD (0.061, 0.049,
  // -0.028) m/s.
  EXPECT_TRUE(dvl[0].valid);
  EXPECT_NEAR(dvl[0].velocity_body_mps.x(), 0.061, 1e-12);
  EXPECT_NEAR(dvl[0].velocity_body_mps.y(), 0.049, 1e-12);
  const auto att = All<AttitudeRecord>(out, StreamKind::kAttitude);
  EXPECT_NEAR(att[0].yaw_rad, WrapAngle(207.7 * M_PI / 180), 1e-12);
  EXPECT_EQ(att[0].rate_std_radps, 0.0);  // rates not used
  fs::remove_all(out);
}

TEST(ImportStPere, MissingColumnAndBadNumber) {
  const std::string dir = Tmp("stbad");
  fs::create_directories(dir);
  for (const char* f : {"_040825_1735_MTI.log", "_040825_1735_DGPS.log"})
    fs::copy_file(Data(std::string("stpere/") + f), dir + "/" + f);
  int first_data = 0;
  {
    std::ifstream in(Data("stpere/_040825_1735_DVL.log"));
    std::string line;
    while (std::getline(in, line)) {
      ++first_data;
      if (!line.empty() && line[0] != '%' &&
          line.find_first_not_of(" \t\r") != std::string::npos)
        break;
    }
  }
  WithLine(Data("stpere/_040825_1735_DVL.log"), first_data,
           "1093455407.147 2007 3 16 13 0 56 38.20 -47.00 1.80 1 6.10 abc 2.80 "
           "1 1.84 1.88 1.86 143.00 142.00 149.00 100 "
           "207.70 -0.50 1.60 14.27 1488.00 12.80 0.50 1.50 0.08 -0.25",
           dir + "/_040825_1735_DVL.log");
  ImportSummary sum;
  const Status s = DoImport("stpere", dir, Tmp("stbout"), &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("_DVL.log:" + std::to_string(first_data) +
                             ": field 'bottomVelY'"),
            std::string::npos)
      << s.message();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace auvslam
