#include "tools/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tools/stats.h"

namespace auvslam {
namespace {

using nlohmann::json;

RunRecord MakeRun(const std::string& backend, const std::string& realisation,
                  int64_t seed, const json& metrics) {
  RunRecord r;
  r.backend = backend;
  r.realisation = realisation;
  r.seed = seed;
  r.metrics = metrics;
  r.metrics["seed"] = seed;
  return r;
}

// Two backends on 8 realisations: dr with one filter seed, slam with two
// (ATE +- 0.05 around its realisation value, so the mean over seeds is it).
// slam - dr ATE per realisation: -0.5 -0.2 -0.9 0.1 -0.4 0 -0.3 -0.6.
std::vector<RunRecord> EightRealisations() {
  const double dr_ate[] = {1.0, 1.2, 1.5, 0.9, 1.1, 1.3, 0.8, 1.4};
  const double diff[] = {-0.5, -0.2, -0.9, 0.1, -0.4, 0.0, -0.3, -0.6};
  std::vector<RunRecord> runs;
  for (int k = 0; k < 8; ++k) {
    const std::string r = std::to_string(k + 1);
    runs.push_back(MakeRun("dr", r, 1,
                           {{"ate_rmse_m", dr_ate[k]},
                            {"nees_mean", 6.0},
                            {"loop_closures_used", 0}}));
    for (int s : {1, 2})
      runs.push_back(MakeRun(
          "slam", r, s,
          {{"ate_rmse_m", dr_ate[k] + diff[k] + (s == 1 ? -0.05 : 0.05)},
           {"nees_mean", k % 2 ? 1.9 : 2.1},
           {"loop_closures_used", 3 + k}}));
  }
  return runs;
}

TEST(Summary, PairsByRealisationWithHandComputedStatistics) {
  const std::vector<RunRecord> runs = EightRealisations();
  const json s = Summarize(runs);
  const json& dr = s["dr"]["ate_rmse_m"];
  // dr: sum 9.2 -> mean 1.15; sorted middle pair 1.1, 1.2; squared
  // deviations sum to 0.42 -> sample variance 0.06.
  EXPECT_NEAR(dr["mean"].get<double>(), 1.15, 1e-12);
  EXPECT_NEAR(dr["median"].get<double>(), 1.15, 1e-12);
  EXPECT_NEAR(dr["std"].get<double>(), std::sqrt(0.06), 1e-12);
  EXPECT_EQ(dr["n"], 8);
  EXPECT_EQ(dr["runs"], 8);
  EXPECT_EQ(s["slam"]["ate_rmse_m"]["n"], 8);
  EXPECT_EQ(s["slam"]["ate_rmse_m"]["runs"], 16);
  const Interval ci = BootstrapMeanCi95(
      {1.0, 1.2, 1.5, 0.9, 1.1, 1.3, 0.8, 1.4}, kSummaryBootstrapSeed);
  EXPECT_NEAR(dr["ci95"][0].get<double>(), ci.lo, 1e-12);
  EXPECT_NEAR(dr["ci95"][1].get<double>(), ci.hi, 1e-12);
  EXPECT_LT(ci.lo, 1.15);
  EXPECT_GT(ci.hi, 1.15);

  // slam vs dr: the zero difference (equal up to the rounding of the seed
  // mean) is dropped, leaving 7 with only the smallest (0.1, rank 1)
  // positive: W+ = 1; 2 of the 128 sign assignments have W+ <= 1, so
  // p = 4 / 128. Wins: 6 and a tie of 8. Sorted differences: the middle
  // pair is -0.4, -0.3.
  const json& p = s["slam"]["ate_rmse_m"]["paired"]["dr"];
  EXPECT_NEAR(p["median_difference"].get<double>(), -0.35, 1e-12);
  EXPECT_DOUBLE_EQ(p["wilcoxon_p"].get<double>(), 4.0 / 128);
  EXPECT_DOUBLE_EQ(p["win_fraction"].get<double>(), 6.5 / 8);
  EXPECT_EQ(p["n"], 8);
  EXPECT_EQ(p["pairs_of"], "realisations");
  const json& q = s["dr"]["ate_rmse_m"]["paired"]["slam"];
  EXPECT_NEAR(q["median_difference"].get<double>(), 0.35, 1e-12);
  EXPECT_DOUBLE_EQ(q["wilcoxon_p"].get<double>(), 4.0 / 128);
  EXPECT_DOUBLE_EQ(q["win_fraction"].get<double>(), 1.5 / 8);
}

TEST(Summary, NeesComparedByDistanceFromTwoAndCountsWithoutDirection) {
  const json s = Summarize(EightRealisations());
  // |ln(6 / 2)| for dr; |ln(2.1 / 2)| and |ln(1.9 / 2)| for slam, 4 each.
  const double a = std::log(2.1 / 2) - std::log(3.0),
               b = -std::log(1.9 / 2) - std::log(3.0);
  const json& p = s["slam"]["nees_mean"]["paired"]["dr"];
  EXPECT_NEAR(p["median_difference"].get<double>(), (a + b) / 2, 1e-12);
  EXPECT_DOUBLE_EQ(p["win_fraction"].get<double>(), 1.0);
  EXPECT_EQ(p["compared"], "|ln(nees_mean / 2)|");
  // All 8 negative, two tied groups of 4 (ranks 2.5 and 6.5): W+ = 0, mean
  // 18, variance 51 - 2 (64 - 4) / 48 = 48.5.
  EXPECT_NEAR(p["wilcoxon_p"].get<double>(),
              std::erfc(17.5 / std::sqrt(48.5) / std::sqrt(2.0)), 1e-12);
  // A count has no better direction: no win fraction.
  const json& c = s["slam"]["loop_closures_used"]["paired"]["dr"];
  EXPECT_FALSE(c.contains("win_fraction"));
  EXPECT_DOUBLE_EQ(c["median_difference"].get<double>(), 6.5);
  EXPECT_DOUBLE_EQ(c["wilcoxon_p"].get<double>(), 2.0 / 256);
}

TEST(Summary, OneDatasetPairsByFilterSeed) {
  std::vector<RunRecord> runs;
  for (int s = 1; s <= 3; ++s)
    runs.push_back(MakeRun("dr", "", s, {{"ate_rmse_m", 0.318}}));
  for (int s = 1; s <= 4; ++s)
    runs.push_back(MakeRun("slam", "", s, {{"ate_rmse_m", 0.2 + 0.01 * s}}));
  const json sum = Summarize(runs);
  EXPECT_EQ(sum["dr"]["ate_rmse_m"]["n"], 3);
  EXPECT_EQ(sum["slam"]["ate_rmse_m"]["n"], 4);
  const json& p = sum["slam"]["ate_rmse_m"]["paired"]["dr"];
  EXPECT_EQ(p["n"], 3);  // seed 4 has no dr run
  EXPECT_EQ(p["pairs_of"], "seeds");
  EXPECT_DOUBLE_EQ(p["win_fraction"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(p["wilcoxon_p"].get<double>(), 0.25);  // 2 / 2^3
  // A deterministic backend: its std is rounding noise at most, printed 0.
  const json& dr = sum["dr"]["ate_rmse_m"];
  EXPECT_EQ(FormatNumber(dr["std"].get<double>(), dr["mean"].get<double>(), 2),
            "0");
  EXPECT_DOUBLE_EQ(dr["ci95"][0].get<double>(), dr["ci95"][1].get<double>());
}

TEST(Summary, CsvKeepsTheOldColumnsFirst) {
  const std::string csv = SummaryCsv(Summarize(EightRealisations()));
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "backend,metric,mean,std,runs,median,ci95_lo,ci95_hi,n");
  EXPECT_NE(csv.find("\nslam,ate_rmse_m,"), std::string::npos);
  const size_t row = csv.find("\ndr,ate_rmse_m,");
  ASSERT_NE(row, std::string::npos);
  const std::string line =
      csv.substr(row + 1, csv.find('\n', row + 1) - row - 1);
  EXPECT_EQ(std::count(line.begin(), line.end(), ','), 8);
  EXPECT_EQ(line.substr(line.rfind(',') + 1), "8");
}

TEST(Summary, VerdictLinesAgainstDr) {
  const json s = Summarize(EightRealisations());
  EXPECT_EQ(VerdictLines(s, "ate_rmse_m", "dr"),
            "slam             better than dr (p = 0.031; median difference "
            "-0.35; wins 81 %; 8 realisations)\n");
  EXPECT_EQ(VerdictLines(s, "ate_rmse_m", "slam"),
            "dr               worse than slam (p = 0.031; median difference "
            "0.35; wins 19 %; 8 realisations)\n");
  EXPECT_EQ(VerdictLines(s, "loop_closures_used", "dr"),
            "slam             significantly different from dr (p = 0.0078; "
            "median difference 6.5; 8 realisations)\n");
  EXPECT_EQ(VerdictLines(s, "registration_error_m", "dr"),
            "slam             no paired runs with dr\n");
  // Five realisations (untied differences) cannot reach p < 0.05: the
  // exact p is at least 2 / 2^5 = 0.0625.
  std::vector<RunRecord> runs;
  for (int k = 1; k <= 5; ++k) {
    runs.push_back(MakeRun("dr", std::to_string(k), 1, {{"ate_rmse_m", 1.0}}));
    runs.push_back(MakeRun("slam", std::to_string(k), 1,
                           {{"ate_rmse_m", 0.4 + 0.02 * k}}));
  }
  EXPECT_EQ(VerdictLines(Summarize(runs), "ate_rmse_m", "dr"),
            "slam             not significantly different from dr (p = 0.062; "
            "median difference -0.54; wins 100 %; 5 realisations)\n");
}

TEST(Summary, MetricSenses) {
  for (const char* m :
       {"ate_rmse_m", "ate_max_m", "rpe_rot_rmse_deg", "final_drift_m",
        "final_drift_pct", "registration_error_m", "keel_registration_error_m",
        "ice_velocity_rmse_mps", "runtime_s", "time_weight_s", "peak_rss_mb"})
    EXPECT_EQ(SenseOf(m), MetricSense::kLowerIsBetter) << m;
  EXPECT_EQ(SenseOf("nees_mean"), MetricSense::kConsistency);
  EXPECT_EQ(SenseOf("nis_per_dof_mean"), MetricSense::kConsistency);
  EXPECT_EQ(ConsistencyTarget("nees_mean"), 2.0);
  EXPECT_EQ(ConsistencyTarget("nis_per_dof_mean"), 1.0);
  for (const char* m : {"loop_closures_used", "ice_drift_speed_mean_mps",
                        "distance_travelled_m", "matched"})
    EXPECT_EQ(SenseOf(m), MetricSense::kNone) << m;
}

TEST(Summary, FormatNumberSignificantDigits) {
  EXPECT_EQ(FormatNumber(6.8e-17, 0.318), "0");
  EXPECT_EQ(FormatNumber(6.8e-17), "6.8e-17");  // no scale: a real value
  EXPECT_EQ(FormatNumber(0.318471), "0.318");
  EXPECT_EQ(FormatNumber(-0.35), "-0.35");
  EXPECT_EQ(FormatNumber(12.3456, 0, 4), "12.35");
  EXPECT_EQ(FormatNumber(1234.6), "1235");
  EXPECT_EQ(FormatNumber(0.000123456), "0.000123");
  EXPECT_EQ(FormatNumber(0.0), "0");
  EXPECT_EQ(FormatNumber(std::nan("")), "–");
}

void WriteMetrics(const std::filesystem::path& dir, const json& m) {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "metrics.json") << m.dump();
}

TEST(Summary, ReadRunsReadsBothLayouts) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testing::TempDir()) / "report_test_runs";
  fs::remove_all(root);
  WriteMetrics(root / "flat/dr/seed-1", {{"seed", 1}, {"ate_rmse_m", 1.0}});
  WriteMetrics(root / "flat/dr/seed-2", {{"seed", 2}, {"ate_rmse_m", 1.1}});
  // A run stopped by its memory budget is not a run.
  WriteMetrics(root / "flat/dr/seed-3.partial",
               {{"seed", 3}, {"ate_rmse_m", 9.0}, {"partial", true}});
  std::vector<RunRecord> runs;
  ASSERT_TRUE(ReadRuns((root / "flat").string(), &runs).ok());
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].backend, "dr");
  EXPECT_EQ(runs[0].realisation, "");
  EXPECT_EQ(runs[1].seed, 2);

  for (const char* d : {"10", "2", "9"})
    for (int s : {2, 1})
      WriteMetrics(root / "mc/ekf" / (std::string("dataset-") + d) /
                       ("seed-" + std::to_string(s)),
                   {{"seed", s}, {"ate_rmse_m", 2.0}});
  fs::create_directories(root / "mc/ekf/dataset-3/seed-1");  // no metrics
  ASSERT_TRUE(ReadRuns((root / "mc").string(), &runs).ok());
  ASSERT_EQ(runs.size(), 6u);
  const char* order[][2] = {{"2", "1"}, {"2", "2"},  {"9", "1"},
                            {"9", "2"}, {"10", "1"}, {"10", "2"}};
  for (size_t k = 0; k < runs.size(); ++k) {
    EXPECT_EQ(runs[k].backend, "ekf");
    EXPECT_EQ(runs[k].realisation, order[k][0]);
    EXPECT_EQ(std::to_string(runs[k].seed), order[k][1]);
  }
  fs::remove_all(root);
}

