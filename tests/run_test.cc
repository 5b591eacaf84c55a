// Metrics against hand-computed values, and `auvslam run` / `auvslam eval`
// end to end on the bundled sample.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "datasets/dataset.h"
#include "datasets/random.h"
#include "datasets/se2.h"
#include "datasets/se3.h"
#include "datasets/tum.h"
#include "frontend/constraints_io.h"
#include "tests/cli_runner.h"
#include "tools/metrics.h"
#include "tools/run_config.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

StampedPose P(double t, double x, double y, double yaw = 0) {
  return {Time::FromSeconds(t),
          SE3::FromRollPitchYaw(Eigen::Vector3d(x, y, 0), 0, 0, yaw),
          std::nullopt};
}

TEST(Metrics, HandComputedAteRpeAndDrift) {
  // Reference: a straight line; estimate offset by (0, 1), (0, 2), (0, 3).
  const std::vector<StampedPose> ref = {P(0, 0, 0), P(1, 1, 0), P(2, 2, 0),
                                        P(3, 3, 0)};
  const std::vector<StampedPose> est = {P(0, 0, 0), P(1, 1, 1), P(2, 2, 2),
                                        P(3, 3, 3)};
  TrajectoryMetrics m;
  ASSERT_TRUE(ComputeMetrics(est, ref, Alignment::kNone, &m).ok());
  EXPECT_EQ(m.matched, 4);
  EXPECT_NEAR(m.ate_rmse_m, std::sqrt((0 + 1 + 4 + 9) / 4.0), 1e-12);
  EXPECT_NEAR(m.ate_max_m, 3, 1e-12);
  EXPECT_NEAR(m.final_drift_m, 3, 1e-12);
  EXPECT_NEAR(m.distance_m, 3, 1e-12);  // along the reference, not the estimate
  // Each step: estimate moves (1, 1), reference (1, 0): RPE translation 1.
  EXPECT_NEAR(m.rpe_trans_rmse_m, 1.0, 1e-12);
  EXPECT_NEAR(m.rpe_rot_rmse_deg, 0.0, 1e-12);
}

// A 1 % scale error: every distance segment is 1 % long, no rotation error.
TEST(Metrics, DistanceSegmentRpeOfAScaleError) {
  std::vector<StampedPose> est, ref;
  for (int k = 0; k <= 100; ++k) {
    ref.push_back(P(k, k, 0));
    est.push_back(P(k, 1.01 * k, 0));
  }
  TrajectoryMetrics m;
  ASSERT_TRUE(
      ComputeMetrics(est, ref, Alignment::kNone, &m, {10, 50, 200}).ok());
  ASSERT_EQ(m.segments.size(), 2u);    // 200 m is longer than the path
  EXPECT_EQ(m.segments[0].pairs, 91);  // i = 0..90 reach i + 10
  EXPECT_EQ(m.segments[1].pairs, 51);
  EXPECT_NEAR(m.segments[0].trans_pct, 1.0, 1e-9);
  EXPECT_NEAR(m.segments[1].trans_pct, 1.0, 1e-9);
  EXPECT_NEAR(m.rpe_dist_trans_pct, 1.0, 1e-9);
  EXPECT_NEAR(m.rpe_dist_rot_deg_per_100m, 0.0, 1e-9);
}

// Relations (Kümmerle et al. 2009): the estimate's relative poses against
// hand-written true relations; interpolated times; bad lines named.
TEST(Metrics, RelationErrorAgainstHandComputedValues) {
  std::vector<StampedPose> est;
  for (int k = 0; k <= 10; ++k)
    est.push_back(P(k, k, 0));  // straight along x, 1 m/s
  const fs::path f =
      fs::temp_directory_path() /
      ("auvslam_rel_" + std::to_string(::getpid()) + ".relations");
  std::ofstream(f)
      << "# t_i t_j x y z roll pitch yaw\n"
         "0 2 2 0 0 0 0 0\n"        // exact
         "1 4.5 3.5 0.3 0 0 0 0\n"  // 0.3 m off sideways (t_j interpolated)
         "2 3 1 0 0 0 0 0.1\n"      // 0.1 rad off
         "9 20 1 0 0 0 0 0\n";      // outside the estimate: skipped
  RelationMetrics r;
  ASSERT_TRUE(ComputeRelationError(est, f.string(), &r).ok());
  EXPECT_EQ(r.relations, 3);
  // Third relation: same translation, yaw 0.1 off: E = truth^-1 est has
  // translation R^T (t_est - t_true) = 0 and angle 0.1.
  EXPECT_NEAR(r.trans_mean_m, (0 + 0.3 + 0) / 3, 1e-9);
  EXPECT_NEAR(r.trans_rmse_m, std::sqrt(0.09 / 3), 1e-9);
  EXPECT_NEAR(r.rot_mean_deg, 0.1 * 180 / M_PI / 3, 1e-9);
  std::ofstream(f) << "0 2 2 0 0 0 zero 0\n";
  const Status bad = ComputeRelationError(est, f.string(), &r);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find(":1: field 'pitch'"), std::string::npos)
      << bad.message();
  fs::remove(f);
}

TEST(Metrics, AlignmentRemovesARigidMotion) {
  std::vector<StampedPose> ref, est;
  const SE3 T = SE3::FromRollPitchYaw(Eigen::Vector3d(5, -3, 0), 0, 0, 0.7);
  for (int k = 0; k < 20; ++k) {
    const StampedPose r = P(k, k * 1.0, std::sin(k * 0.5) * 3, 0.1 * k);
    ref.push_back(r);
    est.push_back({r.t, T * r.pose, std::nullopt});
  }
  TrajectoryMetrics none, se2, se3;
  ASSERT_TRUE(ComputeMetrics(est, ref, Alignment::kNone, &none).ok());
  ASSERT_TRUE(ComputeMetrics(est, ref, Alignment::kSE2, &se2).ok());
  ASSERT_TRUE(ComputeMetrics(est, ref, Alignment::kSE3, &se3).ok());
  EXPECT_GT(none.ate_rmse_m, 1.0);
  EXPECT_NEAR(se2.ate_rmse_m, 0, 1e-9);
  EXPECT_NEAR(se3.ate_rmse_m, 0, 1e-9);
  // RPE is invariant to the rigid motion.
  EXPECT_NEAR(none.rpe_trans_rmse_m, 0, 1e-9);
}

TEST(Metrics, AssociationNearestWithin10msElseInterpolated) {
  const std::vector<StampedPose> ref = {P(0, 0, 0), P(1, 10, 0)};
  const std::vector<StampedPose> est = {P(0.005, 0, 0), P(0.5, 5, 0),
                                        P(2.0, 0, 0)};
  std::vector<StampedPose> em, rm;
  Associate(est, ref, 0.010, &em, &rm);
  ASSERT_EQ(em.size(), 2u);  // t = 2 is outside the reference span
  EXPECT_NEAR(rm[0].pose.translation().x(), 0, 1e-12);  // nearest (5 ms)
  EXPECT_NEAR(rm[1].pose.translation().x(), 5, 1e-12);  // interpolated
}

// The ground truth streamed one record at a time pairs and scores the
// estimate exactly as the whole ground truth does: estimates before, inside
// and after its span, within 10 ms of a record or between records, records
// with equal times, one record, none; with and without alignment.
TEST(Metrics, StreamedReferenceEqualsHeld) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<GroundTruthPose> ref;
    const int nr = trial < 3 ? trial : 2 + static_cast<int>(u(rng) * 40);
    double t = u(rng);
    for (int k = 0; k < nr; ++k) {
      GroundTruthPose g;
      g.t = Time::FromSeconds(t);
      g.position_m = Eigen::Vector3d(10 * u(rng), 10 * u(rng), u(rng));
      g.orientation = Eigen::Quaterniond(
          Eigen::AngleAxisd(6 * u(rng), Eigen::Vector3d::UnitZ()));
      ref.push_back(g);
      if (u(rng) > 0.1) t += u(rng) < 0.3 ? 0.004 : 0.2 + u(rng);  // else a tie
    }
    std::vector<StampedPose> est;
    for (double te = -0.5; te < t + 1; te += 0.05 + 0.3 * u(rng))
      est.push_back(P(te, 10 * u(rng), 10 * u(rng), u(rng)));
    StreamedReference streamed(&est);
    for (const GroundTruthPose& g : ref) streamed.Add(g);
    streamed.Finish();
    EXPECT_EQ(streamed.records(), nr);
    for (Alignment a : {Alignment::kNone, Alignment::kSE2}) {
      TrajectoryMetrics held, got;
      const Status sh = ComputeMetrics(est, ref, a, &held);
      const Status sg = ComputeMetrics(streamed, a, &got);
      SCOPED_TRACE(::testing::Message() << "trial " << trial);
      ASSERT_EQ(sg.ok(), sh.ok());
      EXPECT_EQ(got.matched, held.matched);
      EXPECT_EQ(got.ate_rmse_m, held.ate_rmse_m);
      EXPECT_EQ(got.ate_max_m, held.ate_max_m);
      EXPECT_EQ(got.rpe_trans_rmse_m, held.rpe_trans_rmse_m);
      EXPECT_EQ(got.rpe_rot_rmse_deg, held.rpe_rot_rmse_deg);
      EXPECT_EQ(got.distance_m, held.distance_m);
      EXPECT_EQ(got.final_drift_m, held.final_drift_m);
      EXPECT_EQ(got.times_s, held.times_s);
      EXPECT_EQ(got.errors_m, held.errors_m);
    }
  }
}

using Ran = CliRun;using Ran = CliRun;
Ran Sh(const std::string& args) { return RunAuvslam(args); }

// A fresh temporary folder `base` and the CARMEN Intel excerpt imported
// into base/intel with the FLASER poses as the reference and odometry-noise
// realisation 1; returns the data folder, empty if the import failed.
std::string ImportIntelExcerpt(const fs::path& base) {
  fs::remove_all(base);
  const std::string data = (base / "intel").string();
  return Sh("import --format carmen --in " + std::string(AUVSLAM_SOURCE_DIR) +
            "/tests/data/import/carmen/intel-excerpt.log --reference flaser "
            "--odometry-noise 1 --out " +
            data)
                     .code == 0
             ? data
             : "";
}

// Runs `backend` on `data` with the run config `yaml` (written to
// base/NAME.yaml) and the extra arguments `args`, output in base/NAME;
// returns its metrics.json.
nlohmann::json RunWithConfig(const std::string& data,
                             const std::string& backend, const fs::path& base,
                             const std::string& name, const std::string& yaml,
                             const std::string& args = "") {
  const std::string cfg = (base / (name + ".yaml")).string(),
                    out = (base / name).string();
  std::ofstream(cfg) << yaml;
  const Ran r = Sh("run --dataset " + data + " --backend " + backend +
                   " --config " + cfg + " --out " + out + " " + args);
  EXPECT_EQ(r.code, 0) << r.out;
  std::ifstream in(out + "/metrics.json");
  return nlohmann::json::parse(in);
}

// A fresh temporary folder `base` and harbor-fls seed 1 simulated into
// base/data with the scenario config `sim_yaml`; returns the data folder,
// empty if the simulation failed.
std::string SimulateHarborFls(const fs::path& base,
                              const std::string& sim_yaml) {
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string sim = (base / "sim.yaml").string(),
                    data = (base / "data").string();
  std::ofstream(sim) << sim_yaml;
  return Sh("simulate --scenario harbor-fls --seed 1 --config " + sim +
            " --out " + data)
                     .code == 0
             ? data
             : "";
}

// Runs `backend` on `data` with the run config `yaml` (written to
// base/bad.yaml) and expects it refused: exit code 2, a message containing
// `what` (e.g. "bad.yaml:3: field 'backends.dr.heading'"), no output folder.
void ExpectConfigRefused(const std::string& data, const std::string& backend,
                         const fs::path& base, const std::string& yaml,
                         const std::string& what) {
  const std::string cfg = (base / "bad.yaml").string();
  std::ofstream(cfg) << yaml;
  const Ran r = Sh("run --dataset " + data + " --backend " + backend +
                   " --config " + cfg + " --out " + (base / "bad").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(what), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(base / "bad"));
}

TEST(RunCommand, LandmarkEkfOnTheSample) {
  // The sample sees two landmarks with ids from a 20 m circle.
  const std::string sample =
      std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey";
  const fs::path out =
      fs::temp_directory_path() / ("auvslam_lm_" + std::to_string(::getpid()));
  const Ran r = Sh("run --dataset " + sample +
                   " --backend ekf-landmarks --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(out.string() + "/metrics.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["landmarks"], 2);
  EXPECT_GT(j["observations_used"].get<double>(), 100);
  EXPECT_LT(j["ate_rmse_m"].get<double>(), 0.5);
  fs::remove_all(out);
  // Ignoring the ids, nearest neighbour and JCBB find the same two
  // landmarks and associate every sighting as the ids do.
  for (const char* association : {"nn", "jcbb"}) {
    const std::string cfg = out.string() + ".yaml";
    std::ofstream(cfg) << "backends:\n  ekf-landmarks: {association: "
                       << association << "}\n";
    const Ran a =
        Sh("run --dataset " + sample + " --backend ekf-landmarks --config " +
           cfg + " --out " + out.string());
    ASSERT_EQ(a.code, 0) << a.out;
    std::ifstream ain(out.string() + "/metrics.json");
    const nlohmann::json aj = nlohmann::json::parse(ain);
    EXPECT_EQ(aj["landmarks"], 2) << association;
    EXPECT_EQ(aj["association_purity"], 1.0) << association;
    EXPECT_EQ(aj["log_ids_recovered"], 2) << association;
    EXPECT_LT(aj["ate_rmse_m"].get<double>(), 0.5) << association;
    fs::remove_all(out);
    fs::remove(cfg);
  }
}

