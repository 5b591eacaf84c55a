// The pipeline with loop-closure constraints: the same constraints file is
// consumed by the backends; the smoother uses it, dead reckoning ignores it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "datasets/importers/importers.h"
#include "backend/posegraph/pose_graph_solver.h"
#include "datasets/sim/simulator.h"
#include "frontend/constraints_io.h"
#include "frontend/frontend.h"
#include "tests/cli_runner.h"
#include "tools/runner.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

// Simulates `scenario` with the config file `cfg` into `out` (seed `seed`,
// or the config's when 0); false (and a test failure) if it failed.
bool SimulateInto(const std::string& scenario, const std::string& cfg,
                  const std::string& out, int seed = 0) {
  SimulationRequest r;
  r.scenario = scenario;
  r.config_path = cfg;
  r.out_dir = out;
  r.has_seed = seed != 0;
  r.seed = seed;
  SimulationSummary sum;
  const Status s = Simulate(r, &sum);
  EXPECT_TRUE(s.ok()) << s.message();
  return s.ok();
}

// A short simulated survey with noisy navigation sensors, so that dead
// reckoning drifts by metres: a slowly varying DVL error (white noise
// averages out once the heading is absolute) and a noisy compass.
const std::string& Drifting() {
  static const std::string dir = [] {
    const std::string d = fs::temp_directory_path() /
                          ("auvslam_pipe_" + std::to_string(::getpid()));
    const std::string cfg = d + ".yaml";
    std::ofstream(cfg)
        << "mission: {duration_s: 300}\nterrain: {cell_m: 2}\n"
           "sensors: {multibeam: {enabled: false}, dvl: {std_fraction: 0.03, "
           "std_floor_mps: 0.02, "
           "gm_std_mps: 0.02, gm_tau_s: 60}, "
           "attitude: {heading_std_deg: 2.0, rate_std_degps: 0.5}}\n";
    SimulateInto("bathy-survey", cfg, d);
    // Removed when the test program exits.
    static struct Cleanup {
      std::string dir, cfg;
      ~Cleanup() {
        std::error_code ec;
        fs::remove_all(dir, ec);
        fs::remove(cfg, ec);
      }
    } cleanup{d, cfg};
    return d;
  }();
  return dir;
}

// A short survey whose dead reckoning curls away: a yaw-gyro bias of
// `bias_degph` (1 sigma, drawn from the seed) integrated into the heading.
std::string GyroDrifting(double bias_degph, int seed) {
  const std::string d = fs::temp_directory_path() /
                        ("auvslam_gyro_" + std::to_string(::getpid()) + "_" +
                         std::to_string(seed));
  const std::string cfg = d + ".yaml";
  std::ofstream(cfg) << "mission: {duration_s: 300}\nterrain: {cell_m: 2}\n"
                        "sensors: {multibeam: {enabled: false}, "
                        "attitude: {gyro_bias_std_degph: "
                     << bias_degph << "}}\n";
  SimulateInto("bathy-survey", cfg, d, seed);
  fs::remove(cfg);
  return d;
}

// The run configuration for Drifting(): the navigation filter models the
// DVL's slowly varying error (so DR covariances grow as its errors do),
// followed by `backends` (YAML lines under "backends:", may be empty).
std::string DriftingConfig(const std::string& path,
                           const std::string& backends = "") {
  std::ofstream(path) << "frontend:\n  navigation: {velocity_bias_std_mps: "
                         "0.02, velocity_bias_tau_s: 60}\n"
                      << (backends.empty() ? "" : "backends:\n" + backends);
  return path;
}

LoopConstraint TruthConstraint(double t_from, double t_to,
                               const std::vector<StampedPose>& gt,
                               double bias_m = 0) {
  auto at = [&](double t) {
    for (const auto& p : gt)
      if (std::abs(p.t.seconds() - t) < 1e-6) return p.pose;
    return SE3();
  };
  const SE3 rel = Between(at(t_from), at(t_to));
  LoopConstraint c;
  c.t_from = Time::FromSeconds(t_from);
  c.t_to = Time::FromSeconds(t_to);
  c.relative << rel.translation().x() + bias_m, rel.translation().y(), 0, 0, 0,
      RollPitchYawFromQuaternion(rel.quaternion())(2);
  c.covariance.setZero();
  c.covariance(0, 0) = c.covariance(1, 1) = 0.01;
  c.covariance(5, 5) = 1e-4;
  c.score = 1;
  return c;
}

std::string WriteConstraints(const std::vector<LoopConstraint>& cs) {
  const std::string path =
      fs::temp_directory_path() /
      ("auvslam_lc_" + std::to_string(::getpid()) + ".csv");
  std::ofstream(path) << ConstraintsToCsv(cs);
  return path;
}

double Ate(const std::string& backend, const std::string& constraints,
           const std::string& config = "") {
  RunRequest r;
  r.dataset_dir = Drifting();
  r.backend = backend;
  r.constraints_path = constraints;
  r.config_path = config.empty()
                      ? DriftingConfig(fs::temp_directory_path() /
                                       ("auvslam_pipe_run_" +
                                        std::to_string(::getpid()) + ".yaml"))
                      : config;
  RunOutcome out;
  const Status s = RunBackend(r, &out);
  EXPECT_TRUE(s.ok()) << s.message();
  return out.metrics.ate_rmse_m;
}