// The part of the page inside <figure id="plot-ID">.
std::string FigureHtml(const std::string& html, const std::string& id) {
  const size_t a = html.find("<figure id=\"plot-" + id + "\">");
  if (a == std::string::npos) return "";
  return html.substr(a, html.find("</figure>", a) - a);
}

TEST(Summary, ReportShowsDistributionsAndSignificance) {
  const std::vector<RunRecord> runs = EightRealisations();
  const std::string html =
      ReportHtml("test", "bathy-survey", runs, Summarize(runs));
  // One box per backend with one point per realisation.
  const std::string ate = FigureHtml(html, "ate");
  ASSERT_FALSE(ate.empty());
  size_t circles = 0;
  for (size_t k = ate.find("<circle"); k != std::string::npos;
       k = ate.find("<circle", k + 1))
    ++circles;
  EXPECT_EQ(circles, 16u);
  EXPECT_NE(ate.find(">slam</text>"), std::string::npos);
  EXPECT_FALSE(FigureHtml(html, "nees").empty());
  EXPECT_NE(FigureHtml(html, "nees").find("expected 2"), std::string::npos);
  EXPECT_TRUE(FigureHtml(html, "drift").empty());  // no final_drift_m
  // The significance table with the verdict of slam against dr.
  const size_t t = html.find("<table id=\"significance\">");
  ASSERT_NE(t, std::string::npos);
  const std::string table = html.substr(t, html.find("</table>", t) - t);
  EXPECT_NE(table.find("<td>slam</td><td>8</td><td>-0.35</td><td>0.031</td>"
                       "<td>0.81</td><td>better than dr</td>"),
            std::string::npos);
  // No exponent noise anywhere in the tables.
  EXPECT_EQ(html.find("e-1"), std::string::npos);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// NEES against time: each backend's NEES averaged over its runs at each
// sample (runs sampled at the same times), with the 95 % band of an
// average over that many runs; samples without covariance are skipped.
TEST(Summary, NeesOverTimeAveragesRunsWithTheBand) {
  std::vector<RunRecord> runs;
  for (int k = 0; k < 4; ++k) {
    RunRecord r = MakeRun("dr", std::to_string(k + 1), 1, {{"nees_mean", 2}});
    // NEES 10^k at t = 0 .. 2 except a gap at t = 1 in the first run.
    r.plots["nees_over_time"] = json::array({{0.0, std::pow(10.0, k)},
                                             {1.0, k == 0 ? json() : json(1.0)},
                                             {2.0, 1.0}});
    runs.push_back(r);
  }
  const std::string html = ReportHtml("t", "d", runs, Summarize(runs));
  const std::string fig = FigureHtml(html, "nees-over-time");
  ASSERT_FALSE(fig.empty());
  EXPECT_NE(fig.find("95 % band, 4 runs"), std::string::npos);
  EXPECT_NE(fig.find("4 runs). Above the band"), std::string::npos);
  // No covariance anywhere: no figure.
  for (RunRecord& r : runs) r.plots = json::object();
  EXPECT_TRUE(
      FigureHtml(ReportHtml("t", "d", runs, Summarize(runs)), "nees-over-time")
          .empty());
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// NIS against time: the first run's binned NIS / dof with the band of a
// bin mean; nothing without NIS.
TEST(Summary, NisOverTimeShowsTheBinnedSeriesAndTheBand) {
  std::vector<RunRecord> runs = {
      MakeRun("fused-dr", "", 1, {{"ate_rmse_m", 1}})};
  runs[0].plots["nis_over_time"] =
      json::array({{10.0, 1.2, 4}, {20.0, 0.8, 4}, {30.0, 9.0, 3}});
  const std::string html = ReportHtml("t", "d", runs, Summarize(runs));
  const std::string fig = FigureHtml(html, "nis-over-time");
  ASSERT_FALSE(fig.empty());
  EXPECT_NE(fig.find("bins of 3 or more"), std::string::npos);  // the smallest
  EXPECT_NE(fig.find("95 % band"), std::string::npos);
  runs[0].plots = json::object();
  EXPECT_TRUE(
      FigureHtml(ReportHtml("t", "d", runs, Summarize(runs)), "nis-over-time")
          .empty());
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// ESS against time: the first run's binned ESS / N and resampling rate;
// nothing without them.
TEST(Summary, EssOverTimeShowsTheBinnedSeries) {
  std::vector<RunRecord> runs = {
      MakeRun("rbpf-grid", "", 1, {{"ate_rmse_m", 1}})};
  runs[0].plots["ess_over_time"] =
      json::array({{10.0, 0.9, 0.0, 12}, {20.0, 0.4, 0.5, 10}});
  const std::string html = ReportHtml("t", "d", runs, Summarize(runs));
  const std::string fig = FigureHtml(html, "ess-over-time");
  ASSERT_FALSE(fig.empty());
  EXPECT_NE(fig.find("bins of 10 or more"), std::string::npos);
  EXPECT_NE(fig.find("rbpf-grid resampled"), std::string::npos);
  runs[0].plots = json::object();
  EXPECT_TRUE(
      FigureHtml(ReportHtml("t", "d", runs, Summarize(runs)), "ess-over-time")
          .empty());
}

}  // namespace
}  // namespace auvslam