// One step of a walk along a circle of radius R, turning by `a` rad: moves
// the planar pose *x and writes the Victoria Park ODOMETRY line from pose
// `from` to `to`, each component with N(0, std^2) noise (dx, dy, dyaw
// drawn in that order) and the stds' squares as its stated covariance.
void WalkArc(double R, double a, const Eigen::Vector3d& std_xyt,
             std::normal_distribution<double>& n01, std::mt19937& rng,
             long from, long to, Eigen::Vector3d* x, std::ofstream& f) {
  const double dx = R * std::sin(a), dy = R * (1 - std::cos(a));
  Eigen::Vector3d& p = *x;
  p = Eigen::Vector3d(p(0) + std::cos(p(2)) * dx - std::sin(p(2)) * dy,
                      p(1) + std::sin(p(2)) * dx + std::cos(p(2)) * dy,
                      p(2) + a);
  const double sx = std_xyt(0), sy = std_xyt(1), st = std_xyt(2);
  f << "ODOMETRY " << from << " " << to << " " << dx + sx * n01(rng) << " "
    << dy + sy * n01(rng) << " " << a + st * n01(rng) << " " << sx * sx
    << " 0 0 " << sy * sy << " 0 " << st * st << "\n";
}

// A synthetic landmark world in the Victoria Park text format, with known
// truth and noise drawn from the stated covariances: three laps of a 60 m
// circle through a grid of trees, heading noise 0.04 rad per 0.5 m step
// (the laps drift by tens of metres before the trees are seen again). With
// the same associations (the ids) the EKF and the smoother must agree with
// each other and with the truth, and the smoother must reach a consistent
// optimum (chi^2 near its redundancy). A single solve from dead reckoning
// stops in a local minimum here, as on the real log; re-solving at
// landmark revisits does not.
TEST(RunCommand, LandmarkEkfAndSmootherAgreeOnASyntheticVictoria) {
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_synvp_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const double sx = 0.01, sy = 0.002, st = 0.04, sl = std::sqrt(0.4);
  std::mt19937 rng(4);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<Eigen::Vector3d> truth = {Eigen::Vector3d::Zero()};
  std::map<int, long> tree_id;
  long next_id = 1, pose_id = 0;
  int sightings = 0;
  {
    std::ofstream f(base / "syn.txt");
    f.precision(10);
    const double R = 60.0, w = 0.5 / R;
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < static_cast<int>(3 * 2 * M_PI * R / 0.5); ++k) {
      // At rest for the first step: the run starts at the first record's
      // time, so the first increment is the start pose (as on the log).
      const long id = next_id++;
      WalkArc(R, k == 0 ? 0 : w, {sx, sy, st}, n01, rng, pose_id, id, &x, f);
      truth.push_back(x);
      pose_id = id;
      if (k % 3) continue;
      for (int j = 0; j < 81; ++j) {
        const double tx = -80 + 20 * (j / 9), ty = -80 + 20 * (j % 9);
        const double c = std::cos(x(2)), s = std::sin(x(2));
        const double bx = c * (tx - x(0)) + s * (ty - x(1)),
                     by = -s * (tx - x(0)) + c * (ty - x(1));
        if (bx <= 0 || std::hypot(bx, by) >= 20) continue;
        if (!tree_id.count(j)) tree_id[j] = next_id++;
        f << "LANDMARK " << pose_id << " " << tree_id[j] << " "
          << bx + sl * n01(rng) << " " << by + sl * n01(rng) << " 0.4 0 0.4\n";
        ++sightings;
      }
    }
  }
  const std::string ds = (base / "ds").string();
  ASSERT_EQ(Sh("import --format victoria --in " + (base / "syn.txt").string() +
               " --out " + ds)
                .code,
            0);
  std::map<std::string, std::vector<StampedPose>> est;
  std::map<std::string, nlohmann::json> metrics;
  for (const char* backend : {"ekf-landmarks", "posegraph"}) {
    const std::string out = (base / backend).string();
    const Ran r = Sh("run --dataset " + ds + " --backend " + backend +
                     " --out " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_TRUE(ReadTum(out + "/trajectory.tum", &est[backend]).ok());
    // Poses from the first record's time (truth[1]) on.
    ASSERT_EQ(est[backend].size() + 1, truth.size()) << backend;
    metrics[backend] = nlohmann::json::parse(std::ifstream(out + "/metrics.json"));
    EXPECT_EQ(metrics[backend]["landmarks"].get<double>(), tree_id.size());
  }
  // The smoother's optimum: chi^2 = 2 x cost within 30 % of the redundancy
  // (residuals minus unknowns: the start pose is held, so the odometry
  // residuals and the pose unknowns cancel).
  const double redundancy = 2.0 * (sightings - tree_id.size());
  const double chi2 = 2 * metrics["posegraph"]["solver_final_cost"].get<double>();
  EXPECT_GT(chi2, 0.7 * redundancy);
  EXPECT_LT(chi2, 1.3 * redundancy);
  auto at = [](const StampedPose& p) { return p.pose.translation().head<2>(); };
  double sum2 = 0;
  for (size_t k = 1; k < truth.size(); ++k)
    sum2 += (at(est["posegraph"][k - 1]) - truth[k].head<2>()).squaredNorm();
  const double rms = std::sqrt(sum2 / (truth.size() - 1));
  EXPECT_LT(rms, 10.0) << "chi2 " << chi2 << " redundancy " << redundancy;
  const Eigen::Vector2d end = truth.back().head<2>();
  EXPECT_LT((at(est["posegraph"].back()) - end).norm(), 1.5);
  // The filter's last pose has all the information the smoother's has.
  EXPECT_LT((at(est["ekf-landmarks"].back()) - end).norm(), 6.0);
  EXPECT_LT((at(est["ekf-landmarks"].back()) - at(est["posegraph"].back())).norm(),
            6.0);
  // The same graph solved once from dead reckoning stops in a local
  // minimum (what this world checks; chi^2 5x the redundancy and more).
  std::ofstream(base / "once.yaml")
      << "backends:\n  posegraph: {landmark_revisit_solve_s: 0}\n";
  const std::string once = (base / "once").string();
  ASSERT_EQ(Sh("run --dataset " + ds + " --backend posegraph --config " +
               (base / "once.yaml").string() + " --out " + once)
                .code,
            0);
  const double chi2_once =
      2 * nlohmann::json::parse(std::ifstream(once + "/metrics.json"))
              ["solver_final_cost"]
                  .get<double>();
  EXPECT_GT(chi2_once, 3 * redundancy);
  fs::remove_all(base);
}

// A small landmark world in the Victoria Park text format with known truth:
// `laps` laps of a 30 m circle through a 20 m grid of trees, odometry noise
// as stated (heading 0.005 rad per 0.5 m step), sightings every third step
// within 20 m ahead, sigma 0.63 m. With `outlier`, one extra sighting on the
// first lap lies 14 m from the trees around it (half-way between four
// grid trees), under a fresh id. With `double_detection`, the first
// sighting of the first tree comes with a second detection of that tree
// 0.3 m away, under a fresh id. Writes `path`; returns the number of trees
// seen.
int WriteSmallLandmarkWorld(const fs::path& path, int laps, bool outlier,
                            bool double_detection = false) {
  const double sx = 0.01, sy = 0.002, st = 0.005, sl = std::sqrt(0.4);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::map<int, long> tree_id;
  long next_id = 1, pose_id = 0;
  std::ofstream f(path);
  f.precision(10);
  const double R = 30.0, w = 0.5 / R;
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  const int steps = static_cast<int>(laps * 2 * M_PI * R / 0.5);
  for (int k = 0; k < steps; ++k) {
    const long id = next_id++;
    WalkArc(R, k == 0 ? 0 : w, {sx, sy, st}, n01, rng, pose_id, id, &x, f);
    pose_id = id;
    if (k % 3) continue;
    const double c = std::cos(x(2)), s = std::sin(x(2));
    auto body = [&](double tx, double ty) {
      return Eigen::Vector2d(c * (tx - x(0)) + s * (ty - x(1)),
                             -s * (tx - x(0)) + c * (ty - x(1)));
    };
    for (int j = 0; j < 49; ++j) {
      const Eigen::Vector2d b = body(-50 + 20 * (j / 7), -30 + 20 * (j % 7));
      if (b.x() <= 0 || b.norm() >= 20) continue;
      if (!tree_id.count(j)) tree_id[j] = next_id++;
      f << "LANDMARK " << pose_id << " " << tree_id[j] << " "
        << b.x() + sl * n01(rng) << " " << b.y() + sl * n01(rng)
        << " 0.4 0 0.4\n";
      if (double_detection) {
        f << "LANDMARK " << pose_id << " " << next_id++ << " " << b.x() + 0.3
          << " " << b.y() << " 0.4 0 0.4\n";
        double_detection = false;
      }
    }
    // The outlier: at (20, 0), 14 m from its four nearest trees, seen once
    // when the robot is 15 m from it, ahead, on the first lap.
    const Eigen::Vector2d o = body(20, 0);
    if (outlier && k < steps / laps && o.x() > 0 && o.norm() < 15) {
      f << "LANDMARK " << pose_id << " " << next_id++ << " " << o.x() << " "
        << o.y() << " 0.4 0 0.4\n";
      outlier = false;
    }
  }
  return static_cast<int>(tree_id.size());
}

// Ignoring the ids: on a clean world NN and JCBB find every tree once and
// associate every sighting as the ids do. One outlier sighting starts a
// landmark that, confirmed at once (`confirm_sightings: 1`, no merging),
// stays in the map as a duplicate; as a tentative landmark it is predicted
// in view and not seen, and removed. The exported associations are the
// trees' partition. A tree detected twice in one scan is merged.
TEST(RunCommand, LandmarkEkfTentativeLandmarksStopAnOutlierDuplicate) {
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_tent_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const int trees = WriteSmallLandmarkWorld(base / "clean.txt", 2, false);
  ASSERT_EQ(WriteSmallLandmarkWorld(base / "outlier.txt", 2, true), trees);
  ASSERT_GT(trees, 10);
  for (const char* world : {"clean", "outlier"}) {
    const std::string ds = (base / world).string();
    ASSERT_EQ(Sh("import --format victoria --in " + ds + ".txt --out " + ds)
                  .code,
              0);
  }
  const std::string clean = (base / "clean").string(),
                    outlier = (base / "outlier").string();
  int discarded = 0;  // of the last run: sightings in the ambiguous band
  for (const char* association : {"nn", "jcbb"}) {
    const std::string a = std::string("association: ") + association;
    const nlohmann::json c = RunWithConfig(
        clean, "ekf-landmarks", base, std::string("c_") + association,
        "backends:\n  ekf-landmarks: {" + a + "}\n");
    EXPECT_EQ(c["landmarks"].get<int>(), trees) << association;
    EXPECT_EQ(c["association_purity"].get<double>(), 1.0) << association;
    EXPECT_EQ(c["log_ids_recovered"].get<int>(), trees) << association;
    EXPECT_EQ(c["landmarks_tentative_removed"].get<int>(), 0) << association;
    // The outlier: a permanent duplicate without tentative landmarks...
    const nlohmann::json once = RunWithConfig(
        outlier, "ekf-landmarks", base, std::string("o1_") + association,
        "backends:\n  ekf-landmarks: {" + a +
            ", confirm_sightings: 1, merge_prob: 0}\n");
    EXPECT_EQ(once["landmarks"].get<int>(), trees + 1) << association;
    // ... and removed as a tentative one.
    const nlohmann::json t = RunWithConfig(
        outlier, "ekf-landmarks", base, std::string("o2_") + association,
        "backends:\n  ekf-landmarks: {" + a + ", export_associations: true}\n");
    EXPECT_EQ(t["landmarks"].get<int>(), trees) << association;
    EXPECT_EQ(t["landmarks_tentative_removed"].get<int>(), 1) << association;
    EXPECT_EQ(t["landmarks_tentative_at_end"].get<int>(), 0) << association;
    EXPECT_EQ(t["association_purity"].get<double>(), 1.0) << association;
    discarded = t["observations_discarded"].get<int>();
  }
  // associations.csv: one row per sighting, the outlier's landmark and the
  // discarded sightings' -1, the others a partition equal to the trees'.
  std::ifstream in(base / "o2_jcbb" / "associations.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,log_id,x_body_m,y_body_m,landmark");
  std::map<long, std::set<long>> of_id, of_landmark;
  int rows = 0, unused = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string t, id, xb, yb, lm;
    std::getline(ss, t, ',');
    std::getline(ss, id, ',');
    std::getline(ss, xb, ',');
    std::getline(ss, yb, ',');
    std::getline(ss, lm, ',');
    ++rows;
    if (std::stol(lm) < 0) {
      ++unused;
      continue;
    }
    of_id[std::stol(id)].insert(std::stol(lm));
    of_landmark[std::stol(lm)].insert(std::stol(id));
  }
  EXPECT_EQ(unused, 1 + discarded);
  EXPECT_EQ(static_cast<int>(of_id.size()), trees);
  EXPECT_EQ(static_cast<int>(of_landmark.size()), trees);
  for (const auto& [id, lms] : of_id) EXPECT_EQ(lms.size(), 1u) << id;
  std::ifstream sightings(outlier + "/landmarks.csv");
  int lines = -1;
  while (std::getline(sightings, line)) ++lines;
  EXPECT_EQ(rows, lines);
  // A tree detected twice in one scan starts two landmarks (both fresh:
  // the ambiguity test does not apply within a scan's new landmarks);
  // merging makes them one. Tentative landmarks are off here, so that only
  // merging can remove the second.
  ASSERT_EQ(WriteSmallLandmarkWorld(base / "double.txt", 2, false, true),
            trees);
  const std::string twice = (base / "double").string();
  ASSERT_EQ(Sh("import --format victoria --in " + twice + ".txt --out " +
               twice)
                .code,
            0);
  const nlohmann::json unmerged =
      RunWithConfig(twice, "ekf-landmarks", base, "d0",
                    "backends:\n  ekf-landmarks: {association: jcbb, "
                    "confirm_sightings: 1, merge_prob: 0}\n");
  EXPECT_EQ(unmerged["landmarks"].get<int>(), trees + 1);
  const nlohmann::json merged =
      RunWithConfig(twice, "ekf-landmarks", base, "d1",
                    "backends:\n  ekf-landmarks: {association: jcbb, "
                    "confirm_sightings: 1}\n");
  EXPECT_EQ(merged["landmarks"].get<int>(), trees);
  EXPECT_EQ(merged["landmarks_merged"].get<int>(), 1);
  EXPECT_EQ(merged["log_ids_recovered"].get<int>(), trees);
  // Bad options: refused with the key, nothing written.
  ExpectConfigRefused(clean, "ekf-landmarks", base,
                      "backends:\n  ekf-landmarks:\n    confirm_sightings: 0\n",
                      "confirm_sightings");
  ExpectConfigRefused(clean, "ekf-landmarks", base,
                      "backends:\n  ekf-landmarks:\n    merge_prob: 1\n",
                      "merge_prob");
  fs::remove_all(base);
}