TEST(Pipeline, TheSmootherUsesConstraintsAndDeadReckoningIgnoresThem) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  // Loop closures back to the start area.
  for (double t = 60; t <= 300; t += 30)
    cs.push_back(TruthConstraint(0.0, t, gt));
  const std::string path = WriteConstraints(cs);
  // Round trip of the contract's CSV.
  std::vector<LoopConstraint> back;
  ASSERT_TRUE(ReadConstraints(path, &back).ok());
  ASSERT_EQ(back.size(), cs.size());
  EXPECT_EQ(back[2].relative, cs[2].relative);
  EXPECT_EQ(back[2].covariance, cs[2].covariance);

  const double dr = Ate("dr", ""), dr_lc = Ate("dr", path);
  // Dead reckoning ignores constraints; only its sampling changes (an
  // increment also ends at each constraint time).
  EXPECT_NEAR(dr, dr_lc, 0.03 * dr);
  const std::string no_heading = path + ".noheading.yaml";
  DriftingConfig(no_heading, "  posegraph:\n    use_heading: false\n");
  const std::string chained = DriftingConfig(
      path + ".chained.yaml", "  dr:\n    heading: increments\n");
  const double pg_odo = Ate("posegraph", "", no_heading),
               pg = Ate("posegraph", ""), pg_lc = Ate("posegraph", path);
  // Without constraints and heading priors it is dead reckoning with the
  // heading chained from the increments; with the heading priors it is
  // close to dead reckoning with the absolute heading.
  const double dr_chained = Ate("dr", "", chained);
  EXPECT_NEAR(pg_odo, dr_chained, 0.05 * dr_chained + 1e-3);
  EXPECT_NEAR(pg, dr, 0.2 * dr);
  fs::remove(no_heading);
  fs::remove(chained);
  EXPECT_LT(pg_lc, 0.5 * dr) << "dr " << dr << " posegraph " << pg_lc;
  // The delayed-state EKF consumes the same constraints.
  const double kf = Ate("ekf-delayed", ""), kf_lc = Ate("ekf-delayed", path);
  EXPECT_NEAR(kf, dr, 0.05 * dr + 1e-3);
  EXPECT_LT(kf_lc, 0.7 * dr) << "dr " << dr << " ekf-delayed " << kf_lc;
  fs::remove(path);
}

// Odometry logs (the imported Intel excerpt): the frontend cuts the
// odometry record that spans a constraint's t_to, and the one that spans
// its t_from (an anchor increment), at exactly those times, without
// changing the dead-reckoned path; the delayed-state EKF then places every
// constraint on a keyframe (before, its t_from fell between keyframes and
// its t_to between odometry records, and every one was refused).
TEST(Pipeline, OdometryLogsAreCutAtConstraintTimesAndAnchors) {
  const fs::path base = fs::temp_directory_path() /
                        ("auvslam_pipe_odo_" + std::to_string(::getpid()));
  fs::remove_all(base);
  ImportRequest ir;
  ir.format = "carmen";
  ir.in_path = std::string(AUVSLAM_SOURCE_DIR) +
               "/tests/data/import/carmen/intel-excerpt.log";
  ir.out_dir = (base / "intel").string();
  ir.reference = "flaser";
  ir.odometry_noise_seed = 1;
  ImportSummary isum;
  ASSERT_TRUE(Import(ir, &isum).ok());
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(ir.out_dir + "/groundtruth.tum", &gt).ok());
  ASSERT_GT(gt.size(), 30u);
  Status opened;
  const std::unique_ptr<Dataset> dataset = Dataset::Open(ir.out_dir, &opened);
  ASSERT_TRUE(dataset) << opened.message();
  StartPose start;
  ASSERT_TRUE(FindStartPose(*dataset, &start).ok());
  // Constraints between reference poses, shifted off the record times.
  auto truth_at = [&](size_t k) { return gt[k].pose; };
  std::vector<LoopConstraint> cs;
  for (size_t k = 24; k + 1 < gt.size(); k += 5) {
    const size_t from = k - 20;
    LoopConstraint c;
    c.t_from = Time::FromSeconds(gt[from].t.seconds() + 0.3);
    c.t_to = Time::FromSeconds(gt[k].t.seconds() + 0.4);
    const SE3 rel = Between(truth_at(from), truth_at(k));
    c.relative << rel.translation().x(), rel.translation().y(), 0, 0, 0,
        RollPitchYawFromQuaternion(rel.quaternion())(2);
    // Loose: the relative pose is the reference's at the record times,
    // the constraint's times are 0.3-0.4 s later.
    c.covariance.setZero();
    c.covariance(0, 0) = c.covariance(1, 1) = 0.25;
    c.covariance(5, 5) = 0.0025;
    cs.push_back(c);
  }
  auto run = [&](const std::vector<LoopConstraint>& with,
                 std::vector<FrontendEvent>* events) {
    Frontend f(FrontendOptions(), start, with);
    FrontendSummary sum;
    const Status s = f.Run(
        *dataset, [&](const FrontendEvent& e) { events->push_back(e); }, &sum);
    EXPECT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(sum.mode, "odometry");
  };
  auto final_pose = [](const std::vector<FrontendEvent>& events) {
    Eigen::Vector4d pose(0, 0, 0, 0), out;
    Eigen::Matrix4d Jp, Ju;
    for (const auto& e : events)
      if (auto* inc = std::get_if<OdometryIncrement>(&e)) {
        const Eigen::Vector4d u(inc->increment.delta.x(),
                                inc->increment.delta.y(), 0,
                                inc->increment.delta.yaw());
        ComposePlanarPose(pose, u, &out, &Jp, &Ju);
        pose = out;
      }
    return pose;
  };
  std::vector<FrontendEvent> plain, cut;
  run({}, &plain);
  run(cs, &cut);
  EXPECT_LT((final_pose(plain) - final_pose(cut)).norm(), 1e-9);
  size_t seen = 0;
  for (size_t k = 0; k < cut.size(); ++k) {
    const auto* c = std::get_if<LoopConstraint>(&cut[k]);
    if (!c) continue;
    ++seen;
    ASSERT_GT(k, 0u);
    const auto* before = std::get_if<OdometryIncrement>(&cut[k - 1]);
    ASSERT_NE(before, nullptr);
    EXPECT_EQ(before->increment.t_to, c->t_to);
    bool anchored = false;
    for (size_t j = 0; j < k; ++j)
      if (const auto* inc = std::get_if<OdometryIncrement>(&cut[j]))
        anchored |= inc->anchor && inc->increment.t_to == c->t_from;
    EXPECT_TRUE(anchored) << "no anchor increment at " << c->t_from.seconds();
  }
  EXPECT_EQ(seen, cs.size());

  const std::string path = WriteConstraints(cs);
  RunRequest r;
  r.dataset_dir = ir.out_dir;
  r.backend = "ekf-delayed";
  r.constraints_path = path;
  RunOutcome out;
  ASSERT_TRUE(RunBackend(r, &out).ok());
  auto& counters = out.result.summary.counters;
  EXPECT_EQ(counters["loop_closures_unplaced"], 0);
  EXPECT_EQ(counters["loop_closures_used"], static_cast<double>(cs.size()));
  fs::remove(path);
  fs::remove_all(base);
}

