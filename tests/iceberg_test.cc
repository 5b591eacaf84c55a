// `auvslam run --backend iceberg` end to end on small simulated bergs: a
// known constant drift and rotation is recovered, and datasets the model
// does not fit (no DVL on the ice, a multibeam not looking up at a keel, a
// planar world) or bad options are refused with exit 2, nothing written.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_runner.h"

namespace {
namespace fs = std::filesystem;

using auvslam::CliRun;
using Ran = CliRun;
Ran Sh(const std::string& args) { return auvslam::RunAuvslam(args); }

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small berg (four 80 m lines and a cross line, twice: about 13 min),
// drifting at a constant (0.2, -0.1) m/s in its own axes and turning at a
// constant 5e-5 rad/s (10.3 deg/h): no process noise, time constants of 1e9 s.
const char kConstantBerg[] =
    "ice_initial_velocity: [0.2, -0.1, 5e-05]\n"
    "ice_time_constant_s: [1e9, 1e9, 1e9]\n"
    "ice_noise_std: [0, 0, 0]\n"
    "mission: {lines: 4, line_length_m: 80, line_spacing_m: 30, passes: 2}\n"
    "keel: {margin_m: 20}\n"
    "sensors: {fixes: {usbl: true}}\n";

class IcebergRun : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() /
            ("auvslam_iceberg_" + std::to_string(::getpid()));
    fs::remove_all(base_);
    fs::create_directories(base_);
    std::ofstream(base_ / "berg.yaml") << kConstantBerg;
    const Ran r = Sh("simulate --scenario iceberg --seed 1 --config " +
                     (base_ / "berg.yaml").string() + " --out " + Data());
    ASSERT_EQ(r.code, 0) << r.out;
  }
  void TearDown() override { fs::remove_all(base_); }
  std::string Data() const { return (base_ / "data").string(); }
  // Runs iceberg on `data` with the backend options `opts`, output in
  // base/NAME.
  Ran Run(const std::string& data, const std::string& name,
          const std::string& opts) const {
    const fs::path cfg = base_ / (name + ".yaml");
    std::ofstream(cfg) << "backends: {iceberg: {" << opts << "}}\n";
    return Sh("run --dataset " + data + " --backend iceberg --config " +
              cfg.string() + " --out " + (base_ / name).string());
  }
  // A copy of the dataset with its manifest edited: `from` replaced by `to`.
  std::string EditedCopy(const std::string& name, const std::string& from,
                         const std::string& to) const {
    const fs::path dir = base_ / name;
    fs::copy(Data(), dir, fs::copy_options::recursive);
    std::string m = ReadText(dir / "dataset.yaml");
    const size_t at = m.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) m.replace(at, from.size(), to);
    std::ofstream(dir / "dataset.yaml") << m;
    return dir.string();
  }
  fs::path base_;
};

TEST_F(IcebergRun, RecoversAConstantDriftAndRotation) {
  const Ran r = Run(Data(), "run",
                    "particles: 100, ice_velocity_time_constant_s: 1e9, "
                    "ice_yaw_rate_time_constant_s: 1e9, "
                    "ice_yaw_rate_prior_std_degph: 20");
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path out = base_ / "run";
  for (const char* f : {"trajectory.tum", "trajectory_ice.tum",
                        "ice_estimate.csv", "map.asc", "metrics.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const nlohmann::json m =
      nlohmann::json::parse(ReadText(out / "metrics.json"));
  const double speed = std::hypot(0.2, -0.1),
               rate_degph = 5e-5 * 180 / M_PI * 3600;
  // The truth decays by dt / T per step (T = 1e9 s): constant to 1e-4.
  EXPECT_NEAR(m["ice_drift_speed_mean_mps"].get<double>(), speed, 1e-4 * speed);
  EXPECT_NEAR(m["ice_yaw_rate_mean_abs_degph"].get<double>(), rate_degph,
              1e-4 * rate_degph);
  EXPECT_LT(m["ice_velocity_rmse_mps"].get<double>(), 0.1 * speed);
  // The rotation is seen only through the keel map (docs/BENCHMARKS.md,
  // "Iceberg"): within half of the rate.
  EXPECT_LT(m["ice_yaw_rate_rmse_degph"].get<double>(), 0.5 * rate_degph);
  // The earth-frame trajectory is the selected particle's with the cloud's
  // earth-frame covariance (ice-origin filters and spread): it covers the
  // error, horizontal NEES near 2 (measured 2.2).
  EXPECT_TRUE(fs::exists(out / "covariance.csv"));
  ASSERT_TRUE(m.contains("nees_mean"));
  EXPECT_LT(m["nees_mean"].get<double>(), 6.0);
  EXPECT_GT(m["nees_mean"].get<double>(), 0.3);
  // The keel is consistent in the ice frame, warped in the earth's.
  EXPECT_LT(m["keel_registration_error_m"].get<double>(),
            0.5 * m["keel_registration_error_earth_m"].get<double>());
  // The last estimate: velocity within 10 %, rate within half of it.
  std::istringstream csv(ReadText(out / "ice_estimate.csv"));
  std::string line, last;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "t_s,ice_x_m,ice_y_m,ice_yaw_rad,ice_u_mps,ice_v_mps,ice_r_radps,"
            "ice_u_std_mps,ice_v_std_mps,ice_r_std_radps");
  while (std::getline(csv, line)) last = line;
  std::vector<double> v;
  std::istringstream row(last);
  for (std::string f; std::getline(row, f, ',');) v.push_back(std::stod(f));
  ASSERT_EQ(v.size(), 10u);
  EXPECT_NEAR(v[4], 0.2, 0.1 * speed);
  EXPECT_NEAR(v[5], -0.1, 0.1 * speed);
  EXPECT_NEAR(v[6], 5e-5, 0.5 * 5e-5);
  // The ice's yaw is the rate integrated over the mission.
  EXPECT_NEAR(v[3], 5e-5 * v[0], 0.5 * 5e-5 * v[0]);
}

TEST_F(IcebergRun, RefusesDatasetsTheModelDoesNotFit) {
  struct Case {
    std::string name, from, to, says;
  };
  const std::vector<Case> cases = {
      {"no_dvl", "  dvl:\n    file: \"dvl.csv\"\n", "",
       "needs a dvl stream tracking the ice"},
      {"down", "rpy_rad: [3.141592653589793, 0, 0]", "rpy_rad: [0, 0, 0]",
       "needs an upward-looking multibeam"},
      {"planar", "world: ned", "world: planar", "needs world_frame ned"},
  };
  for (const Case& c : cases) {
    const std::string data = EditedCopy(c.name, c.from, c.to);
    const Ran r = Run(data, c.name + "_run", "particles: 20");
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.out;
    EXPECT_NE(r.out.find(c.says), std::string::npos) << c.name << ": " << r.out;
    EXPECT_FALSE(fs::exists(base_ / (c.name + "_run"))) << c.name;
  }
}

TEST_F(IcebergRun, RefusesBadOptionsNamingTheKey) {
  for (const std::string key :
       {"ice_velocity_time_constant_s", "ice_yaw_rate_time_constant_s",
        "ice_velocity_noise_std", "yaw_rate_kernel_discount"}) {
    const Ran r = Run(Data(), "bad", key + ": -1");
    EXPECT_EQ(r.code, 2) << key << ": " << r.out;
    EXPECT_NE(r.out.find(key), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(base_ / "bad")) << key;
  }
}

}  // namespace