TEST(RunCommand, DrAndFusedDrOnTheSample) {
  const std::string sample =
      std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey";
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_run_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  std::map<std::string, double> ate;
  for (const char* backend : {"dr", "fused-dr"}) {
    const std::string out = (base / backend).string();
    const Ran r = Sh("run --dataset " + sample + " --backend " + backend +
                     " --out " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_TRUE(fs::exists(out + "/trajectory.tum"));
    std::ifstream in(out + "/metrics.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const char* key : {"backend", "dataset", "seed", "ate_rmse_m",
                            "ate_max_m", "rpe_trans_rmse_m", "rpe_rot_rmse_deg",
                            "final_drift_m", "runtime_s", "peak_rss_mb"})
      EXPECT_TRUE(j.contains(key)) << backend << " lacks " << key;
    EXPECT_EQ(j["backend"], backend);
    ate[backend] = j["ate_rmse_m"];
    // eval on the written trajectory reproduces the run's ATE.
    const Ran e = Sh("eval --estimate " + out + "/trajectory.tum --reference " +
                     sample + "/groundtruth.tum");
    ASSERT_EQ(e.code, 0) << e.out;
    const nlohmann::json ej = nlohmann::json::parse(e.out);
    EXPECT_NEAR(ej["ate_rmse_m"].get<double>(), ate[backend], 1e-9);
  }
  EXPECT_GT(ate["dr"], 0.0);
  // Bad inputs: exit 2, nothing written.
  EXPECT_EQ(Sh("run --dataset " + sample + " --backend nope --out " +
               (base / "x").string())
                .code,
            2);
  const std::string cfg = (base / "bad.yaml").string();
  std::ofstream(cfg) << "backends:\n  fused-dr:\n    gate_prob: 0.5\n";
  EXPECT_EQ(Sh("run --dataset " + sample + " --backend fused-dr --config " +
               cfg + " --out " + (base / "y").string())
                .code,
            2);
  std::ofstream(cfg) << "frontend:\n  keyframe_intervall_s: 2\n";
  const Ran bad = Sh("run --dataset " + sample + " --backend dr --config " +
                     cfg + " --out " + (base / "z").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("keyframe_intervall_s"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(base / "y"));
  EXPECT_FALSE(fs::exists(base / "z"));
  fs::remove_all(base);
}

// Runs of backends on a default simulated scenario (dataset seed 1) in a
// temporary folder: metrics.json and trajectory.tum of a backend run with
// a number of threads.
// dr takes the heading from the attitude sensor, which observes it
// absolutely (Barkby et al. 2012 §3.1, Mu et al. 2022 eq. 9): with a good
// compass and noisy gyros it stays on track, while chaining the heading from
// the increments
// (`heading: increments`, the gyro-integrated heading) drifts. A bad mode is
// refused with the file, line and key, and no output.
// A GOATS-like log (odometry2d every 6 s, ranges to 4 beacons about 250 m
// away) whose true noise is odometry `odo_std_m` per axis per step and
// ranges `range_std_m`, but which states `odo_stated_std_m` and
// `range_stated_std_m`, written to `dir`.
void WriteRangeAidedLog(const std::string& dir, double odo_std_m,
                        double odo_stated_std_m, double range_std_m,
                        double range_stated_std_m, unsigned seed) {
  Manifest m;
  m.name = "misstated-noise";
  m.world_frame = "planar";
  for (StreamKind k :
       {StreamKind::kGroundTruth, StreamKind::kOdometry2d, StreamKind::kLbl})
    m.streams.push_back(
        {k, std::string(StreamName(k)) + StreamExtension(k), {}, 0});
  const std::vector<Eigen::Vector2d> beacons = {
      {250, 0}, {0, 250}, {-250, 0}, {0, -250}};
  for (int i = 0; i < 4; ++i)
    m.beacons.push_back(
        {i, Eigen::Vector3d(beacons[i].x(), beacons[i].y(), 0)});
  Status s;
  auto w = DatasetWriter::Create(dir, m, &s);
  ASSERT_TRUE(w) << s.message();
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  Eigen::Vector3d x(-100, -60, 0);  // x, y, yaw of the truth
  const double dt = 6, speed = 0.6;
  for (int k = 0; k <= 600; ++k) {
    const Time t = Time::FromSeconds(k * dt);
    GroundTruthPose g;
    g.t = t;
    g.position_m = Eigen::Vector3d(x.x(), x.y(), 0);
    g.orientation = QuaternionFromRollPitchYaw(0, 0, x.z());
    ASSERT_TRUE(w->Write(g).ok());
    for (int b = 0; b < 4; ++b)
      if ((k + b) % 2 == 0) {
        const double r =
            (x.head<2>() - beacons[b]).norm() + range_std_m * n01(rng);
        ASSERT_TRUE(w->Write(LblRangeRecord{t, b, r, range_stated_std_m}).ok());
      }
    // Lawnmower legs of 40 steps joined by half turns.
    const double dyaw =
        (k % 40 >= 36) ? M_PI / 4 * ((k / 40) % 2 ? -1 : 1) : 0.0;
    const Eigen::Vector3d delta(speed * dt, 0, dyaw);
    x.head<2>() += Eigen::Rotation2Dd(x.z()) * delta.head<2>();
    x.z() += dyaw;
    Odometry2dRecord o;
    o.t = Time::FromSeconds((k + 1) * dt);
    // One draw per statement, y first (the order of the data the thresholds
    // below were chosen on), so that every compiler writes the same log.
    const double noise_y = odo_std_m * n01(rng);
    const double noise_x = odo_std_m * n01(rng);
    o.delta = delta + Eigen::Vector3d(noise_x, noise_y, 0);
    o.covariance = Eigen::Vector3d(odo_stated_std_m * odo_stated_std_m,
                                   odo_stated_std_m * odo_stated_std_m, 1e-8)
                       .asDiagonal();
    if (k < 600) {
      ASSERT_TRUE(w->Write(o).ok());
    }
  }
  ASSERT_TRUE(w->Finish().ok());
}

TEST(RunCommand, FusedDrIdentifiesMisstatedNoise) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_noise_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string fixed = "backends:\n  fused-dr:\n    adapt_noise: false\n";
  // Odometry stated 10x too precise (covariance 1/100 of the truth).
  const std::string odo = (base / "odo").string();
  ASSERT_NO_FATAL_FAILURE(WriteRangeAidedLog(odo, 0.3, 0.03, 1.0, 1.0, 7));
  const auto a = RunWithConfig(odo, "fused-dr", base, "a", "");
  const auto a0 = RunWithConfig(odo, "fused-dr", base, "a0", fixed);
  EXPECT_EQ(a["noise_models"], 8 * 5);
  const double odo_scale = a["odometry_cov_scale_estimate"],
               meas_scale = a["measurement_cov_scale_estimate"];
  EXPECT_TRUE(odo_scale == 64 || odo_scale == 256)
      << odo_scale;  // the powers of 4 around 100
  EXPECT_TRUE(meas_scale >= 0.25 && meas_scale <= 4) << meas_scale;
  EXPECT_LT(a["ate_rmse_m"].get<double>(),
            0.6 * a0["ate_rmse_m"].get<double>());
  EXPECT_LT(a["nees_mean"].get<double>(), 0.2 * a0["nees_mean"].get<double>());
  // The Bayes-factor margin keeps near-ties from flipping the leader.
  const auto a1 = RunWithConfig(
      odo, "fused-dr", base, "a1",
      "backends:\n  fused-dr:\n    adapt_switch_bayes_factor: 1\n");
  EXPECT_LT(a["noise_leader_changes"].get<double>(),
            a1["noise_leader_changes"].get<double>());
  // The smoother takes the same correction as a fixed multiplier.
  const auto g1 = RunWithConfig(odo, "posegraph", base, "g1", "");
  const auto g100 =
      RunWithConfig(odo, "posegraph", base, "g100",
                    "backends:\n  posegraph:\n    odometry_cov_scale: 100\n");
  EXPECT_LT(g100["ate_rmse_m"].get<double>(),
            0.8 * g1["ate_rmse_m"].get<double>());
  ExpectConfigRefused(odo, "posegraph", base,
                      "backends:\n  posegraph:\n    odometry_cov_scale: -1\n",
                      "odometry_cov_scale");
  // Ranges stated 4x too precise (covariance 1/16), odometry as stated.
  const std::string rng = (base / "rng").string();
  ASSERT_NO_FATAL_FAILURE(WriteRangeAidedLog(rng, 0.3, 0.3, 1.0, 0.25, 8));
  const auto b = RunWithConfig(rng, "fused-dr", base, "b", "");
  const auto b0 = RunWithConfig(rng, "fused-dr", base, "b0", fixed);
  EXPECT_TRUE(b["measurement_cov_scale_estimate"] == 16)
      << b["measurement_cov_scale_estimate"];
  const double b_odo = b["odometry_cov_scale_estimate"];
  EXPECT_TRUE(b_odo >= 0.25 && b_odo <= 4) << b_odo;
  EXPECT_LT(b["ate_rmse_m"].get<double>(),
            0.9 * b0["ate_rmse_m"].get<double>());
  EXPECT_LT(b["nees_mean"].get<double>(), 0.3 * b0["nees_mean"].get<double>());
  // Noise stated as it is: the bank keeps it, and the estimate is the
  // fixed filter's.
  const std::string ok = (base / "ok").string();
  ASSERT_NO_FATAL_FAILURE(WriteRangeAidedLog(ok, 0.3, 0.3, 1.0, 1.0, 9));
  const auto c = RunWithConfig(ok, "fused-dr", base, "c", "");
  const auto c0 = RunWithConfig(ok, "fused-dr", base, "c0", fixed);
  EXPECT_EQ(c["odometry_cov_scale_estimate"], 1);
  EXPECT_EQ(c["measurement_cov_scale_estimate"], 1);
  EXPECT_NEAR(c["ate_rmse_m"].get<double>(), c0["ate_rmse_m"].get<double>(),
              0.05 * c0["ate_rmse_m"].get<double>());
  // A bank outside the allowed span is refused with its field.
  ExpectConfigRefused(odo, "fused-dr", base,
                      "backends:\n  fused-dr:\n    adapt_measurement_min: 0\n",
                      "adapt_measurement_max");
  ExpectConfigRefused(odo, "fused-dr", base,
                      "backends:\n  fused-dr:\n    adapt_odometry_min: 2\n    "
                      "adapt_odometry_max: 3\n",
                      "no power of 4");
  ExpectConfigRefused(
      odo, "fused-dr", base,
      "backends:\n  fused-dr:\n    adapt_switch_bayes_factor: 0.5\n",
      "adapt_switch_bayes_factor");
  fs::remove_all(base);
}