TEST(Pipeline, RobustKernelResistsAFalseLoopClosure) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  for (double t = 60; t <= 300; t += 30)
    cs.push_back(TruthConstraint(0.0, t, gt));
  cs.push_back(TruthConstraint(100.0, 250.0, gt, 25.0));  // 25 m wrong
  const std::string path = WriteConstraints(cs);
  const std::string cfg = path + ".yaml";
  DriftingConfig(cfg, "  posegraph:\n    robust: none\n");
  const double plain = Ate("posegraph", path, cfg);
  DriftingConfig(cfg, "  posegraph:\n    robust: dcs\n");
  const double dcs = Ate("posegraph", path, cfg);
  EXPECT_LT(dcs, 0.5 * plain) << "plain " << plain << " dcs " << dcs;
  fs::remove(path);
  fs::remove(cfg);
}

TEST(Pipeline, SmootherCovariancesAndOnlineWindowMode) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  for (double t = 60; t <= 300; t += 30)
    cs.push_back(TruthConstraint(0.0, t, gt));
  const std::string path = WriteConstraints(cs);
  RunRequest r;
  r.dataset_dir = Drifting();
  r.backend = "posegraph";
  r.constraints_path = path;
  r.config_path = DriftingConfig(path + ".nav.yaml");
  RunOutcome batch;
  ASSERT_TRUE(RunBackend(r, &batch).ok());
  int with_cov = 0;
  for (const auto& p : batch.result.trajectory) {
    if (!p.covariance) continue;
    ++with_cov;
    const Eigen::Matrix<double, 6, 6>& C = *p.covariance;
    EXPECT_LT((C - C.transpose()).norm(), 1e-12);
    using Solver6 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>;
    EXPECT_GE(Solver6(C).eigenvalues().minCoeff(), -1e-12);
  }
  EXPECT_EQ(with_cov, static_cast<int>(batch.result.trajectory.size()));
  // The batch solve reports whether it converged, and says so when it did not.
  EXPECT_EQ(batch.result.summary.counters["solver_converged"], 1);
  EXPECT_LT(batch.result.summary.counters["solver_final_cost"],
            batch.result.summary.counters["solver_initial_cost"]);
  EXPECT_TRUE(batch.result.summary.message.empty())
      << batch.result.summary.message;
  {
    RunRequest one = r;
    one.config_path = path + ".one.yaml";
    DriftingConfig(one.config_path, "  posegraph:\n    max_iterations: 1\n");
    RunOutcome stopped;
    ASSERT_TRUE(RunBackend(one, &stopped).ok());
    EXPECT_EQ(stopped.result.summary.counters["solver_converged"], 0);
    EXPECT_NE(stopped.result.summary.message.find("did not converge"),
              std::string::npos);
    fs::remove(one.config_path);
  }
  // Uncertainty grows away from the known start between loop closures.
  EXPECT_GT((*batch.result.trajectory[40].covariance)(0, 0),
            (*batch.result.trajectory[5].covariance)(0, 0));
  r.config_path = path + ".yaml";
  DriftingConfig(r.config_path,
                 "  posegraph:\n    window_s: 60\n    window_every: 5\n");
  RunOutcome online;
  ASSERT_TRUE(RunBackend(r, &online).ok());
  EXPECT_GT(online.result.summary.counters["window_solves"], 10);
  // Window mode has no covariances, and says so.
  EXPECT_EQ(online.result.summary.counters["covariances_computed"], 0);
  EXPECT_EQ(online.result.summary.counters["covariances_skipped_window_mode"],
            1);
  EXPECT_NE(online.result.summary.message.find(
                "covariances not computed: window mode"),
            std::string::npos)
      << online.result.summary.message;
  for (const auto& p : online.result.trajectory)
    EXPECT_FALSE(p.covariance.has_value());
  RunRequest d = r;
  d.backend = "dr";
  d.config_path = DriftingConfig(path + ".nav.yaml");
  RunOutcome dr;
  ASSERT_TRUE(RunBackend(d, &dr).ok());
  fs::remove(d.config_path);
  // The causal estimate uses each loop closure as it arrives: better than
  // DR, not better than the batch smoother.
  EXPECT_LT(online.metrics.ate_rmse_m, dr.metrics.ate_rmse_m);
  EXPECT_GE(online.metrics.ate_rmse_m, batch.metrics.ate_rmse_m * 0.9);
  fs::remove(path);
  fs::remove(r.config_path);
}

