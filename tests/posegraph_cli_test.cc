// `auvslam posegraph` end to end: the SE-Sync certified optima on the real
// 2D benchmarks (../shared/datasets, as CI has it; missing data fails, see
// tests/shared_datasets.h), re-scoring of the written file, TORO input, and
// robustness to false loop closures.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "datasets/testing/temp_paths.h"
#include "tests/cli_runner.h"
#include "tests/shared_datasets.h"

namespace {
namespace fs = std::filesystem;

// `auvslam posegraph ARGS`: its stdout and stderr, and its exit code.
std::string PosegraphText(const std::string& args, int* code = nullptr) {
  const auvslam::CliRun r = auvslam::RunAuvslam("posegraph " + args);
  if (code) *code = r.code;
  return r.out;
}

nlohmann::json Posegraph(const std::string& args, int* code = nullptr) {
  const std::string out = PosegraphText(args, code);
  try {
    return nlohmann::json::parse(out);
  } catch (...) {
    ADD_FAILURE() << out;
    return {};
  }
}

const std::string kShared = auvslam::SharedDatasets();
std::string Tmp(const std::string& n) {
  static auvslam::TempPaths temps;  // removed at exit
  return temps.Make("auvslam_pgc", n) + ".g2o";
}

TEST(PosegraphCli, ChordalReachesTheSeSyncOptimaAndTheFileRescores) {
  const std::pair<const char*, double> kOptima[] = {{"intel", 5.235e1},
                                                    {"MIT", 6.115e1},
                                                    {"CSAIL", 3.170e1},
                                                    {"manhattan", 6.432e3}};
  for (const auto& [name, optimum] : kOptima) {
    const std::string in = kShared + "pose-graphs-sesync/" + name + ".g2o";
    AUVSLAM_REQUIRE_DATASET(in);
    const std::string out = Tmp(name);
    const nlohmann::json j = Posegraph("--input " + in + " --output " + out +
                                       " --init chordal --cost chordal");
    EXPECT_EQ(j["termination"], "CONVERGENCE") << name;
    const double cost = j["sesync_cost"];
    // The table gives 4 significant digits: compare within 2e-4 relative
    // after rounding to them.
    char rounded[32];
    std::snprintf(rounded, sizeof(rounded), "%.3e", cost);
    EXPECT_NEAR(std::stod(rounded), optimum, 2e-4 * optimum)
        << name << " " << cost;
    // Rosen et al. 2019's certificate says so (auto with the chordal cost).
    EXPECT_TRUE(j["certified"].get<bool>()) << name;
    EXPECT_LT(j["suboptimality_bound"].get<double>(), 1e-5 * cost) << name;
    const nlohmann::json r =
        Posegraph("--input " + out + " --output " + Tmp("re") +
                  " --score-only --cost chordal");
    EXPECT_NEAR(r["sesync_cost"].get<double>(), cost, 1e-9 * cost) << name;
    fs::remove(out);
  }
}

TEST(PosegraphCli, MitConvergesFromChordalButNotFromOdometry) {
  const std::string in = kShared + "pose-graphs-sesync/MIT.g2o";
  AUVSLAM_REQUIRE_DATASET(in);
  const nlohmann::json c =
      Posegraph("--input " + in + " --output " + Tmp("mc") + " --init chordal");
  const nlohmann::json o = Posegraph("--input " + in + " --output " +
                                     Tmp("mo") + " --init odometry");
  EXPECT_EQ(c["termination"], "CONVERGENCE");
  EXPECT_GT(o["final_cost"].get<double>(), 10 * c["final_cost"].get<double>());
  // The chordal cost from odometry also stops in a local minimum, which the
  // certificate refuses; its bound covers the gap to the optimum (61.15).
  const nlohmann::json oc =
      Posegraph("--input " + in + " --output " + Tmp("moc") +
                " --init odometry --cost chordal");
  EXPECT_GT(oc["sesync_cost"].get<double>(), 10 * 61.15);
  EXPECT_FALSE(oc["certified"].get<bool>());
  EXPECT_GE(oc["suboptimality_bound"].get<double>(),
            oc["sesync_cost"].get<double>() - 61.16);
  // Without --certify on, a geodesic solve carries no certificate keys.
  EXPECT_FALSE(o.contains("certified"));
}

TEST(PosegraphCli, SmallFilesToroAndBadInput) {
  const std::string data =
      std::string(AUVSLAM_SOURCE_DIR) + "/tests/data/posegraph/";
  nlohmann::json j = Posegraph("--input " + data + "tinyGrid3D.g2o --output " +
                               Tmp("tg") + " --init chordal --cost chordal");
  EXPECT_EQ(j["dimension"], 3);
  EXPECT_EQ(j["termination"], "CONVERGENCE");
  EXPECT_LE(j["final_cost"].get<double>(), j["initial_cost"].get<double>());
  j = Posegraph("--input " + data + "w100.graph --output " + Tmp("w") +
                " --init chordal");
  EXPECT_EQ(j["dimension"], 2);
  EXPECT_EQ(j["poses"], 100);
  EXPECT_EQ(j["termination"], "CONVERGENCE");
  EXPECT_EQ(auvslam::RunAuvslam("posegraph --input /nonexistent.g2o --output " +
                                Tmp("x"))
                .code,
            2);
  EXPECT_FALSE(fs::exists(Tmp("x")));
}

TEST(PosegraphCli, DcsKeepsManhattanWithinTwiceTheCleanAteUnderOutliers) {
  const std::string dir = kShared + "pose-graphs-vertigo/manhattan/";
  AUVSLAM_REQUIRE_DATASET(dir);
  const std::string args =
      "--input " + dir + "g2o/manhattanOlson3500.g2o --output " + Tmp("m") +
      " --ground-truth " + dir +
      "manhattanOlson3500_nodes_groundTruth.dat --init odometry --robust dcs";
  const double clean = Posegraph(args)["ate_m"];
  for (const char* frac : {"0.1", "0.5"}) {
    const nlohmann::json j = Posegraph(args + " --add-outliers " + frac);
    EXPECT_LT(j["ate_m"].get<double>(), 2 * clean) << frac;
  }
}

// --incremental on Manhattan: the full incremental smoother ends at the
// batch optimum (the same ATE), a window of 100 poses keeps every solve
// within the window, uses every edge that reaches a marginalised pose, and
// is worse than the batch but far better than dropping those edges; bad
// values are refused with exit 2 and nothing written.
TEST(PosegraphCli, IncrementalManhattanFullEndsAtTheBatchAndWindowsStayBounded) {
  const std::string dir = kShared + "pose-graphs-vertigo/manhattan/";
  AUVSLAM_REQUIRE_DATASET(dir);
  const std::string args =
      "--input " + dir + "g2o/manhattanOlson3500.g2o --output " + Tmp("mi") +
      " --ground-truth " + dir + "manhattanOlson3500_nodes_groundTruth.dat";
  const nlohmann::json b = Posegraph(args + " --init odometry");
  const double batch = b["ate_m"], chi2 = b["final_cost"];
  const nlohmann::json full =
      Posegraph(args + " --incremental full --incremental-every 50");
  // The same optimum, to the solver's stopping rule.
  EXPECT_NEAR(full["ate_m"].get<double>(), batch, 5e-3);
  EXPECT_NEAR(full["final_cost"].get<double>(), chi2, 1e-3 * chi2);
  EXPECT_EQ(full["incremental_solves"].get<int>(), 70);
  EXPECT_EQ(full["incremental_max_parameter_blocks"].get<int>(), 3500);
  const std::string w = args + " --incremental 100 --incremental-every 10";
  const nlohmann::json win = Posegraph(w);
  EXPECT_LE(win["incremental_max_parameter_blocks"].get<int>(), 250);
  EXPECT_GT(win["incremental_late_edges"].get<int>(), 500);
  EXPECT_EQ(win["incremental_dropped_edges"].get<int>(), 0);
  EXPECT_GT(win["ate_m"].get<double>(), batch);
  const nlohmann::json drop = Posegraph(w + " --incremental-late drop");
  EXPECT_EQ(drop["incremental_dropped_edges"].get<int>(),
            win["incremental_late_edges"].get<int>());
  EXPECT_GT(drop["final_cost"].get<double>(),
            10 * win["final_cost"].get<double>());
  for (const char* bad : {"0", "-3", "1.5", "all"}) {
    int code = -1;
    fs::remove(Tmp("mi"));
    PosegraphText(args + " --incremental " + bad, &code);
    EXPECT_EQ(code, 2) << bad;
    EXPECT_FALSE(fs::exists(Tmp("mi"))) << bad;
  }
}

// --ground-truth reads 'x y theta' in vertex order and 'id x y theta' by
// id (the same ATE, in any order); any other layout is refused with
// file:line and exit 2, and nothing is written.
TEST(PosegraphCli, GroundTruthLayoutsAreReadOrRefusedNeverGuessed) {
  const std::string g = Tmp("gt_graph");
  std::ofstream(g) << "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
                      "VERTEX_SE2 2 2 0.1 0\n"
                      "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n"
                      "EDGE_SE2 1 2 1 0.1 0 1 0 0 1 0 1\n";
  const std::string t = Tmp("gt_truth"), out = Tmp("gt_out");
  auto run = [&](const std::string& truth, int* code) {
    std::ofstream(t) << truth;
    fs::remove(out);
    return Posegraph("--input " + g + " --output " + out + " --ground-truth " +
                         t + " --init input",
                     code);
  };
  int code = -1;
  const double plain =
      run("0 0 0\n1 0.5 0\n# comment\n2 -1 0\n", &code)["ate_m"];
  EXPECT_EQ(code, 0);
  const double by_id = run("2 2 -1 0\n0 0 0 0\n\n1 1 0.5 0\n", &code)["ate_m"];
  EXPECT_EQ(code, 0);
  EXPECT_GT(plain, 0.1);
  EXPECT_DOUBLE_EQ(plain, by_id);
  const std::pair<const char*, const char*> bad[] = {
      {"0 0 0\n1 1 0 0\n2 2 0\n", ":2: 4 fields after lines of 3"},
      {"0 0 0 0 0\n", ":1: expected 'x y theta' or 'id x y theta'"},
      {"0 0 0 0\n0 1 0 0\n2 2 0 0\n", ":2: id 0 appears twice"},
      {"0 0 0\n1 nan 0\n2 0 0\n", ":2: field 2 'nan' is not a finite"},
      {"0 0 0 0\n1.5 1 0 0\n", ":2: id '1.5' is not a vertex id"},
      {"0 0 0 0\n2 1 0 0\n", "no pose for vertex id 1"}};
  for (const auto& [truth, what] : bad) {
    std::ofstream(t) << truth;
    fs::remove(out);
    const std::string msg = PosegraphText(
        "--input " + g + " --output " + out + " --ground-truth " + t, &code);
    EXPECT_EQ(code, 2) << truth;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_FALSE(fs::exists(out)) << truth;
  }
}

// `auvslam posegraph ARGS` with stdout and stderr apart: the summary JSON
// (null if stdout is not one), stderr in *err, the exit code in *code.
nlohmann::json PosegraphApart(const std::string& args, std::string* err,
                              int* code) {
  const std::string err_path = Tmp("stderr");
  const std::string out =
      PosegraphText(args + " 2> " + err_path + " ; exit $?", code);
  std::ifstream in(err_path);
  err->assign(std::istreambuf_iterator<char>(in), {});
  return nlohmann::json::parse(out, nullptr, /*allow_exceptions=*/false);
}

// Pose 1 of a solved graph (x, y, theta) from the g2o output.
std::array<double, 3> Pose1(const std::string& g2o) {
  std::ifstream in(g2o);
  std::string tag;
  int id;
  std::array<double, 3> p{NAN, NAN, NAN};
  for (std::string line; std::getline(in, line);) {
    std::istringstream ss(line);
    if (ss >> tag >> id && tag == "VERTEX_SE2" && id == 1)
      ss >> p[0] >> p[1] >> p[2];
  }
  return p;
}

// Two edges 0 -> 1 measure y = 1 and y = 2 (x, theta 0). The first edge's
// information [[1 0 2] [0 1 0] [2 0 1]] is indefinite (eigenvalues 3, 1,
// -1) but SE-Sync's tau = 2 / tr(I_t^-1) = 1, kappa = 1; the second's is
// diag(3, 3, 1) (tau = 3). Chordal: y = (1 * 1 + 3 * 2) / 4 = 1.75. The
// geodesic cost refuses the file naming line 2 and, with
// --repair-information (the x-theta block's -1 raised to 3e-6; I_yy kept),
// reaches the same y: x and theta are consistent, y is decoupled.
TEST(PosegraphCli, IndefiniteInformationChordalWeightsOrRepair) {
  const std::string in = Tmp("indef"), out = Tmp("indef_out");
  std::ofstream(in) << "# edges only\nEDGE_SE2 0 1 0 1 0 1 0 2 1 0 1\n"
                       "EDGE_SE2 0 1 0 2 0 3 0 0 3 0 1\n";
  const std::string args = "--input " + in + " --output " + out;
  std::string err;
  int code = -1;
  nlohmann::json j = PosegraphApart(args + " --cost chordal", &err, &code);
  ASSERT_EQ(code, 0) << err;
  EXPECT_EQ(j["termination"], "CONVERGENCE");
  std::array<double, 3> p = Pose1(out);
  EXPECT_NEAR(p[0], 0, 1e-6);
  EXPECT_NEAR(p[1], 1.75, 1e-6);
  EXPECT_NEAR(p[2], 0, 1e-6);
  fs::remove(out);
  j = PosegraphApart(args, &err, &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find(in + ":2: field 'information': not positive definite"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("--repair-information"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  j = PosegraphApart(args + " --repair-information", &err, &code);
  ASSERT_EQ(code, 0) << err;
  EXPECT_NE(err.find("1 edge(s) with information not positive definite (the "
                     "first on line 2)"),
            std::string::npos)
      << err;
  p = Pose1(out);
  EXPECT_NEAR(p[1], 1.75, 1e-6);
  EXPECT_NEAR(p[0], 0, 1e-6);
}

// EDGE2 information in the g2o order (I11 I12 I13 I22 I23 I33): edges 0 -> 1
// measure y = 1 with "1 0 0 1 0 1" (diag(1, 1, 1)) and y = 2 with
// "1 0 0 3 0 1" (I_yy = 3), so y = (1 + 3 * 2) / 4 = 1.75. Read in the toro
// order (I11 I12 I22 I33 I13 I23) both have I22 = 0: refused, with the way
// forward; --edge2-info-order g2o and auto (which says so) solve it.
TEST(PosegraphCli, Edge2InformationOrderG2oReadAndDetected) {
  const std::string in = Tmp("e2g2o"), out = Tmp("e2g2o_out");
  std::ofstream(in) << "# edges only\nEDGE2 0 1 0 1 0 1 0 0 1 0 1\n"
                       "EDGE2 0 1 0 2 0 1 0 0 3 0 1\n";
  const std::string args = "--input " + in + " --output " + out;
  std::string err;
  int code = -1;
  PosegraphApart(args, &err, &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find(in + ":2: field 'information': not positive definite"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("--edge2-info-order g2o"), std::string::npos) << err;
  for (const char* order : {"g2o", "auto"}) {
    fs::remove(out);
    const nlohmann::json j = PosegraphApart(
        args + " --edge2-info-order " + std::string(order), &err, &code);
    ASSERT_EQ(code, 0) << order << ": " << err;
    EXPECT_EQ(j["termination"], "CONVERGENCE");
    const std::array<double, 3> p = Pose1(out);
    EXPECT_NEAR(p[0], 0, 1e-6) << order;
    EXPECT_NEAR(p[1], 1.75, 1e-6) << order;
    EXPECT_EQ(err.find("the only order positive definite") != std::string::npos,
              std::string(order) == "auto")
        << err;
  }
  EXPECT_NE(err.find("read in the g2o order"), std::string::npos) << err;
  // Both orders positive definite: auto keeps toro and says so; neither:
  // refused naming the first bad line of each.
  std::ofstream(in) << "EDGE2 0 1 1 0 0 1 0 0.5 1 0 0.5\n";
  PosegraphApart(args + " --edge2-info-order auto", &err, &code);
  EXPECT_EQ(code, 0) << err;
  EXPECT_NE(err.find("read in the toro order"), std::string::npos) << err;
  EXPECT_NE(err.find("both orders"), std::string::npos) << err;
  std::ofstream(in) << "EDGE2 0 1 1 0 0 1 0 0.5 1 0 0.5\n"
                       "EDGE2 1 2 1 0 0 1 0 0 1 0 1\n"
                       "EDGE2 2 3 1 0 0 1 0 1 0 0 1\n";
  PosegraphApart(args + " --edge2-info-order auto", &err, &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find(in + ":2: field 'information'"), std::string::npos) << err;
  EXPECT_NE(err.find("g2o order (I11 I12 I13 I22 I23 I33) on line 3"),
            std::string::npos)
      << err;
}

}  // namespace