TEST(RunCommand, DeadReckoningUsesTheAbsoluteHeading) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_drhdg_" + std::to_string(::getpid()));
  const std::string data = SimulateHarborFls(
      base,
      "duration_s: 200\nfls: {rate_hz: 0.2}\nsensors:\n"
      "  attitude: {rate_std_degps: 2}\n  multibeam: {enabled: false}\n");
  ASSERT_FALSE(data.empty());
  auto ate = [&](const std::string& name, const std::string& yaml) {
    return RunWithConfig(data, "dr", base, name, yaml)["ate_rmse_m"]
        .get<double>();
  };
  const double absolute = ate("absolute", "backends:\n  dr: {}\n");
  const double chained =
      ate("chained", "backends:\n  dr:\n    heading: increments\n");
  EXPECT_LT(absolute, 0.3 * chained)
      << "absolute " << absolute << " chained " << chained;
  EXPECT_LT(absolute, 0.1);
  ExpectConfigRefused(
      data, "dr", base, "backends:\n  dr:\n    heading: sideways\n",
      (base / "bad.yaml").string() + ":3: field 'backends.dr.heading'");
  fs::remove_all(base);
}

TEST(RunCommand, EkfRefusesBadOptions) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_ekfdelay_" + std::to_string(::getpid()));
  const std::string data = SimulateHarborFls(
      base, "duration_s: 30\nsensors:\n  multibeam: {enabled: false}\n");
  ASSERT_FALSE(data.empty());
  // >= 0, or -1 for the per-sensor default.
  ExpectConfigRefused(
      data, "ekf", base, "backends:\n  ekf:\n    map_delay_s: -3\n",
      (base / "bad.yaml").string() + ":3: field 'backends.ekf.map_delay_s'");
  EXPECT_TRUE(RunWithConfig(data, "ekf", base, "ok",
                            "backends:\n  ekf:\n    map_delay_s: -1\n")
                  .contains("ate_rmse_m"));
  // A gyro bias state needs the chained heading: the absolute one replaces it.
  ExpectConfigRefused(data, "ekf", base,
                      "backends:\n  ekf:\n    gyro_bias_std_degph: 20\n",
                      (base / "bad.yaml").string() +
                          ":3: field 'backends.ekf.gyro_bias_std_degph'");
  ExpectConfigRefused(data, "ekf", base,
                      "backends:\n  ekf:\n    heading: increments\n    "
                      "gyro_bias_std_degph: -1\n",
                      "field 'backends.ekf.gyro_bias_std_degph'");
  ExpectConfigRefused(
      data, "ekf", base, "backends:\n  ekf:\n    window_min_m: -2\n",
      (base / "bad.yaml").string() + ":3: field 'backends.ekf.window_min_m'");
  // The same rule in the delayed-state EKF, and in the constraints frontend.
  ExpectConfigRefused(
      data, "ekf-delayed", base,
      "backends:\n  ekf-delayed:\n    gyro_bias_std_degph: 20\n",
      (base / "bad.yaml").string() +
          ":3: field 'backends.ekf-delayed.gyro_bias_std_degph'");
  const std::string lc_cfg = (base / "lc.yaml").string();
  std::ofstream(lc_cfg)
      << "loop_closure:\n  heading: absolute\n  gyro_bias_std_degph: 20\n";
  const Ran lc = Sh("constraints --dataset " + data + " --out " +
                    (base / "lc.csv").string() + " --config " + lc_cfg);
  EXPECT_EQ(lc.code, 2) << lc.out;
  EXPECT_NE(
      lc.out.find(lc_cfg + ":3: field 'loop_closure.gyro_bias_std_degph'"),
      std::string::npos)
      << lc.out;
  EXPECT_FALSE(fs::exists(base / "lc.csv"));
  // constraints takes a whole run config (tools/configs/gyro-heading.yaml has
  // backends too), but no unknown key.
  const Ran shipped =
      Sh("constraints --dataset " + data + " --out " +
         (base / "lc.csv").string() + " --config " +
         std::string(AUVSLAM_SOURCE_DIR) + "/tools/configs/gyro-heading.yaml");
  EXPECT_EQ(shipped.code, 0) << shipped.out;
  EXPECT_TRUE(fs::exists(base / "lc.csv"));
  std::ofstream(lc_cfg) << "loop_closure: {heading: increments}\nbackend: {}\n";
  const Ran unknown = Sh("constraints --dataset " + data + " --out " +
                         (base / "lc2.csv").string() + " --config " + lc_cfg);
  EXPECT_EQ(unknown.code, 2) << unknown.out;
  EXPECT_NE(unknown.out.find(lc_cfg + ":2: field 'backend'"), std::string::npos)
      << unknown.out;
  EXPECT_FALSE(fs::exists(base / "lc2.csv"));
  fs::remove_all(base);
}

// Mu et al. 2022's IMU heading "will diverge with time" (§2): a 100 deg/h gyro
// bias on a 360 s harbour mission (the true bias of seed 1 is about
// 93 deg/h). With the yaw-rate bias state the scan matches estimate the
// bias, and ekf ends well below both DR and the chained-heading ekf without
// the state at the same map delay (0.15 m against 3.35 m and 2.32 m when
// written).
TEST(RunCommand, EkfEstimatesAGyroBias) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_ekfgyro_" + std::to_string(::getpid()));
  const std::string data = SimulateHarborFls(
      base,
      "duration_s: 360\nsensors:\n  multibeam: {enabled: false}\n"
      "  attitude: {gyro_bias_std_degph: 100}\n");
  ASSERT_FALSE(data.empty());
  const double dr = RunWithConfig(data, "dr", base, "dr",
                                  "backends:\n  dr: {}\n")["ate_rmse_m"]
                        .get<double>();
  const double without =
      RunWithConfig(
          data, "ekf", base, "without",
          "backends:\n  ekf: {heading: increments, map_delay_s: 15}\n")
          ["ate_rmse_m"]
              .get<double>();
  // With the state, the map delay defaults to 15 s (and the window floor to 1.5
  // m).
  const nlohmann::json with = RunWithConfig(
      data, "ekf", base, "with",
      "backends:\n  ekf: {heading: increments, gyro_bias_std_degph: 100}\n");
  const double ate = with["ate_rmse_m"].get<double>();
  EXPECT_LT(ate, 0.5 * dr) << "dr " << dr << " ekf " << ate;
  EXPECT_LT(ate, 0.5 * without) << "without the bias state " << without;
  EXPECT_GT(with["gyro_bias_final_degph"].get<double>(),
            20);  // the sign and the order of the true 93 deg/h
  EXPECT_LT(with["gyro_bias_final_degph"].get<double>(), 200);
  // The matches relative to the keyframes whose scans they hit (a keyframe
  // every 5 s of the 360 s mission): every match finds its keyframe, the
  // bias is still estimated, and the pose covariance now carries the map's
  // placement error, so the final horizontal std is well above the one
  // relative to the map (when written: 0.045 m against 0.018 m; ATE 0.25 m
  // against 0.15 m).
  const nlohmann::json kf = RunWithConfig(
      data, "ekf", base, "keyframe",
      "backends:\n  ekf: {heading: increments, gyro_bias_std_degph: 100, "
      "match_update: keyframe}\n");
  EXPECT_LT(kf["ate_rmse_m"].get<double>(), 0.5 * dr);
  EXPECT_NEAR(kf["keyframes"].get<double>(), 72, 8);
  EXPECT_EQ(kf["scan_matches_unanchored"].get<double>(), 0);
  EXPECT_GT(kf["scan_matches_used"].get<double>(), 500);
  EXPECT_GT(kf["gyro_bias_final_degph"].get<double>(), 20);
  EXPECT_LT(kf["gyro_bias_final_degph"].get<double>(), 200);
  auto final_std = [&](const std::string& run) {
    std::ifstream in(base / run / "covariance.csv");
    std::string line, last;
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    std::vector<double> v;
    std::stringstream ss(last);
    for (std::string f; std::getline(ss, f, ',');) v.push_back(std::stod(f));
    return v.size() > 7 ? std::sqrt(v[1] + v[7]) : 0.0;  // c11 + c22
  };
  EXPECT_GT(final_std("keyframe"), 1.5 * final_std("with"));
  fs::remove_all(base);
}

// The same gyro-integrated heading, for the constraint-driven backends:
// the constraints frontend with the gyro-bias DR prior finds the revisits,
// and both the smoother (without heading factors, which would pin it to
// the drifting heading) and the delayed-state EKF with its own bias state
// use them to get well below DR (when written: DR 3.35 m, posegraph
// 0.99 m, ekf-delayed 1.91 m with 84 constraints used). Without the bias
// state the delayed-state EKF's gate, trusting the chained heading, rejects
// them all (3.33 m).
TEST(RunCommand, ConstraintBackendsCorrectAGyroHeading) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_lcgyro_" + std::to_string(::getpid()));
  const std::string data = SimulateHarborFls(
      base,
      "duration_s: 360\nsensors:\n  multibeam: {enabled: false}\n"
      "  attitude: {gyro_bias_std_degph: 100}\n");
  ASSERT_FALSE(data.empty());
  const std::string lc_cfg = (base / "lc.yaml").string(),
                    lc = (base / "lc.csv").string();
  std::ofstream(lc_cfg) << "loop_closure: {heading: increments, "
                           "gyro_bias_std_degph: 100, population: 40}\n";
  const Ran r = Sh("constraints --quiet --dataset " + data + " --out " + lc +
                   " --config " + lc_cfg);
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json lcs = nlohmann::json::parse(r.out);
  EXPECT_GE(lcs["constraints"].get<int>(), 20);
  EXPECT_GE(lcs["precision"].get<double>(), 0.85);
  auto run = [&](const std::string& backend, const std::string& name,
                 const std::string& yaml) {
    return RunWithConfig(data, backend, base, name, yaml,
                         "--constraints " + lc);
  };
  const double dr = RunWithConfig(data, "dr", base, "dr",
                                  "backends:\n  dr: {}\n")["ate_rmse_m"]
                        .get<double>();
  const nlohmann::json pg =
      run("posegraph", "pg", "backends:\n  posegraph: {use_heading: false}\n");
  const nlohmann::json ed = run("ekf-delayed", "ed",
                                "backends:\n  ekf-delayed: {heading: "
                                "increments, gyro_bias_std_degph: 100}\n");
  const nlohmann::json ed0 =
      run("ekf-delayed", "ed0",
          "backends:\n  ekf-delayed: {heading: increments}\n");
  EXPECT_LT(pg["ate_rmse_m"].get<double>(), 0.5 * dr) << "dr " << dr;
  // A filter: its first lap, before any revisit, stays as DR had it.
  EXPECT_LT(ed["ate_rmse_m"].get<double>(), 0.7 * dr) << "dr " << dr;
  EXPECT_LT(ed["ate_rmse_m"].get<double>(),
            0.7 * ed0["ate_rmse_m"].get<double>());
  EXPECT_GT(ed["gyro_bias_final_degph"].get<double>(),
            20);  // the true 93 deg/h, in sign and order
  EXPECT_LT(ed["gyro_bias_final_degph"].get<double>(), 200);
  EXPECT_GT(ed["loop_closures_used"].get<double>(),
            20 + 2 * ed0["loop_closures_used"].get<double>());
  // The shipped run config for such a heading sets these options.
  const std::string shipped =
      std::string(AUVSLAM_SOURCE_DIR) + "/tools/configs/gyro-heading.yaml";
  for (const char* backend : {"ekf", "ekf-delayed", "posegraph"}) {
    const Ran p =
        Sh("run --dataset " + data + " --backend " + backend + " --out " +
           (base / "p").string() + " --print-config --config " + shipped);
    EXPECT_EQ(p.code, 0) << p.out;
    EXPECT_NE(p.out.find(std::string(backend) == "posegraph"
                             ? "use_heading: false"
                             : "gyro_bias_std_degph: 100"),
              std::string::npos)
        << p.out;
  }
  fs::remove_all(base);
}