// Window mode with marginalisation on surveys of 2.5 minutes and of the
// whole planned path (about 11 minutes): the
// work of one window solve (its parameter and residual blocks, and the list
// entries it reads) does not grow with the mission, where holding the old
// nodes instead reads every list at every solve. Loop closures 90 s back
// reach nodes already marginalised: each is used (held node, its marginal
// covariance added), none dropped.
TEST(Pipeline, WindowMarginalisationKeepsEachSolveBounded) {
  struct Counts {
    double blocks, residuals, visited, late, dropped, solves;
    size_t csv_rows;
    double ate, dr_ate, far;
  };
  auto run = [](double duration_s, bool marginalize) {
    const std::string d = fs::temp_directory_path() /
                          ("auvslam_window_" + std::to_string(::getpid()) +
                           "_" + std::to_string(int(duration_s)));
    if (!fs::exists(d)) {
      std::ofstream(d + ".sim.yaml")
          << "mission: {duration_s: " << duration_s
          << "}\nterrain: {cell_m: 2}\n"
             "sensors: {multibeam: {enabled: false}, dvl: {std_fraction: "
             "0.03, std_floor_mps: 0.02, gm_std_mps: 0.02, gm_tau_s: 60}, "
             "attitude: {heading_std_deg: 2.0, rate_std_degps: 0.5}}\n";
      SimulateInto("bathy-survey", d + ".sim.yaml", d);
      fs::remove(d + ".sim.yaml");
    }
    std::vector<StampedPose> gt;
    EXPECT_TRUE(ReadTum(d + "/groundtruth.tum", &gt).ok());
    std::vector<LoopConstraint> cs;
    for (double t = 120; t <= std::min(duration_s, gt.back().t.seconds());
         t += 30) {
      cs.push_back(TruthConstraint(t - 90, t, gt));
      cs.push_back(TruthConstraint(t - 20, t, gt));
    }
    const std::string path = WriteConstraints(cs);
    RunRequest r;
    r.dataset_dir = d;
    r.backend = "posegraph";
    r.constraints_path = path;
    r.config_path = DriftingConfig(
        path + ".yaml", std::string("  posegraph:\n    window_s: 60\n"
                                    "    window_every: 5\n"
                                    "    window_marginalize: ") +
                            (marginalize ? "true" : "false") + "\n");
    RunOutcome out;
    EXPECT_TRUE(RunBackend(r, &out).ok());
    RunRequest dr = r;
    dr.backend = "dr";
    RunOutcome dro;
    EXPECT_TRUE(RunBackend(dr, &dro).ok());
    fs::remove(path);
    fs::remove(r.config_path);
    auto& c = out.result.summary.counters;
    Counts k{c["window_max_parameter_blocks"], c["window_max_residual_blocks"],
             c["window_max_factors_visited"], c["window_loop_closures_late"],
             c["window_loop_closures_dropped"], c["window_solves"], 0,
             out.metrics.ate_rmse_m, dro.metrics.ate_rmse_m,
             static_cast<double>(cs.size() / 2)};
    for (const BackendFile& f : out.result.files)
      if (f.path == "window_solves.csv")
        k.csv_rows = std::count(f.contents.begin(), f.contents.end(), '\n') - 1;
    return k;
  };
  const Counts short_m = run(150, true), long_m = run(1200, true);
  EXPECT_GT(long_m.solves, 3 * short_m.solves);
  EXPECT_EQ(long_m.csv_rows, static_cast<size_t>(long_m.solves));
  EXPECT_LE(long_m.blocks, 1.1 * short_m.blocks);
  EXPECT_LE(long_m.residuals, 1.1 * short_m.residuals);
  EXPECT_LE(long_m.visited, 1.1 * short_m.visited);
  EXPECT_GT(long_m.far, 10);
  EXPECT_EQ(long_m.late, long_m.far);
  EXPECT_EQ(long_m.dropped, 0);
  EXPECT_LT(long_m.ate, long_m.dr_ate);
  const Counts short_f = run(150, false), long_f = run(1200, false);
  EXPECT_GT(long_f.visited, 3 * short_f.visited);
  for (double d : {150, 1200}) {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() /
                       ("auvslam_window_" + std::to_string(::getpid()) + "_" +
                        std::to_string(int(d))),
                   ec);
  }
}

// The smoother's covariances from the Cholesky factor (the default) equal
// ceres::Covariance's (the computation before it) to 1e-9 of the standard
// deviations each entry couples, with the same trajectory; a limit that
// applies leaves every pose without covariance and says so.
TEST(Pipeline, SmootherCovariancesEqualCeresCovarianceAndLimitsAreReported) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  for (double t = 45; t <= 300; t += 45)
    cs.push_back(TruthConstraint(0.0, t, gt));
  const std::string path = WriteConstraints(cs);
  auto run = [&](const std::string& posegraph, RunOutcome* out) {
    RunRequest r;
    r.dataset_dir = Drifting();
    r.backend = "posegraph";
    r.constraints_path = path;
    r.config_path = DriftingConfig(path + ".cov.yaml",
                                   "  posegraph:\n" + posegraph);
    const Status s = RunBackend(r, out);
    fs::remove(r.config_path);
    ASSERT_TRUE(s.ok()) << s.message();
  };
  RunOutcome chol, ref;
  run("    covariance_algorithm: cholmod\n", &chol);
  run("    covariance_algorithm: ceres\n", &ref);
  auto& cc = chol.result.summary.counters;
  EXPECT_EQ(cc["covariances_computed"], 1);
  EXPECT_GT(cc["covariance_factor_nonzeros"], 0);
  EXPECT_EQ(ref.result.summary.counters["covariances_computed"], 1);
  EXPECT_TRUE(chol.result.summary.message.empty())
      << chol.result.summary.message;
  ASSERT_EQ(chol.result.trajectory.size(), ref.result.trajectory.size());
  ASSERT_GT(chol.result.trajectory.size(), 100u);
  // Node 0: the known start position, its heading freed by the heading
  // priors (a SubsetManifold): x and y exactly zero, yaw positive.
  const Eigen::Matrix<double, 6, 6>& c0 = *chol.result.trajectory[0].covariance;
  EXPECT_EQ(c0(0, 0), 0.0);
  EXPECT_GT(c0(5, 5), 0.0);
  double worst = 0;
  for (size_t k = 0; k < chol.result.trajectory.size(); ++k) {
    const StampedPose &a = chol.result.trajectory[k],
                      &b = ref.result.trajectory[k];
    EXPECT_EQ(a.pose.translation(), b.pose.translation()) << k;
    ASSERT_TRUE(a.covariance && b.covariance) << k;
    const Eigen::Matrix<double, 6, 6>&C = *a.covariance, &R = *b.covariance;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        const double sd = std::sqrt(R(i, i) * R(j, j));
        if (sd == 0) {
          EXPECT_EQ(C(i, j), R(i, j)) << k << " " << i << " " << j;
          continue;
        }
        worst = std::max(worst, std::abs(C(i, j) - R(i, j)) / sd);
      }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(chol.metrics.ate_rmse_m, ref.metrics.ate_rmse_m);

  RunOutcome limited;
  run("    covariance_max_factor_nonzeros: 10\n", &limited);
  auto& lc = limited.result.summary.counters;
  EXPECT_EQ(lc["covariances_computed"], 0);
  EXPECT_EQ(lc["covariances_skipped_factor_limit"], 1);
  EXPECT_EQ(lc["covariance_factor_nonzeros"], cc["covariance_factor_nonzeros"]);
  EXPECT_NE(limited.result.summary.message.find(
                "covariances not computed: marginals: the Cholesky factor "
                "would have"),
            std::string::npos)
      << limited.result.summary.message;
  EXPECT_NE(limited.result.summary.message.find("above the limit of 10"),
            std::string::npos);
  for (const auto& p : limited.result.trajectory)
    EXPECT_FALSE(p.covariance.has_value());
  RunOutcome few;
  run("    covariance_max_nodes: 10\n", &few);
  EXPECT_EQ(few.result.summary.counters["covariances_computed"], 0);
  EXPECT_EQ(few.result.summary.counters["covariances_skipped_max_nodes"], 1);
  EXPECT_NE(few.result.summary.message.find("above covariance_max_nodes (10)"),
            std::string::npos)
      << few.result.summary.message;
  EXPECT_FALSE(few.result.trajectory[0].covariance.has_value());
  fs::remove(path);
}

