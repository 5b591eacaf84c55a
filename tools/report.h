// Report data and the comparison report. Every run directory gets a
// report_data.json (downsampled trajectory, reference, error over time,
// bathymetry and registration-error grids and histogram, particle clouds),
// so a report can be rebuilt from run directories alone: by `compare`, by
// `sweep`, or by a merge job after a Slurm array.
#ifndef AUVSLAM_TOOLS_REPORT_H_
#define AUVSLAM_TOOLS_REPORT_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "datasets/status.h"
#include "tools/run_outcome.h"

namespace auvslam {

// The report's grids: block averages of at most this many blocks a side.
inline constexpr int kReportGridBlocks = 160;

// The report's curves: every ReportCurveStep(n)-th of n points, at most
// 2000.
size_t ReportCurveStep(size_t points);

// The plotting data of one run (sizes bounded: <= 2000 points per curve,
// <= kReportGridBlocks x kReportGridBlocks cells per grid, <= 8 clouds of
// <= 400 particles). A registration result's grids may be its block
// averages (RegistrationErrorLayout::max_blocks = kReportGridBlocks), and
// the reference the poses RunOutcome::reference describes.
nlohmann::json ReportData(const RunOutcome& outcome);

// One finished run as read back from its directory.
struct RunRecord {
  std::string backend;
  // The dataset realisation: "" for runs on one dataset
  // (runs/BACKEND/seed-K), "D" for runs on simulated realisation D
  // (runs/BACKEND/dataset-D/seed-K).
  std::string realisation;
  int64_t seed = 0;  // the filter seed
  std::string dir;
  nlohmann::json metrics;  // metrics.json
  nlohmann::json plots;    // report_data.json
};

// Reads every run directory under `runs_dir`, in either layout
// (runs_dir/BACKEND/seed-K or runs_dir/BACKEND/dataset-D/seed-K; a
// directory counts as a run when it holds metrics.json), sorted by backend,
// realisation (numerically for numbers) and seed.
Status ReadRuns(const std::string& runs_dir, std::vector<RunRecord>* runs);

// Which way a metric is better, for the paired comparisons.
enum class MetricSense {
  kLowerIsBetter,  // errors, drift, runtime, memory
  kConsistency,    // NEES, NIS: best at their expected value
  kNone,           // counts and estimates without a better direction
};
// kLowerIsBetter: names starting with ate_, rpe_, final_drift_, time_ or
// peak_rss, containing rmse or registration_error, and runtime_s.
// kConsistency: nees_mean (expected 2, the horizontal position's degrees of
// freedom) and names ending in _per_dof_mean (expected 1). Else kNone.
MetricSense SenseOf(const std::string& metric);
// The expected value of a kConsistency metric (2 or 1).
double ConsistencyTarget(const std::string& metric);

// The bootstrap seed of Summarize (same runs, same summary bytes).
inline constexpr uint64_t kSummaryBootstrapSeed = 25;

// Per backend and numeric metric of metrics.json (except `seed`), the
// statistics of one value per unit: the unit is the realisation (the
// backend's value on it = the mean over its filter seeds there) when the
// runs span >= 2 realisations, else the filter seed. Fields:
//   mean, median, std (sample, 0 for n = 1), ci95 [lo, hi] (percentile
//   bootstrap of the mean, kBootstrapResamples, kSummaryBootstrapSeed),
//   n (units), runs (run directories), and `paired`: for each other
//   backend with the metric on common units, over those units,
//   {median_difference (this - other), wilcoxon_p (two-sided signed-rank),
//   win_fraction (share of units where this one is better, ties 1/2; only
//   for metrics with a MetricSense other than kNone), n, pairs_of
//   ("realisations" or "seeds")}. For kConsistency metrics the paired
//   values are the distance |ln(x / target)| from the expected value, named
//   in the entry's `compared` field.
nlohmann::json Summarize(const std::vector<RunRecord>& runs);
// The summary.csv columns: backend,metric,mean,std,runs,median,ci95_lo,
// ci95_hi,n (the paired statistics are in summary.json only).
std::string SummaryCsvHeader();
// SummaryCsvHeader() and one row per backend and metric.
std::string SummaryCsv(const nlohmann::json& summary);

// `v` to `digits` significant digits without exponent noise: "0" when
// |v| <= 1e-9 |scale| (rounding noise next to a value of that scale, e.g. a
// std of 6.8e-17 beside a mean of 0.3), whole numbers from 10^digits up,
// "–" for NaN or infinity.
std::string FormatNumber(double v, double scale = 0.0, int digits = 3);

// The verdict of backend vs `baseline` on `metric` at p < 0.05, one line
// per other backend of the summary, e.g.
//   "rbpf-grid        better than dr (p = 0.0078; median difference -0.123;
//   wins 88 %; 8 realisations)"
// (on one line); "worse than", "not significantly different from", and
// for metrics without a direction "significantly different from"; "no
// paired runs with dr" when there is nothing to pair.
std::string VerdictLines(const nlohmann::json& summary,
                         const std::string& metric,
                         const std::string& baseline);

// The self-contained report page (inline SVG, no scripts, no network).
// `constraints` (may be null): the loop-closure summary (counts, precision,
// recall against ground truth) shown above the table.
std::string ReportHtml(const std::string& title, const std::string& dataset_dir,
                       const std::vector<RunRecord>& runs,
                       const nlohmann::json& summary,
                       const nlohmann::json& constraints = nlohmann::json());

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_REPORT_H_