// Seed 1 of a scenario with the slowly varying sensor errors of
// datasets/sim/configs/realistic-errors.yaml: with white noise alone, dead
// reckoning with the absolute heading stays within centimetres, and no
// backend can (or should) beat it. A further scenario overlay and each run's
// config are optional YAML texts.
class SimRuns {
 public:
  explicit SimRuns(const std::string& name,
                   const std::string& scenario = "bathy-survey",
                   const std::string& overlay = "")
      : base_(fs::temp_directory_path() /
              (name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(base_);
    fs::create_directories(base_);
    std::string extra;
    if (!overlay.empty()) {
      std::ofstream(base_ / "overlay.yaml") << overlay;
      extra = " --config " + (base_ / "overlay.yaml").string();
    }
    ok_ = Sh("simulate --scenario " + scenario + " --seed 1 --config " +
             std::string(AUVSLAM_SOURCE_DIR) +
             "/datasets/sim/configs/realistic-errors.yaml" + extra + " --out " +
             (base_ / "bathy").string())
              .code == 0;
  }
  ~SimRuns() { fs::remove_all(base_); }
  bool ok() const { return ok_; }
  nlohmann::json Metrics(const std::string& backend, int threads,
                         const std::string& config = "") const {
    const std::string out = Out(backend, threads);
    std::string extra;
    if (!config.empty()) {
      const fs::path file = base_ / (backend + "_run.yaml");
      std::ofstream(file) << config;
      extra = " --config " + file.string();
    }
    const Ran r = Sh("run --dataset " + (base_ / "bathy").string() +
                     " --backend " + backend + extra + " --threads " +
                     std::to_string(threads) + " --out " + out);
    EXPECT_EQ(r.code, 0) << r.out;
    std::ifstream in(out + "/metrics.json");
    return nlohmann::json::parse(in);
  }
  std::string Trajectory(const std::string& backend, int threads) const {
    std::ifstream in(Out(backend, threads) + "/trajectory.tum");
    return std::string((std::istreambuf_iterator<char>(in)),
                       std::istreambuf_iterator<char>());
  }

 private:
  std::string Out(const std::string& backend, int threads) const {
    return (base_ / (backend + std::to_string(threads))).string();
  }
  fs::path base_;
  bool ok_ = false;
};

// BPSLAM grid on the bathy-survey with realistic errors (seed 1): closer to
// the truth than dead reckoning, a map at least as self-consistent, and the
// same result whatever the number of threads. (Against dead reckoning with
// the absolute heading and depth, the gain on this 10-minute survey is small:
// docs/BENCHMARKS.md, "Rao-Blackwellized particle filters".)
TEST(RunCommand, RbpfGridBeatsDeadReckoningOnTheBathySurvey) {
  const SimRuns runs("auvslam_rbpf");
  ASSERT_TRUE(runs.ok());
  const nlohmann::json dr = runs.Metrics("dr", 1),
                       pf1 = runs.Metrics("rbpf-grid", 1),
                       pf2 = runs.Metrics("rbpf-grid", 2);
  // Seed 1: ATE 0.86x, SE(2)-aligned 0.82x, registration 1.0x DR's (which
  // is already at the ground truth's 0.15 m).
  EXPECT_LT(pf1["ate_rmse_m"].get<double>(), dr["ate_rmse_m"].get<double>());
  EXPECT_LT(pf1["ate_rmse_se2_m"].get<double>(),
            dr["ate_rmse_se2_m"].get<double>());
  EXPECT_LT(pf1["registration_error_m"].get<double>(),
            1.05 * dr["registration_error_m"].get<double>());
  EXPECT_GT(pf1["resamplings"].get<double>(), 0);
  // Thread-count independence: identical trajectories.
  const std::string ta = runs.Trajectory("rbpf-grid", 1);
  EXPECT_FALSE(ta.empty());
  EXPECT_EQ(ta, runs.Trajectory("rbpf-grid", 2));
  EXPECT_EQ(pf1["ate_rmse_m"], pf2["ate_rmse_m"]);
}

// A run past its memory budget stops, writes what it has (a consistent
// set of files, metrics.json "partial": true) to OUT.partial, never to
// OUT, and exits 1 naming the budget; within budget nothing changes.
TEST(RunCommand, MemoryBudgetStopsARunWithPartialOutputs) {
  const std::string sample =
      std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey";
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_mem_" + std::to_string(::getpid()));
  fs::remove_all(base);
  const std::string run =
      "run --dataset " + sample + " --backend rbpf-occ --out ";
  Ran r = Sh(run + (base / "full").string() + " --max-memory-mb 100000");
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream fin(base / "full" / "metrics.json");
  const nlohmann::json full = nlohmann::json::parse(fin);
  EXPECT_FALSE(full.contains("partial"));
  const double budget = 0.7 * full["peak_rss_run_mb"].get<double>();
  const fs::path out = base / "small";
  r = Sh(run + out.string() + " --max-memory-mb " + std::to_string(budget));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("memory budget"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("small.partial"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  std::ifstream pin(base / "small.partial" / "metrics.json");
  const nlohmann::json part = nlohmann::json::parse(pin);
  EXPECT_TRUE(part["partial"].get<bool>());
  EXPECT_GT(part["poses"].get<double>(), 0);
  EXPECT_LT(part["poses"].get<double>(), full["poses"].get<double>());
  EXPECT_TRUE(fs::exists(base / "small.partial" / "trajectory.tum"));
  fs::remove_all(base);
}

// Seed 1 of `scenario` with the overlay `overlay_yaml`, simulated into a
// fresh directory (removed at the end); Run writes a config with
// `backends: {BACKEND: {OPTS}}`, runs the backend on it and returns its
// metrics.json.
class OverlaySurvey {
 public:
  OverlaySurvey(const std::string& name, const std::string& scenario,
                const std::string& overlay_yaml)
      : base_(fs::temp_directory_path() /
              (name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(base_);
    fs::create_directories(base_);
    std::ofstream(base_ / "overlay.yaml") << overlay_yaml;
    ok_ = Sh("simulate --scenario " + scenario + " --seed 1 --config " +
             (base_ / "overlay.yaml").string() + " --out " + data())
              .code == 0;
  }
  ~OverlaySurvey() { fs::remove_all(base_); }
  bool ok() const { return ok_; }
  const fs::path& dir() const { return base_; }
  std::string data() const { return (base_ / "data").string(); }
  std::string Out(const std::string& name) const {
    return (base_ / name).string();
  }
  nlohmann::json Run(const std::string& name, const std::string& backend,
                     const std::string& opts,
                     const std::string& extra_args = "") const {
    const fs::path cfg = base_ / (name + ".yaml");
    std::ofstream(cfg) << "backends: {" << backend << ": {" << opts << "}}\n";
    const Ran r =
        Sh("run --dataset " + data() + " --backend " + backend + " --config " +
           cfg.string() + extra_args + " --out " + Out(name));
    EXPECT_EQ(r.code, 0) << r.out;
    std::ifstream in(Out(name) + "/metrics.json");
    return nlohmann::json::parse(in);
  }

 private:
  fs::path base_;
  bool ok_ = false;
};

// Exact constraints from a dataset's ground truth: every `step_s` from
// `first_s` on, the displacement over `span_s` in the frame of the heading
// at its start and the heading change, with a `std_m` horizontal std (0.01
// on the angles).
bool TruthConstraints(const std::string& data, double first_s, double span_s,
                      double step_s, double std_m,
                      std::vector<LoopConstraint>* cs) {
  std::vector<StampedPose> truth;
  if (!ReadTum(data + "/groundtruth.tum", &truth).ok() || truth.empty())
    return false;
  auto at = [&](double t) {
    return *std::lower_bound(
        truth.begin(), truth.end(), t,
        [](const StampedPose& p, double x) { return p.t.seconds() < x; });
  };
  for (double t = first_s; t + span_s < truth.back().t.seconds(); t += step_s) {
    const StampedPose a = at(t), b = at(t + span_s);
    const double yaw0 =
        RollPitchYawFromQuaternion(Eigen::Quaterniond(a.pose.rotation()))(2);
    const double yaw1 =
        RollPitchYawFromQuaternion(Eigen::Quaterniond(b.pose.rotation()))(2);
    LoopConstraint c;
    c.t_from = a.t;
    c.t_to = b.t;
    c.relative.head<2>() =
        Eigen::Rotation2Dd(-yaw0) *
        (b.pose.translation() - a.pose.translation()).head<2>();
    c.relative(5) = WrapAngle(yaw1 - yaw0);
    c.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
    c.covariance.topLeftCorner<3, 3>() =
        Eigen::Matrix3d::Identity() * std_m * std_m;
    cs->push_back(c);
  }
  return !cs->empty();
}

// A 5-minute bathy-survey whose heading sensor reads 2 deg too much: with
// per-particle heading errors (prior std 2 deg, tempered weights) every
// particle-cloud snapshot contains the truth (squared Mahalanobis distance
// of the truth from the cloud below the 99.9 % chi-square quantile, 2 dof),
// while the cloud without them sits far from it. rbpf-traj refuses the
// heading errors (its GP training cannot rotate logged soundings).
TEST(RunCommand, RbpfGridCloudCoversAnInjectedHeadingBias) {
  const OverlaySurvey survey("auvslam_bias", "bathy-survey",
                             "mission: {duration_s: 300}\n"
                             "sensors: {attitude: {heading_bias_deg: 2}}\n");
  ASSERT_TRUE(survey.ok());
  auto worst_d2 = [&](const std::string& name, const std::string& opts) {
    survey.Run(name, "rbpf-grid", opts);
    std::ifstream in(survey.Out(name) + "/report_data.json");
    const nlohmann::json d = nlohmann::json::parse(in);
    double worst = 0;
    int snapshots = 0;
    for (const auto& c : d["clouds"]) {
      if (c["t"].get<double>() <= 0) continue;
      EXPECT_TRUE(c["from_truth"].get<bool>());
      Eigen::Vector2d m = Eigen::Vector2d::Zero();
      std::vector<Eigen::Vector2d> o;
      for (const auto& p : c["offsets"])
        o.emplace_back(p[0].get<double>(), p[1].get<double>()), m += o.back();
      m /= o.size();
      Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
      for (const auto& x : o) C += (x - m) * (x - m).transpose();
      C /= o.size() - 1;
      worst = std::max(worst, m.dot(C.ldlt().solve(m)));
      ++snapshots;
    }
    EXPECT_GE(snapshots, 2);
    return worst;
  };
  EXPECT_LT(worst_d2("states",
                     "heading_bias_std_deg: 2, "
                     "likelihood_exponent: 0.02"),
            13.8);
  EXPECT_GT(worst_d2("none", "likelihood_exponent: 0.02"), 100);
  std::ofstream(survey.dir() / "traj.yaml")
      << "backends: {rbpf-traj: {heading_bias_std_deg: 1}}\n";
  const Ran traj = Sh(
      "run --dataset " + survey.data() + " --backend rbpf-traj --config " +
      (survey.dir() / "traj.yaml").string() + " --out " + survey.Out("traj"));
  EXPECT_EQ(traj.code, 2);
  EXPECT_NE(traj.out.find("heading_bias_std_deg"), std::string::npos)
      << traj.out;
  EXPECT_FALSE(fs::exists(survey.Out("traj") + "/metrics.json"));
}

// rbpf-grid with `fix_update: kernel` (each particle a Gaussian kernel with
// the shared covariance of a filter whose states are the navigation
// errors): on a USBL-aided survey whose heading reads 1 deg too much, the
// fixes move the kernels' error means to the bias (within 3 sigma of the
// kernel's own std, which the fixes shrink well below the 1.5 deg prior),
// the reported covariance covers the error (NEES of a consistent estimate:
// 2), and the trajectory is far better than dead reckoning's. Without
// navigation errors there is no kernel: refused with the key, nothing
// written.
TEST(RunCommand, RbpfGridKernelsEstimateAHeadingBiasFromFixes) {
  const OverlaySurvey survey("auvslam_kernel", "butts-survey",
                             "mission: {duration_s: 900}\n"
                             "sensors: {attitude: {heading_bias_deg: 1}}\n");
  ASSERT_TRUE(survey.ok());
  const nlohmann::json dr = survey.Run("dr", "dr", "");
  const nlohmann::json k =
      survey.Run("kernel", "rbpf-grid",
                 "particles: 30, heading_bias_std_deg: 1.5, use_fixes: true, "
                 "fix_update: kernel, likelihood_exponent: 0.02");
  const double bias = k["estimated_heading_bias_deg"].get<double>(),
               std = k["estimated_heading_bias_std_deg"].get<double>();
  EXPECT_LT(std, 0.3);
  EXPECT_NEAR(bias, 1.0, 3 * std);
  EXPECT_LT(k["nees_mean"].get<double>(), 6.0);
  EXPECT_LT(k["ate_rmse_m"].get<double>(),
            0.3 * dr["ate_rmse_m"].get<double>());
  std::ofstream(survey.dir() / "bad.yaml")
      << "backends: {rbpf-grid: {use_fixes: true, fix_update: kernel}}\n";
  const Ran bad =
      Sh("run --dataset " + survey.data() + " --backend rbpf-grid --config " +
         (survey.dir() / "bad.yaml").string() + " --out " + survey.Out("bad"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("fix_update"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(survey.Out("bad")));
}

// rbpf-grid's kernels with the LBL beacons' errors as shared states (their
// means per particle) on a 20-minute tag-survey, whose beacons stand 2 m
// (per axis) from their surveyed positions and whose ranges carry a
// slowly varying error: the kernels stay consistent (NEES below the band's
// top for 2 dof over the run) where the kernels that take the ranges as
// white are overconfident, and track the truth more closely. The beacon
// and DVL velocity states are kernel states: without fix_update: kernel
// they are refused with the key, nothing written.
TEST(RunCommand, RbpfGridKernelBeaconStatesKeepBiasedRangesConsistent) {
  const OverlaySurvey survey("auvslam_kernel_lbl", "tag-survey",
                             "mission: {duration_s: 1200}\n");
  ASSERT_TRUE(survey.ok());
  const std::string kernel =
      "particles: 30, heading_bias_std_deg: 0.58, "
      "compass_deviation_std_deg: 0.5, dvl_scale_std: 0.004, "
      "use_fixes: true, fix_update: kernel, likelihood_exponent: 0.02";
  const nlohmann::json white = survey.Run("white", "rbpf-grid", kernel);
  const nlohmann::json states = survey.Run(
      "states", "rbpf-grid",
      kernel + ", beacon_position_std_m: 2, beacon_range_gm_std_m: 1, "
               "beacon_range_gm_tau_s: 900");
  EXPECT_LT(states["nees_mean"].get<double>(), 6.0);
  EXPECT_GT(white["nees_mean"].get<double>(),
            3 * states["nees_mean"].get<double>());
  EXPECT_LT(states["ate_rmse_m"].get<double>(),
            white["ate_rmse_m"].get<double>());
  std::ofstream(survey.dir() / "bad.yaml")
      << "backends: {rbpf-grid: {heading_bias_std_deg: 1, dvl_gm_std_mps: "
         "0.003}}\n";
  const Ran bad =
      Sh("run --dataset " + survey.data() + " --backend rbpf-grid --config " +
         (survey.dir() / "bad.yaml").string() + " --out " + survey.Out("bad"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("fix_update"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(survey.Out("bad")));
}

// Loop-closure constraints weight rbpf-grid's particles by their own
// displacement between the constraint's times: on a survey whose DVL reads
// 2 % long, exact constraints (60 s apart, from the ground truth, in the
// frame of the heading at t_from) select the particles whose scale-factor
// draw is right, so the estimated scale comes to the truth and the
// trajectory improves several-fold over the run without them;
// `use_constraints: false` ignores them.
TEST(RunCommand, RbpfGridWeighsParticlesByLoopClosureConstraints) {
  const OverlaySurvey survey("auvslam_rbpfc", "bathy-survey",
                             "mission: {duration_s: 300}\n"
                             "sensors: {dvl: {scale_factor: 0.02}}\n");
  ASSERT_TRUE(survey.ok());
  std::vector<LoopConstraint> cs;
  ASSERT_TRUE(TruthConstraints(survey.data(), 10, 60, 20, 0.05, &cs));
  const std::string csv = (survey.dir() / "truth.csv").string();
  std::ofstream(csv) << ConstraintsToCsv(cs);
  const std::string opts =
      "particles: 50, dvl_scale_std: 0.03, likelihood_exponent: 0.02";
  const nlohmann::json with = survey.Run("with", "rbpf-grid", opts,
                                         " --constraints " + csv),
                       without = survey.Run("without", "rbpf-grid",
                                            opts + ", use_constraints: false",
                                            " --constraints " + csv);
  EXPECT_GE(with["loop_closures_used"].get<double>(), cs.size() - 2.0);
  EXPECT_FALSE(without.contains("loop_closures_used"));
  EXPECT_NEAR(with["estimated_dvl_scale"].get<double>(), 0.02, 0.002);
  EXPECT_LT(with["ate_rmse_m"].get<double>(),
            0.3 * without["ate_rmse_m"].get<double>());
}

// The final particle selection of rbpf-grid (Barkby et al. 2012 §3.8,
// Algorithm 5): `offline` scores the best-weighted candidates by the map
// registration error of their own trajectories and returns the lowest, so
// with one candidate it is the best-weighted particle (`weight`, the same
// bytes), and with eight its trajectory's registration error, which is the
// score it reports, is no larger than the best-weighted particle's; `online`
// scores every particle from the weighting's residual histograms.
TEST(RunCommand, RbpfGridFinalSelectionReturnsTheBestScoredCandidate) {
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_select_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  std::ofstream(base / "short.yaml") << "mission: {duration_s: 300}\n";
  const std::string data = (base / "data").string();
  ASSERT_EQ(Sh("simulate --scenario bathy-survey --seed 1 --config " +
               std::string(AUVSLAM_SOURCE_DIR) +
               "/datasets/sim/configs/realistic-errors.yaml --config " +
               (base / "short.yaml").string() + " --out " + data)
                .code,
            0);
  auto run = [&](const std::string& name, const std::string& opts) {
    const fs::path cfg = base / (name + ".yaml");
    std::ofstream(cfg) << "backends: {rbpf-grid: {particles: 50, " << opts
                       << "}}\n";
    const std::string out = (base / name).string();
    const Ran r = Sh("run --dataset " + data + " --backend rbpf-grid --config " +
                     cfg.string() + " --out " + out);
    EXPECT_EQ(r.code, 0) << r.out;
    std::ifstream in(out + "/metrics.json");
    return nlohmann::json::parse(in);
  };
  auto trajectory = [&](const std::string& name) {
    std::ifstream in(base / name / "trajectory.tum");
    return std::string((std::istreambuf_iterator<char>(in)),
                       std::istreambuf_iterator<char>());
  };
  const nlohmann::json weight = run("weight", "final_selection: weight"),
                       one = run("one", "final_selection: offline, "
                                        "offline_candidates: 1"),
                       eight = run("eight", "final_selection: offline"),
                       online = run("online", "final_selection: online");
  EXPECT_FALSE(weight.contains("selection_registration_error_m"));
  EXPECT_EQ(trajectory("one"), trajectory("weight"));
  EXPECT_EQ(one["selected_particle"], weight["selected_particle"]);
  const double reg_weight = weight["registration_error_m"].get<double>(),
               reg_eight = eight["registration_error_m"].get<double>();
  // The selection scores the trajectory it returns (float maps: 1e-6).
  EXPECT_NEAR(eight["selection_registration_error_m"].get<double>(), reg_eight,
              1e-6 * reg_eight);
  EXPECT_LE(reg_eight, reg_weight + 1e-6 * reg_weight);
  // On this survey another candidate wins.
  EXPECT_NE(eight["selected_particle"], weight["selected_particle"]);
  EXPECT_LT(reg_eight, reg_weight);
  const double online_score =
      online["selection_registration_error_m"].get<double>();
  EXPECT_GT(online_score, 0);
  EXPECT_GE(online["selected_particle"].get<double>(), 0);
  EXPECT_LT(online["selected_particle"].get<double>(), 50);
  fs::remove_all(base);
}

// Every backend `run --help` lists (the registry, so a new backend is
// covered by construction) gives the same bytes with 1 and 2 threads and on
// a second run: trajectory, maps, covariances, report data and metrics
// (less wall times and memory). Each runs on every dataset it applies to
// (the bundled sample, a short bathymetric survey with rbpf-grid's heading
// errors and fixes on, a short iceberg survey), at least one. The particle
// filters run with a few dozen particles: enough for two threads to split
// them.
TEST(Determinism, EveryBackendSameBytesWithOneAndTwoThreads) {
  const fs::path base =
      fs::temp_directory_path() / ("auvslam_det_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const Ran help = Sh("run --help");
  const size_t open = help.out.find("--backend TEXT:{");
  ASSERT_NE(open, std::string::npos) << help.out;
  const size_t from = open + 16, close = help.out.find('}', from);
  std::vector<std::string> backends;
  std::stringstream list(help.out.substr(from, close - from));
  for (std::string b; std::getline(list, b, ',');) backends.push_back(b);
  ASSERT_GE(backends.size(), 9u);
  std::ofstream(base / "short.yaml") << "mission: {duration_s: 150}\n";
  ASSERT_EQ(
      Sh("simulate --scenario bathy-survey --seed 3 --config " +
         (base / "short.yaml").string() + " --out " + (base / "bathy").string())
          .code,
      0);
  ASSERT_EQ(
      Sh("simulate --scenario iceberg --seed 3 --config " +
         (base / "short.yaml").string() + " --out " + (base / "ice").string())
          .code,
      0);
  const std::string few =
      "rbpf-traj: {particles: 40}, rbpf-occ: {particles: 10}";
  std::ofstream(base / "sample.yaml")
      << "backends: {rbpf-grid: {particles: 40}, " << few << "}\n";
  std::ofstream(base / "run.yaml")
      << "backends: {rbpf-grid: {particles: 40, heading_bias_std_deg: 0.5, "
         "use_fixes: true, likelihood_exponent: 0.1}, "
      << few << "}\n";
  std::ofstream(base / "ice.yaml")
      << "backends: {rbpf-grid: {particles: 40}, iceberg: {particles: 40}, "
      << few << "}\n";
  const std::vector<std::pair<std::string, std::string>> datasets = {
      {std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey",
       " --config " + (base / "sample.yaml").string()},
      {(base / "bathy").string(), " --config " + (base / "run.yaml").string()},
      {(base / "ice").string(), " --config " + (base / "ice.yaml").string()}};
  auto outputs = [](const fs::path& dir) {
    std::map<std::string, std::string> files;
    for (const auto& f : fs::directory_iterator(dir)) {
      std::ifstream in(f.path());
      std::string text((std::istreambuf_iterator<char>(in)),
                       std::istreambuf_iterator<char>());
      if (f.path().filename() == "metrics.json")
        text = MetricsWithoutTimesAndMemory(text);
      files[f.path().filename().string()] = text;
    }
    return files;
  };
  for (const std::string& b : backends) {
    int ran = 0;
    for (size_t d = 0; d < datasets.size(); ++d) {
      // The iceberg dataset is for the backend that maps in the ice frame.
      if ((b == "iceberg") != (d == 2)) continue;
      std::map<std::string, std::string> first;
      for (const int threads : {1, 2, 2}) {
        const fs::path out =
            base / (b + std::to_string(d) + "_" + std::to_string(threads));
        fs::remove_all(out);
        const Ran r = Sh("run --dataset " + datasets[d].first + " --backend " +
                         b + datasets[d].second + " --threads " +
                         std::to_string(threads) + " --out " + out.string());
        if (r.code != 0) break;  // the backend does not apply here
        const auto files = outputs(out);
        EXPECT_TRUE(files.count("trajectory.tum")) << b;
        if (first.empty()) {
          first = files;
          ++ran;
        } else {
          EXPECT_EQ(files, first) << b << " on " << datasets[d].first;
        }
        fs::remove_all(out);
      }
    }
    EXPECT_GE(ran, 1) << b << " ran on no dataset";
  }
  fs::remove_all(base);
}

// rbpf-traj with 100 particles on the first 300 s of the bathy-survey with
// realistic errors: it fits GPs, raytraces, resamples and stays within reach of
// dead reckoning (on this short survey it does not beat it:
// docs/BENCHMARKS.md). Its independence of the thread count is
// Determinism.EveryBackendSameBytesWithOneAndTwoThreads'.
TEST(RunCommand, RbpfTrajFitsRaytracesAndResamples) {
  const SimRuns runs("auvslam_traj", "bathy-survey",
                     "mission: {duration_s: 300}\n");
  ASSERT_TRUE(runs.ok());
  const nlohmann::json dr = runs.Metrics("dr", 1),
                       pf1 = runs.Metrics("rbpf-traj", 1,
                                          "backends: {rbpf-traj: {particles: "
                                          "100}}\n");
  // Seed 1: registration 1.01x, ATE 1.30x DR's.
  EXPECT_LT(pf1["registration_error_m"].get<double>(),
            1.05 * dr["registration_error_m"].get<double>());
  EXPECT_LT(pf1["ate_rmse_m"].get<double>(),
            2.0 * dr["ate_rmse_m"].get<double>());
  EXPECT_GT(pf1["resamplings"].get<double>(), 0);
  EXPECT_GT(pf1["gp_fits"].get<double>(), 0);
  EXPECT_GT(pf1["raytraced_fraction"].get<double>(), 0.9);
  EXPECT_FALSE(runs.Trajectory("rbpf-traj", 1).empty());
}

// rbpf-occ on harbor-fls with realistic errors: as close to the truth as
// dead reckoning (with the absolute heading and depth it is hard to beat on
// this mission: docs/BENCHMARKS.md), the improved proposal in use, resampling,
// and the same result whatever the number of threads.
TEST(RunCommand,
     RbpfOccKeepsUpWithDeadReckoningOnHarborFlsAndIsThreadIndependent) {
  const SimRuns runs("auvslam_occ", "harbor-fls");
  ASSERT_TRUE(runs.ok());
  const nlohmann::json dr = runs.Metrics("dr", 1),
                       pf1 = runs.Metrics("rbpf-occ", 1);
  runs.Metrics("rbpf-occ", 2);
  // Seed 1: 0.99x DR's ATE, 0.96x its SE(2)-aligned ATE.
  EXPECT_LT(pf1["ate_rmse_m"].get<double>(),
            1.05 * dr["ate_rmse_m"].get<double>());
  EXPECT_LT(pf1["ate_rmse_se2_m"].get<double>(),
            1.05 * dr["ate_rmse_se2_m"].get<double>());
  EXPECT_GT(pf1["resamplings"].get<double>(), 0);
  EXPECT_GT(pf1["improved_proposals"].get<double>(),
            pf1["motion_proposals"].get<double>());
  EXPECT_GT(pf1["map_entries"].get<double>(), 1000);
  const std::string ta = runs.Trajectory("rbpf-occ", 1);
  EXPECT_FALSE(ta.empty());
  EXPECT_EQ(ta, runs.Trajectory("rbpf-occ", 2));
}

// rbpf-occ on real laser scans: the bundled excerpt of the Intel log (41
// scans) with seeded odometry noise; its trajectory is closer to the
// reference than dead reckoning's (SE(2)-aligned: the global heading of a
// laser map is unobservable). Constraints from the reference (60 s apart,
// every 3 s) weight its particles, and the trajectory comes closer to the
// reference, aligned or not.
TEST(RunCommand, RbpfOccOnRealLaserScans) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_occ_intel_" + std::to_string(::getpid()));
  const std::string data = ImportIntelExcerpt(base);
  ASSERT_FALSE(data.empty());
  auto metrics = [&](const std::string& backend, const std::string& name,
                     const std::string& args) {
    const std::string out = (base / name).string();
    const Ran r = Sh("run --dataset " + data + " --backend " + backend + args +
                     " --out " + out);
    EXPECT_EQ(r.code, 0) << r.out;
    std::ifstream in(out + "/metrics.json");
    return nlohmann::json::parse(in);
  };
  const nlohmann::json pf = metrics("rbpf-occ", "occ", "");
  const double dr = metrics("dr", "dr", "")["ate_rmse_se2_m"].get<double>();
  EXPECT_LT(pf["ate_rmse_se2_m"].get<double>(), 0.6 * dr) << "dr " << dr;
  std::vector<LoopConstraint> cs;
  ASSERT_TRUE(TruthConstraints(data, 34, 60, 3, 0.05, &cs));
  const std::string csv = (base / "truth.csv").string();
  std::ofstream(csv) << ConstraintsToCsv(cs);
  // The default motion_noise_scale (-1) is 4 for wheel odometry: the same
  // run as with 4 written out.
  const std::string four = (base / "four.yaml").string();
  std::ofstream(four) << "backends:\n  rbpf-occ: {motion_noise_scale: 4}\n";
  metrics("rbpf-occ", "occ4", " --config " + four);
  auto text = [&](const std::string& run) {
    std::ifstream in(base / run / "trajectory.tum");
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_FALSE(text("occ").empty());
  EXPECT_EQ(text("occ"), text("occ4"));
  // The constraints' effect at the excerpt's stated odometry noise without
  // the odometry error state (the defaults, 4x inflation for wheel odometry
  // and the drift state, leave them little to correct on these 41 scans).
  const std::string stated = (base / "stated.yaml").string();
  std::ofstream(stated)
      << "backends:\n  rbpf-occ: {motion_noise_scale: 1, drift_state: off}\n";
  const nlohmann::json pf1 = metrics("rbpf-occ", "occ1", " --config " + stated);
  const nlohmann::json with = metrics(
      "rbpf-occ", "with", " --config " + stated + " --constraints " + csv);
  EXPECT_GE(with["loop_closures_used"].get<double>(), 0.8 * cs.size());
  EXPECT_LT(with["ate_rmse_m"].get<double>(),
            0.6 * pf1["ate_rmse_m"].get<double>());
  EXPECT_LT(with["ate_rmse_se2_m"].get<double>(),
            0.6 * pf1["ate_rmse_se2_m"].get<double>());
  // A bad option is refused, naming it, with no output.
  ExpectConfigRefused(data, "rbpf-occ", base,
                      "backends:\n  rbpf-occ: {p_hit: 0.3}\n", "p_hit");
  fs::remove_all(base);
}

// A CARMEN log of a synthetic corridor loop (a 24 x 12 m room around a
// 12 x 4 m block, pillars along the walls), driven twice round (about
// 100 m) with 180-beam laser scans and odometry whose heading drifts by
// `drift` rad per metre travelled (plus the importer's white per-step
// noise model, which is also the covariance written). Returns the log.
std::string DriftingCorridorLog(double drift, uint64_t seed) {
  struct Seg {
    Eigen::Vector2d a, b;
  };
  std::vector<Seg> walls;
  auto box = [&](double x0, double y0, double x1, double y1) {
    const Eigen::Vector2d p[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    for (int k = 0; k < 4; ++k) walls.push_back({p[k], p[(k + 1) % 4]});
  };
  box(0, 0, 24, 12);  // the room
  box(6, 4, 18, 8);   // the block the corridor goes round
  for (const auto& c : std::vector<Eigen::Vector2d>{{2.5, 0.2},
                                                    {7.3, 0.2},
                                                    {13.1, 0.2},
                                                    {19.6, 0.2},
                                                    {23.8, 3.7},
                                                    {23.8, 8.9},
                                                    {20.4, 11.8},
                                                    {14.2, 11.8},
                                                    {9.9, 11.8},
                                                    {4.1, 11.8},
                                                    {0.2, 7.5},
                                                    {0.2, 3.1},
                                                    {10.5, 4.2},
                                                    {15.0, 7.8}})
    box(c.x() - 0.2, c.y() - 0.2, c.x() + 0.2, c.y() + 0.2);
  auto cast = [&](const Eigen::Vector2d& o, double a) {
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    double best = 80;
    for (const Seg& s : walls) {
      const Eigen::Vector2d e = s.b - s.a, w = s.a - o;
      const double den = d.x() * e.y() - d.y() * e.x();
      if (std::fabs(den) < 1e-12) continue;
      const double t = (w.x() * e.y() - w.y() * e.x()) / den,
                   u = (w.x() * d.y() - w.y() * d.x()) / den;
      if (t > 0 && u >= 0 && u <= 1) best = std::min(best, t);
    }
    return best;
  };
  // The reference path: straight 0.25 m steps along the corridor's
  // centre line, turning left 90 degrees in place (0.2 rad steps) at the
  // corners.
  std::vector<SE2> path = {SE2(3, 2, 0)};
  for (int lap = 0; lap < 2; ++lap)
    for (const double len : {18.0, 8.0, 18.0, 8.0}) {
      for (int k = 0; k < static_cast<int>(len / 0.25); ++k)
        path.push_back(path.back() * SE2(0.25, 0, 0));
      for (double turned = 0; turned < M_PI / 2 - 1e-9;) {
        const double a = std::min(0.2, M_PI / 2 - turned);
        path.push_back(path.back() * SE2(0, 0, a));
        turned += a;
      }
    }
  Rng rng(seed);
  std::ostringstream log;
  log.precision(9);
  SE2 odo = path[0];
  for (size_t k = 0; k < path.size(); ++k) {
    if (k > 0) {
      const SE2 d = Between(path[k - 1], path[k]);
      const double len = d.translation().norm(), rot = std::fabs(d.yaw());
      const double st = 0.01 + 0.02 * len, sr = 0.2 * M_PI / 180 + 0.02 * rot;
      const double nx = st * rng.Gaussian();
      const double ny = st * rng.Gaussian();
      const double nt = sr * rng.Gaussian();
      odo = odo * SE2(d.x() + nx, d.y() + ny, d.yaw() + nt + drift * len);
    }
    const SE2& x = path[k];
    log << "FLASER 180";
    for (int b = 0; b < 180; ++b)
      log << ' '
          << cast(x.translation(),
                  x.yaw() - M_PI / 2 + (b + 0.5) * M_PI / 180) +
                 0.01 * rng.Gaussian();
    log << ' ' << x.x() << ' ' << x.y() << ' ' << x.yaw() << ' ' << odo.x()
        << ' ' << odo.y() << ' ' << odo.yaw() << ' ' << 0.1 * (k + 1) << " sim "
        << 0.1 * (k + 1) << '\n';
  }
  return log.str();
}

// The per-particle odometry error state on a log with a known heading
// drift (1.15 deg/m, twice the prior std) and correctly stated white
// noise: with the defaults (on one or two threads alike), at the end the
// cloud's drift state covers the injected value (within 3 std, its std
// well below the prior's) and its scale state covers 0; at the stated
// covariance (motion_noise_scale 1,
// where the drift is all the odometry leaves out) the trajectory is much
// closer to the reference with the state than without it (seed 7: 0.035
// against 1.00 m SE(2); dr 4.8 m).
TEST(RunCommand, RbpfOccDriftStateCoversAnInjectedHeadingDrift) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_occ_drift_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const double drift = 0.02;
  std::ofstream(base / "loop.log") << DriftingCorridorLog(drift, 7);
  const std::string data = (base / "data").string();
  ASSERT_EQ(Sh("import --format carmen --in " + (base / "loop.log").string() +
               " --reference flaser --out " + data)
                .code,
            0);
  const nlohmann::json def =
      RunWithConfig(data, "rbpf-occ", base, "def", "", "--threads 1");
  const nlohmann::json def2 =
      RunWithConfig(data, "rbpf-occ", base, "def2", "", "--threads 2");
  auto text = [&](const std::string& run) {
    std::ifstream in(base / run / "trajectory.tum");
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  // The state is per particle: the same bytes on one or two threads.
  EXPECT_FALSE(text("def").empty());
  EXPECT_EQ(text("def"), text("def2"));
  EXPECT_EQ(def["drift_heading_rad_per_m_mean"].get<double>(),
            def2["drift_heading_rad_per_m_mean"].get<double>());
  const double mean = def["drift_heading_rad_per_m_mean"].get<double>(),
               std = def["drift_heading_rad_per_m_std"].get<double>();
  EXPECT_LT(std::fabs(mean - drift), 3 * std) << mean << " +- " << std;
  EXPECT_LT(std, 0.3 * 0.01) << "the prior std is 0.01 rad/m";
  EXPECT_LT(std::fabs(def["drift_scale_mean"].get<double>()),
            3 * def["drift_scale_std"].get<double>());
  const nlohmann::json
      on = RunWithConfig(data, "rbpf-occ", base, "on",
                         "backends:\n  rbpf-occ: {motion_noise_scale: 1}\n"),
      off = RunWithConfig(
          data, "rbpf-occ", base, "off",
          "backends:\n  rbpf-occ: {motion_noise_scale: 1, drift_state: off}\n"),
      dr = RunWithConfig(data, "dr", base, "dr", "");
  EXPECT_FALSE(off.contains("drift_heading_rad_per_m_mean"));
  EXPECT_LT(std::fabs(on["drift_heading_rad_per_m_mean"].get<double>() - drift),
            3 * on["drift_heading_rad_per_m_std"].get<double>());
  const double e_on = on["ate_rmse_se2_m"].get<double>(),
               e_off = off["ate_rmse_se2_m"].get<double>(),
               e_dr = dr["ate_rmse_se2_m"].get<double>();
  EXPECT_LT(e_on, 0.25 * e_off) << "off " << e_off << ", dr " << e_dr;
  EXPECT_LT(def["ate_rmse_se2_m"].get<double>(), 0.05 * e_dr) << "dr " << e_dr;
  fs::remove_all(base);
}

// `ekf` (Mu et al. 2022) on the same real laser scans takes the same
// reference constraints through stochastic cloning: one clone per
// constraint start, nearly all true constraints pass the gate and a false
// one does not, and the trajectory comes closer to the reference, aligned
// or not, with the EKF or the UKF prediction; `use_constraints: false`
// ignores them.
TEST(RunCommand, EkfUsesConstraintsThroughClonedPoses) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_ekf_lc_" + std::to_string(::getpid()));
  const std::string data = ImportIntelExcerpt(base);
  ASSERT_FALSE(data.empty());
  std::vector<LoopConstraint> cs;
  ASSERT_TRUE(TruthConstraints(data, 34, 60, 3, 0.05, &cs));
  // The truth is sparse (gaps up to 8 s), so some constraints share t_from:
  // one clone per distinct start.
  std::set<double> starts;
  for (const LoopConstraint& c : cs) starts.insert(c.t_from.seconds());
  const size_t n_true = cs.size();
  // A false loop (5 m off) for the gate to refuse.
  LoopConstraint bad = cs[cs.size() / 2];
  bad.relative(0) += 5;
  cs.push_back(bad);
  const std::string csv = (base / "truth.csv").string();
  std::ofstream(csv) << ConstraintsToCsv(cs);
  auto metrics = [&](const std::string& name, const std::string& args) {
    const std::string out = (base / name).string();
    const Ran r =
        Sh("run --dataset " + data + " --backend ekf" + args + " --out " + out);
    EXPECT_EQ(r.code, 0) << r.out;
    std::ifstream in(out + "/metrics.json");
    return nlohmann::json::parse(in);
  };
  const nlohmann::json without = metrics("without", "");
  const nlohmann::json with = metrics("with", " --constraints " + csv);
  EXPECT_EQ(with["clones"].get<double>(), static_cast<double>(starts.size()));
  EXPECT_GE(with["loop_closures_used"].get<double>(), 0.8 * n_true);
  EXPECT_GE(with["loop_closures_rejected"].get<double>(), 1);
  EXPECT_EQ(with["loop_closures_unplaced"].get<double>(), 0);
  // Relative constraints cannot undo the drift before their first t_from,
  // so the absolute ATE gains less than the SE(2)-aligned one.
  EXPECT_LT(with["ate_rmse_m"].get<double>(),
            0.85 * without["ate_rmse_m"].get<double>());
  EXPECT_LT(with["ate_rmse_se2_m"].get<double>(),
            0.7 * without["ate_rmse_se2_m"].get<double>());
  EXPECT_FALSE(without.contains("loop_closures_used"));
  // The same through the unscented prediction (the clones' correlations by
  // statistical linear regression), end to end.
  const std::string ukf = (base / "ukf.yaml").string();
  std::ofstream(ukf) << "backends:\n  ekf: {filter: ukf}\n";
  const nlohmann::json ukf_without = metrics("ukf-without", " --config " + ukf);
  const nlohmann::json ukf_with =
      metrics("ukf-with", " --constraints " + csv + " --config " + ukf);
  EXPECT_GE(ukf_with["loop_closures_used"].get<double>(), 0.8 * n_true);
  EXPECT_LT(ukf_with["ate_rmse_se2_m"].get<double>(),
            0.7 * ukf_without["ate_rmse_se2_m"].get<double>());
  EXPECT_LT(ukf_without["ate_rmse_m"].get<double>(),
            3 * without["ate_rmse_m"].get<double>());  // the UKF tracks too
  // One from the start pose (the first reference pose), which the filter
  // holds exactly: used without a clone (the frontend has no increment
  // ending at the start to clone).
  std::vector<LoopConstraint> first;
  ASSERT_TRUE(TruthConstraints(data, 0, 60, 1e9, 0.05, &first));
  ASSERT_EQ(first.size(), 1u);
  const std::string first_csv = (base / "first.csv").string();
  std::ofstream(first_csv) << ConstraintsToCsv(first);
  const nlohmann::json from_start =
      metrics("from-start", " --constraints " + first_csv);
  EXPECT_EQ(from_start["loop_closures_used"].get<double>(), 1);
  EXPECT_EQ(from_start["loop_closures_unplaced"].get<double>(), 0);
  EXPECT_EQ(from_start["clones"].get<double>(), 0);
  const std::string cfg = (base / "off.yaml").string();
  std::ofstream(cfg) << "backends:\n  ekf: {use_constraints: false}\n";
  const nlohmann::json off =
      metrics("off", " --constraints " + csv + " --config " + cfg);
  EXPECT_FALSE(off.contains("clones"));
  EXPECT_FALSE(off.contains("loop_closures_used"));
  fs::remove_all(base);
}

// `run --print-config` prints the effective run config (defaults + --config)
// for every backend; fed back as --config it reproduces itself, and a bad
// key is refused by name.
TEST(RunCommand, PrintConfigRoundTripsForEveryBackend) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_printcfg_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  for (const char* backend :
       {"dr", "fused-dr", "posegraph", "ekf", "ekf-delayed", "ekf-landmarks",
        "rbpf-grid", "rbpf-traj", "rbpf-occ"}) {
    const Ran first = Sh(std::string("run --backend ") + backend +
                         " --print-config --seed 7");
    ASSERT_EQ(first.code, 0) << backend << ": " << first.out;
    EXPECT_NE(first.out.find("seed: 7"), std::string::npos) << first.out;
    EXPECT_NE(first.out.find(std::string("  ") + backend + ":"),
              std::string::npos)
        << first.out;
    const std::string cfg = (base / (std::string(backend) + ".yaml")).string();
    std::ofstream(cfg) << first.out;
    const Ran again = Sh(std::string("run --backend ") + backend +
                         " --print-config --config " + cfg);
    ASSERT_EQ(again.code, 0) << backend << ": " << again.out;
    EXPECT_EQ(again.out, first.out) << backend;
  }
  const std::string cfg = (base / "set.yaml").string();
  std::ofstream(cfg) << "backends:\n  rbpf-occ: {particles: 12}\n";
  EXPECT_NE(Sh("run --backend rbpf-occ --print-config --config " + cfg)
                .out.find("particles: 12"),
            std::string::npos);
  std::ofstream(cfg) << "backends:\n  rbpf-occ: {particle: 12}\n";
  const Ran bad = Sh("run --backend rbpf-occ --print-config --config " + cfg);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("particle"), std::string::npos) << bad.out;
  fs::remove_all(base);
}

// A prior map (Barkby et al. 2012 §3.3) lets the filter localize on a first
// pass that never revisits anything: the map.asc of an earlier run over the
// same terrain enters the log first, so the particles are weighted from the
// first pings; without it a single line gives nothing to weight against.
TEST(RunCommand, RbpfTrajLocalizesOnAPriorMap) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_prior_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string full = (base / "full").string(),
                    line = (base / "line").string();
  // Two missions over the same terrain (no seeded fractal detail), with
  // their own sensor noise: a full survey, whose map becomes the prior, and
  // 120 s of the first line.
  std::ofstream((base / "full.yaml").string())
      << "terrain: {fractal_amplitude_m: 0}\n";
  ASSERT_EQ(Sh("simulate --scenario bathy-survey --seed 1 --config " +
               (base / "full.yaml").string() + " --out " + full)
                .code,
            0);
  std::ofstream((base / "line.yaml").string())
      << "terrain: {fractal_amplitude_m: 0}\nmission: {duration_s: 120}\n";
  ASSERT_EQ(Sh("simulate --scenario bathy-survey --seed 2 --config " +
               (base / "line.yaml").string() + " --out " + line)
                .code,
            0);
  const Ran prior = Sh("run --dataset " + full + " --backend rbpf-grid --out " +
                       (base / "prior").string());
  ASSERT_EQ(prior.code, 0) << prior.out;
  ASSERT_TRUE(fs::exists(base / "prior" / "map.asc"));
  auto run = [&](const std::string& name, const std::string& config) {
    return RunWithConfig(line, "rbpf-traj", base, name, config);
  };
  const nlohmann::json without =
      run("without", "backends:\n  rbpf-traj: {particles: 100}\n");
  const nlohmann::json with =
      run("with", "backends:\n  rbpf-traj: {particles: 100, prior_map: " +
                      (base / "prior" / "map.asc").string() + "}\n");
  EXPECT_EQ(without["weightings"].get<double>(), 0);
  EXPECT_GT(with["weightings"].get<double>(), 10);
  EXPECT_GT(with["resamplings"].get<double>(), 0);
  const Ran dr = Sh("run --dataset " + line + " --backend dr --out " +
                    (base / "dr").string());
  ASSERT_EQ(dr.code, 0);
  std::ifstream in((base / "dr" / "metrics.json").string());
  const nlohmann::json d = nlohmann::json::parse(in);
  EXPECT_LT(with["ate_rmse_m"].get<double>(), d["ate_rmse_m"].get<double>());
  // A prior map that is not a georeferenced grid is refused, naming it.
  std::ofstream((base / "bad.asc").string()) << "1 2\n3 4\n";
  const std::string cfg = (base / "bad.yaml").string();
  std::ofstream(cfg) << "backends:\n  rbpf-traj: {prior_map: " +
                            (base / "bad.asc").string() + "}\n";
  const Ran bad =
      Sh("run --dataset " + line + " --backend rbpf-traj --config " + cfg +
         " --out " + (base / "bad").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("prior_map"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(base / "bad"));
  fs::remove_all(base);
}

// Every shipped run config (tools/configs/*.yaml) reads through the one
// run-config reader, and what it sets arrives in the struct; a typo in a
// copy of it is refused with its file and line. (The simulator's configs,
// datasets/sim/configs/*.yaml, are scenario files: simulator_test.cc.)
TEST(RunConfig, EveryShippedRunConfigLoads) {
  const fs::path dir = fs::path(AUVSLAM_SOURCE_DIR) / "tools" / "configs";
  int loaded = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    RunConfig rc;
    const Status s = LoadRunConfig(entry.path().string(), &rc);
    EXPECT_TRUE(s.ok()) << entry.path() << ": " << s.message();
    ++loaded;
  }
  EXPECT_GE(loaded, 1);
  RunConfig gyro;
  ASSERT_TRUE(LoadRunConfig((dir / "gyro-heading.yaml").string(), &gyro).ok());
  EXPECT_EQ(gyro.loop_closure.heading, "increments");
  EXPECT_EQ(gyro.loop_closure.gyro_bias_std_degph, 100);
  ASSERT_EQ(gyro.backends.size(), 3u);
  EXPECT_EQ(gyro.backends[0].first, "ekf");
  EXPECT_TRUE(gyro.BackendSection("posegraph").Has("use_heading"));
  EXPECT_FALSE(gyro.BackendSection("dr").Has("heading"));

  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_runcfg_" + std::to_string(::getpid()));
  fs::create_directories(base);
  const std::string typo = (base / "typo.yaml").string();
  std::ofstream(typo) << "seed: 2\nbackends:\n  ekf: {heading: increments}\n"
                         "  ekf-delayed: {headin: increments}\n";
  RunConfig rc;
  const Status s = LoadRunConfig(typo, &rc);
  EXPECT_EQ(s.message(),
            typo + ":4: field 'backends.ekf-delayed.headin': unknown key");
  fs::remove_all(base);
}

// One reader, one wording: a bad run config gets the same refusal (exit 2,
// "file:line: field 'path.key': message", nothing written) from run,
// compare, constraints and sweep (its base config, and a point whose
// parameter makes the config bad).
TEST(RunConfig, EveryCommandRefusesABadConfigAlike) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_samecfg_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string data =
      std::string(AUVSLAM_SOURCE_DIR) + "/datasets/samples/mini-survey";
  const std::string out = (base / "out").string();
  // The message after "auvslam COMMAND: ", first line.
  auto refusal = [&](const std::string& command, const std::string& args) {
    const Ran r = Sh(command + " " + args);
    EXPECT_EQ(r.code, 2) << command << ": " << r.out;
    EXPECT_FALSE(fs::exists(out)) << command;
    const std::string prefix = "auvslam " + command + ": ";
    const size_t at = r.out.find(prefix);
    if (at == std::string::npos) return r.out;
    const size_t from = at + prefix.size();
    return r.out.substr(from, r.out.find('\n', from) - from);
  };
  struct Case {
    std::string yaml, error;  // error: after "FILE:"
  };
  const std::vector<Case> cases = {
      {"seed: 1\nfrontend:\n  keyframe_interval_s: -1\n",
       "3: field 'frontend.keyframe_interval_s': must be > 0"},
      {"backends:\n  ekf: {gyro_bias_std_degph: 20}\n",
       "2: field 'backends.ekf.gyro_bias_std_degph': a gyro bias state needs "
       "heading: increments (an absolute heading replaces the chained one)"},
      {"backends:\n  ekf-landmarks:\n    association: nearest\n",
       "3: field 'backends.ekf-landmarks.association': must be id, nn or "
       "jcbb"},
      {"loop_closure: {heading: increments}\nbackends:\n  nope: {}\n",
       "3: field 'backends.nope': unknown backend"},
      {"registration: {cell_m: 1}\nfrontends: {}\n",
       "2: field 'frontends': unknown key"}};
  const std::string cfg = (base / "bad.yaml").string();
  for (const Case& c : cases) {
    std::ofstream(cfg) << c.yaml;
    const std::string want = cfg + ":" + c.error;
    EXPECT_EQ(refusal("run", "--dataset " + data + " --backend dr --config " +
                                 cfg + " --out " + out),
              want);
    EXPECT_EQ(
        refusal("compare", "--dataset " + data + " --backends dr --config " +
                               cfg + " --out " + out),
        want);
    EXPECT_EQ(refusal("constraints", "--dataset " + data + " --config " + cfg +
                                         " --out " + out),
              want);
    std::ofstream(base / "plan.yaml")
        << "dataset: " << data << "\nbackends: [dr]\nconfig: bad.yaml\n";
    EXPECT_EQ(refusal("sweep", "--plan " + (base / "plan.yaml").string() +
                                   " --out " + out),
              want);
  }
  // A sweep point whose parameter makes the run config bad: the same
  // field and message, in the point's config.
  std::ofstream(base / "plan.yaml")
      << "dataset: " << data
      << "\nbackends: [dr]\nparameters:\n  frontend.keyframe_interval_s: "
         "[1, -1]\n";
  const std::string point = refusal(
      "sweep", "--plan " + (base / "plan.yaml").string() + " --out " + out);
  EXPECT_NE(point.find("point p001"), std::string::npos) << point;
  EXPECT_NE(point.find("p001/config.yaml:"), std::string::npos) << point;
  EXPECT_NE(point.find(": field 'frontend.keyframe_interval_s': must be > 0"),
            std::string::npos)
      << point;
  fs::remove_all(base);
}

}  // namespace
}  // namespace auvslam