// export_graph: the solved graph as g2o. Its cost, evaluated by the engine
// and by `auvslam posegraph`, is the smoother's final cost (with the loop
// kernel applied again for cauchy), and re-solving it does not move the
// poses: it is the optimum, with the odometry, loop closures and heading
// priors of the run.
TEST(Pipeline, ExportedGraphIsTheSolvedOptimum) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  for (double t = 60; t <= 300; t += 60) cs.push_back(TruthConstraint(0, t, gt));
  cs.push_back(TruthConstraint(100.0, 250.0, gt, 25.0));  // 25 m wrong
  const std::string path = WriteConstraints(cs);
  const std::string out = path + ".run";
  for (const std::string robust : {"none", "cauchy"}) {
    RunRequest r;
    r.dataset_dir = Drifting();
    r.backend = "posegraph";
    r.constraints_path = path;
    r.config_path = DriftingConfig(
        path + ".yaml", "  posegraph: {robust: " + robust +
                            ", export_graph: graph/solved.g2o}\n");
    RunOutcome run;
    ASSERT_TRUE(RunToDirectory(r, out, &run).ok());
    auto& c = run.result.summary.counters;
    const std::string file = out + "/graph/solved.g2o";
    PoseGraph g;
    ASSERT_TRUE(ReadPoseGraph(file, &g).ok());
    const auto& traj = run.result.trajectory;
    ASSERT_EQ(g.num_poses(), static_cast<int>(traj.size()));
    EXPECT_EQ(g.edges.size(), traj.size() - 1 + c["loop_closures_used"]);
    EXPECT_GE(c["loop_closures_used"], 5);
    EXPECT_GT(g.priors.size(), traj.size() / 2);  // the heading readings
    double max_diff = 0;
    for (size_t k = 0; k < traj.size(); ++k)
      max_diff = std::max(max_diff, (g.poses[k].translation().head<2>() -
                                     traj[k].pose.translation().head<2>())
                                        .norm());
    EXPECT_LT(max_diff, 1e-9);
    // The engine: Ceres' cost (1/2 sum rho) of the file as read is the
    // run's final cost; a tighter solve from it lowers it by < 1e-6.
    PoseGraphSolver::Options o;
    o.init = "input";
    o.robust = robust;
    PoseGraph h = g;
    PoseGraphSolver::Summary sum;
    ASSERT_TRUE(PoseGraphSolver(o).Solve(&h, &sum).ok());
    const double cost = c["solver_final_cost"];
    EXPECT_NEAR(sum.solver_initial_cost, cost, 1e-9 * cost) << robust;
    EXPECT_GT(sum.solver_final_cost, (1 - 1e-6) * cost) << robust;
    double moved = 0;
    for (int k = 0; k < g.num_poses(); ++k)
      moved = std::max(moved, (h.poses[k].translation() -
                               g.poses[k].translation())
                                  .norm());
    EXPECT_LT(moved, 0.01) << robust;
    if (robust != "none") continue;
    // `auvslam posegraph` scores it: sum r^T Omega r = 2 x Ceres' cost.
    const CliRun cli = RunAuvslam("posegraph --score-only --input " + file +
                                  " --output " + path + ".scored.g2o");
    ASSERT_EQ(cli.code, 0) << cli.out;
    const size_t at = cli.out.find("\"final_cost\":");
    ASSERT_NE(at, std::string::npos) << cli.out;
    const double scored = std::stod(cli.out.substr(at + 13));
    EXPECT_NEAR(scored, 2 * cost, 2e-9 * cost) << cli.out;
  }
  // Without export_graph the run writes no graph file.
  RunRequest r;
  r.dataset_dir = Drifting();
  r.backend = "posegraph";
  r.constraints_path = path;
  r.config_path = DriftingConfig(path + ".yaml");
  RunOutcome run;
  ASSERT_TRUE(RunToDirectory(r, out, &run).ok());
  EXPECT_FALSE(fs::exists(out + "/graph"));
  // Refused before the run, naming the key: no g2o name, a path out of the
  // run directory (climbing out, or absolute), window mode, navigation-error states; an unknown start
  // and a chordal start in window mode.
  for (const auto& [bad, key] :
       std::vector<std::pair<std::string, std::string>>{
           {"{export_graph: solved.txt}", "export_graph"},
           {"{export_graph: ../solved.g2o}", "export_graph"},
           {"{export_graph: " + (fs::temp_directory_path() / "solved.g2o").string() +
                "}",
            "export_graph"},
           {"{export_graph: solved.g2o, window_s: 60}", "export_graph"},
           {"{export_graph: solved.g2o, heading_bias_std_deg: 1}",
            "export_graph"},
           {"{init: odometry}", "init"},
           {"{init: chordal, window_s: 60}", "init"}}) {
    r.config_path = DriftingConfig(path + ".yaml", "  posegraph: " + bad + "\n");
    const Status s = RunBackend(r, &run);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.code(), Status::Code::kInvalidInput) << bad;
    EXPECT_NE(s.message().find(key), std::string::npos) << s.message();
  }
  fs::remove_all(out);
  for (const char* ext : {"", ".yaml", ".scored.g2o"}) fs::remove(path + ext);
}

// dof: 6 on the bathymetric survey: SE(3) nodes with the navigation's
// depth, roll, pitch and heading as priors, loop closures in 6 DOF (3D ones
// and 2D ones, whose z, roll and pitch are unobserved). The exported graph
// (VERTEX_SE3:QUAT, EDGE_SE3:QUAT, EDGE_SE3_PRIOR) scored by `auvslam
// posegraph` is 2x the run's cost to 1e-9 and is its optimum; the depths
// stay near the navigation's, x, y are as good as in dof 3, the chordal
// start reaches the same optimum, and what has no 3D factor (LBL ranges,
// window mode, navigation-error states) is refused naming the key.
TEST(Pipeline, SixDofGraphExportsItsOptimum) {
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(Drifting() + "/groundtruth.tum", &gt).ok());
  std::vector<LoopConstraint> cs;
  for (double t = 60; t <= 300; t += 60) {
    LoopConstraint c = TruthConstraint(0, t, gt);
    if (t > 150) {  // a 3D constraint: dz, droll, dpitch observed
      SE3 a, b;
      for (const auto& p : gt) {
        if (std::abs(p.t.seconds()) < 1e-6) a = p.pose;
        if (std::abs(p.t.seconds() - t) < 1e-6) b = p.pose;
      }
      const SE3 rel = Between(a, b);
      c.relative.head<3>() = rel.translation();
      c.relative.tail<3>() = RollPitchYawFromQuaternion(rel.quaternion());
      c.covariance(2, 2) = 0.04;
      c.covariance(3, 3) = c.covariance(4, 4) = 1e-4;
    }
    cs.push_back(c);
  }
  const std::string path = WriteConstraints(cs);
  const std::string out = path + ".run6";
  RunRequest r;
  r.dataset_dir = Drifting();
  r.backend = "posegraph";
  r.constraints_path = path;
  r.config_path = DriftingConfig(
      path + ".yaml",
      "  posegraph: {dof: 6, robust: none, export_graph: solved.g2o}\n");
  RunOutcome run;
  ASSERT_TRUE(RunToDirectory(r, out, &run).ok());
  auto& c = run.result.summary.counters;
  EXPECT_EQ(c["solver_converged"], 1);
  EXPECT_EQ(c["loop_closures_used"], 5);
  const std::string file = out + "/solved.g2o";
  PoseGraph g;
  ASSERT_TRUE(ReadPoseGraph(file, &g).ok());
  EXPECT_EQ(g.dimension, 3);
  const auto& traj = run.result.trajectory;
  ASSERT_EQ(g.num_poses(), static_cast<int>(traj.size()));
  EXPECT_EQ(g.edges.size(), traj.size() - 1 + 5);
  // An attitude prior per node, a depth prior per node after the first,
  // and the fixes.
  EXPECT_EQ(g.priors.size(), 2 * traj.size() - 1 + c["fixes_used"]);
  double max_diff = 0;
  for (size_t k = 0; k < traj.size(); ++k)
    max_diff = std::max(
        max_diff, (g.poses[k].translation() - traj[k].pose.translation()).norm());
  EXPECT_LT(max_diff, 1e-9);
  const double cost = c["solver_final_cost"];
  const CliRun cli = RunAuvslam("posegraph --score-only --input " + file +
                                " --output " + path + ".scored.g2o");
  ASSERT_EQ(cli.code, 0) << cli.out;
  const size_t at = cli.out.find("\"final_cost\":");
  ASSERT_NE(at, std::string::npos) << cli.out;
  EXPECT_NEAR(std::stod(cli.out.substr(at + 13)), 2 * cost, 2e-9 * cost)
      << cli.out;
  // Re-solved from its vertices (tighter tolerances) it barely moves.
  PoseGraphSolver::Options o;
  o.init = "input";
  PoseGraph h = g;
  PoseGraphSolver::Summary sum;
  ASSERT_TRUE(PoseGraphSolver(o).Solve(&h, &sum).ok());
  EXPECT_NEAR(sum.solver_initial_cost, cost, 1e-9 * cost);
  EXPECT_GT(sum.solver_final_cost, (1 - 1e-6) * cost);
  // The depths stay near the navigation's (within the 3D loop closures'
  // 0.2 m z std) and no further from the truth; x, y as good as the planar
  // graph's.
  RunRequest planar = r;
  planar.config_path =
      DriftingConfig(path + ".3.yaml", "  posegraph: {robust: none}\n");
  RunOutcome run3;
  ASSERT_TRUE(RunBackend(planar, &run3).ok());
  ASSERT_EQ(run3.result.trajectory.size(), traj.size());
  double dz = 0, ss6 = 0, ss3 = 0;
  int matched = 0;
  for (size_t k = 0; k < traj.size(); ++k) {
    const double z6 = traj[k].pose.translation().z(),
                 z3 = run3.result.trajectory[k].pose.translation().z();
    dz = std::max(dz, std::abs(z6 - z3));
    for (const auto& p : gt)
      if (std::abs((p.t - traj[k].t).seconds()) < 1e-6) {
        ss6 += std::pow(z6 - p.pose.translation().z(), 2);
        ss3 += std::pow(z3 - p.pose.translation().z(), 2);
        ++matched;
      }
  }
  EXPECT_LT(dz, 0.2);
  EXPECT_GT(matched, static_cast<int>(traj.size()) / 2);
  EXPECT_LE(ss6, 1.05 * ss3 + 1e-6);
  EXPECT_LT(run.metrics.ate_rmse_m, 1.2 * run3.metrics.ate_rmse_m + 0.05);
  // The chordal start (3D relaxation) reaches the same optimum.
  r.config_path = DriftingConfig(
      path + ".yaml", "  posegraph: {dof: 6, robust: none, init: chordal}\n");
  RunOutcome chordal;
  ASSERT_TRUE(RunBackend(r, &chordal).ok());
  EXPECT_NEAR(chordal.result.summary.counters["solver_final_cost"], cost,
              1e-5 * cost);
  // LBL ranges have no 3D factor: refused naming the key that drops them.
  {
    const std::string tag = out + ".tag";
    const std::string cfg = tag + ".yaml";
    std::ofstream(cfg) << "mission: {duration_s: 120}\n";
    ASSERT_TRUE(SimulateInto("tag-survey", cfg, tag));
    RunRequest t;
    t.dataset_dir = tag;
    t.backend = "posegraph";
    t.config_path = cfg;
    std::ofstream(cfg) << "backends:\n  posegraph: {dof: 6}\n";
    Status s = RunBackend(t, &run);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.code(), Status::Code::kInvalidInput);
    EXPECT_NE(s.message().find("LBL ranges; set use_lbl: false"),
              std::string::npos)
        << s.message();
    std::ofstream(cfg) << "backends:\n  posegraph: {dof: 6, use_lbl: false}\n";
    s = RunBackend(t, &run);
    EXPECT_TRUE(s.ok()) << s.message();
    fs::remove_all(tag);
    fs::remove(cfg);
  }
  // Refused naming the key: window mode, navigation-error states.
  for (const std::string bad :
       {"{dof: 4}", "{dof: 6, window_s: 60}",
        "{dof: 6, heading_bias_std_deg: 1}", "{dof: 6, roll_pitch_std_deg: 0}"}) {
    r.config_path = DriftingConfig(path + ".yaml", "  posegraph: " + bad + "\n");
    const Status s = RunBackend(r, &run);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.code(), Status::Code::kInvalidInput) << bad;
    EXPECT_NE(s.message().find(bad.find("roll") == std::string::npos
                                   ? "dof"
                                   : "roll_pitch_std_deg"),
              std::string::npos)
        << s.message();
  }
  fs::remove_all(out);
  for (const char* ext : {"", ".yaml", ".3.yaml", ".scored.g2o"})
    fs::remove(path + ext);
}

// init: chordal starts the batch solve from the chordal relaxation of the
// odometry and the loop closures (Carlone et al. 2015): on a dead reckoning
// that curls away (a gyro bias of thousands of deg/h, no heading priors)
// its start costs less than the dead-reckoned one (the relaxation weighs
// the odometry's yaw, which the bias corrupts, so not by orders of
// magnitude), it needs no more iterations, and both starts reach the same
// optimum, far better than dead reckoning.
TEST(Pipeline, ChordalStartOnADriftedDeadReckoning) {
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string data = GyroDrifting(3000, seed);
    std::vector<StampedPose> gt;
    ASSERT_TRUE(ReadTum(data + "/groundtruth.tum", &gt).ok());
    std::vector<LoopConstraint> cs;
    for (double t = 30; t <= 300; t += 30)
      cs.push_back(TruthConstraint(0, t, gt));
    const std::string path = WriteConstraints(cs);
    std::map<std::string, RunOutcome> runs;
    RunRequest r;
    r.dataset_dir = data;
    r.constraints_path = path;
    r.config_path = path + ".yaml";
    for (const std::string init : {"dr", "chordal"}) {
      r.backend = "posegraph";
      std::ofstream(r.config_path)
          << "backends:\n  posegraph: {use_heading: false, robust: none, "
             "init: "
          << init << "}\n";
      ASSERT_TRUE(RunBackend(r, &runs[init]).ok()) << init;
    }
    r.backend = "dr";
    ASSERT_TRUE(RunBackend(r, &runs["dead-reckoning"]).ok());
    auto& dr = runs["dr"].result.summary.counters;
    auto& chordal = runs["chordal"].result.summary.counters;
    EXPECT_EQ(dr["solver_converged"], 1) << seed;
    EXPECT_EQ(chordal["solver_converged"], 1) << seed;
    EXPECT_LT(chordal["solver_initial_cost"], 0.8 * dr["solver_initial_cost"])
        << seed;
    EXPECT_LE(chordal["solver_iterations"], dr["solver_iterations"]) << seed;
    EXPECT_NEAR(chordal["solver_final_cost"], dr["solver_final_cost"],
                1e-5 * dr["solver_final_cost"])
        << seed;
    const double ate_dr = runs["dead-reckoning"].metrics.ate_rmse_m;
    EXPECT_GT(ate_dr, 30) << seed;  // it does curl away
    EXPECT_NEAR(runs["chordal"].metrics.ate_rmse_m, runs["dr"].metrics.ate_rmse_m,
                0.01 * runs["dr"].metrics.ate_rmse_m)
        << seed;
    EXPECT_LT(runs["chordal"].metrics.ate_rmse_m, 0.5 * ate_dr) << seed;
    fs::remove_all(data);
    for (const char* ext : {"", ".yaml"}) fs::remove(path + ext);
  }
}

TEST(Pipeline, EkfSlamMatchesScansAgainstItsOwnMap) {
  const std::string dir =
      fs::temp_directory_path() / ("auvslam_ekf_" + std::to_string(::getpid()));
  const std::string cfg = dir + ".yaml";
  // 1.7 laps: the second lap is matched against the first lap's map.
  std::ofstream(cfg) << "duration_s: 420\n";
  ASSERT_TRUE(SimulateInto("harbor-fls", cfg, dir));
  RunRequest r;
  r.dataset_dir = dir;
  r.backend = "ekf";
  r.config_path = cfg + ".run.yaml";
  // The heading chained from the DR increments (as from gyros alone), in
  // both the EKF and the DR it is compared with: the scan matches then
  // correct a drifting heading. (With the attitude sensor's absolute
  // heading, DR on this simulated mission is already within a few
  // centimetres, finer than the sonar resolves: docs/BENCHMARKS.md.)
  const std::string chained =
      "backends:\n  dr:\n    heading: increments\n  ekf:\n    heading: "
      "increments\n"
      "    measurement_cov_scale: 100\n";
  // Mu et al. 2022 as written: each scan enters the map at once.
  std::ofstream(r.config_path) << chained << "    map_delay_s: 0\n";
  RunOutcome ekf;
  ASSERT_TRUE(RunBackend(r, &ekf).ok());
  EXPECT_GT(ekf.result.summary.counters["scan_matches_used"], 500);
  ASSERT_TRUE(ekf.result.map.has_value());
  int occupied = 0;
  for (double p : ekf.result.map->values)
    occupied += std::isfinite(p) && p > 0.6;
  EXPECT_GT(occupied, 200);  // walls mapped
  for (const auto& p : ekf.result.trajectory) {
    const Eigen::Matrix<double, 6, 6>& C = *p.covariance;
    ASSERT_LT((C - C.transpose()).norm(), 1e-12);
  }
  RunRequest d = r;
  d.backend = "dr";
  RunOutcome dr;
  ASSERT_TRUE(RunBackend(d, &dr).ok());
  // With the default map_delay_s (30 s) the matches use only scans at least
  // that old, and the output map still holds every scan (the delayed ones
  // join at the end). Measured: 0.098 m against DR's 0.122 m; at once (0 s),
  // matching against the scans just inserted drifts (0.141 m).
  std::ofstream(r.config_path) << chained;
  RunOutcome delayed;
  ASSERT_TRUE(RunBackend(r, &delayed).ok());
  EXPECT_LT(delayed.result.summary.counters["scan_matches_used"],
            ekf.result.summary.counters["scan_matches_used"]);
  EXPECT_GT(delayed.result.summary.counters["scan_matches_used"], 300);
  int occupied_delayed = 0;
  for (double p : delayed.result.map->values)
    occupied_delayed += std::isfinite(p) && p > 0.6;
  EXPECT_GT(occupied_delayed, 200);
  EXPECT_LT(delayed.metrics.ate_rmse_m, dr.metrics.ate_rmse_m)
      << "ekf " << delayed.metrics.ate_rmse_m << " dr "
      << dr.metrics.ate_rmse_m;
  fs::remove_all(dir);
  fs::remove(cfg);
  fs::remove(r.config_path);
}

// USBL fixes with gross outliers the stated covariance does not cover (15 %
// of them displaced by a further N(0, 15 m) per axis, the covariance the
// nominal 1 % of slant range): without a gate the smoother follows them;
// posegraph's fix_gate_prob leaves out the injected outliers (every fix
// more than 10 sigma off the truth, and no fix within the gate's 3.7 sigma
// of it) and its trajectory error and NEES fall.
TEST(Pipeline, PosegraphFixGateRejectsTheInjectedUsblOutliers) {
  const std::string d = fs::temp_directory_path() /
                        ("auvslam_usbl_out_" + std::to_string(::getpid()));
  const std::string cfg = d + ".yaml";
  std::ofstream(cfg)
      << "mission: {duration_s: 900}\nterrain: {cell_m: 2}\n"
         "sensors: {multibeam: {enabled: false}, "
         "dvl: {gm_std_mps: 0.01, gm_tau_s: 120}, "
         "fixes: {usbl: true, usbl_rate_hz: 0.2, usbl_outlier_prob: 0.15, "
         "usbl_outlier_std_m: 15}}\n";
  ASSERT_TRUE(SimulateInto("bathy-survey", cfg, d, 5));
  // The fixes' errors against the truth, in units of their stated std.
  std::vector<StampedPose> gt;
  ASSERT_TRUE(ReadTum(d + "/groundtruth.tum", &gt).ok());
  std::ifstream usbl(d + "/usbl.csv");
  std::string line;
  std::getline(usbl, line);  // header
  int outliers = 0, ambiguous = 0, fixes = 0;
  size_t g = 0;
  while (std::getline(usbl, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 10u) << line;
    while (g + 1 < gt.size() && gt[g].t.seconds() < v[0] - 1e-6) ++g;
    ASSERT_NEAR(gt[g].t.seconds(), v[0], 1e-6);
    const Eigen::Vector2d e =
        Eigen::Vector2d(v[1], v[2]) - gt[g].pose.translation().head<2>();
    const double chi2 = e.squaredNorm() / v[4];  // cxx = cyy, cxy = 0
    ++fixes;
    if (chi2 > 100) ++outliers;
    else if (chi2 > 13.8) ++ambiguous;  // chi2_0.999(2)
  }
  ASSERT_GE(outliers, 15) << "of " << fixes;
  auto run = [&](const std::string& name, const std::string& backends) {
    RunRequest r;
    r.dataset_dir = d;
    r.backend = "posegraph";
    r.config_path = d + "." + name + ".yaml";
    std::ofstream(r.config_path)
        << "frontend:\n  navigation: {velocity_bias_std_mps: 0.01, "
           "velocity_bias_tau_s: 120}\n"
        << "backends:\n  posegraph: {" << backends << "}\n";
    RunOutcome out;
    const Status s = RunBackend(r, &out);
    EXPECT_TRUE(s.ok()) << s.message();
    fs::remove(r.config_path);
    return out;
  };
  RunOutcome plain = run("plain", ""), gated = run("gated", "fix_gate_prob: 0.999");
  EXPECT_EQ(plain.result.summary.counters.count("fixes_rejected"), 0u);
  const double rejected = gated.result.summary.counters["fixes_rejected"];
  EXPECT_GE(rejected, outliers) << ambiguous << " ambiguous";
  EXPECT_LE(rejected, outliers + ambiguous);
  EXPECT_EQ(gated.result.summary.counters["fixes_used"],
            plain.result.summary.counters["fixes_used"] - rejected);
  EXPECT_LT(gated.metrics.ate_rmse_m, 0.5 * plain.metrics.ate_rmse_m)
      << plain.metrics.ate_rmse_m << " -> " << gated.metrics.ate_rmse_m;
  ASSERT_TRUE(plain.metrics.nees_mean && gated.metrics.nees_mean);
  EXPECT_LT(*gated.metrics.nees_mean, 0.25 * *plain.metrics.nees_mean)
      << *plain.metrics.nees_mean << " -> " << *gated.metrics.nees_mean;
  EXPECT_LT(*gated.metrics.nees_mean, 4.0);
  fs::remove_all(d);
  fs::remove(cfg);
}

TEST(ConstraintsFile, BadLinesNameLineAndField) {
  const std::string path =
      fs::temp_directory_path() /
      ("auvslam_lcbad_" + std::to_string(::getpid()) + ".csv");
  std::string csv = ConstraintsToCsv({});
  csv += "1,2,0,0,0,0,0,0";
  for (int k = 0; k < 21; ++k) csv += k == 0 || k == 6 || k == 20 ? ",1" : ",0";
  csv += ",0.9\n3,2";
  for (int k = 0; k < 28; ++k) csv += ",0";
  csv += "\n";
  std::ofstream(path) << csv;
  std::vector<LoopConstraint> cs;
  const Status s = ReadConstraints(path, &cs);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(path + ":3: field 't_to'"), std::string::npos)
      << s.message();
  fs::remove(path);
}

}  // namespace
}  // namespace auvslam
