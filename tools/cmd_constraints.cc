// auvslam constraints --dataset DIR --out FILE [--config FILE] [--quiet]
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "datasets/dataset.h"
#include "frontend/constraints_io.h"
#include "frontend/loop_closure.h"
#include "tools/cli_common.h"
#include "tools/constraint_scoring.h"
#include "tools/progress.h"
#include "tools/run_config.h"

namespace auvslam {

RunFunction AddConstraintsCommand(CLI::App* sub) {
  auto dir = std::make_shared<std::string>(),
       out = std::make_shared<std::string>(),
       cfg = std::make_shared<std::string>();
  sub->add_option("--dataset", *dir,
                  "Dataset directory (needs fls or scan2d scans)")
      ->required();
  sub->add_option("--out", *out, "Constraints CSV (CONTRACTS.md layout)")
      ->required();
  sub->add_option(
      "--config", *cfg,
      "Run config YAML (the same file as `run --config`, strict); "
      "constraints reads\n"
      "its `frontend:` and `loop_closure:` sections (scans_per_submap, "
      "candidate_distance_m,\n"
      "min_score, matcher: exhaustive|ga|pso-ga, ...; for a gyro-integrated "
      "heading that\n"
      "drifts, heading: increments and gyro_bias_std_degph: the gyro's bias "
      "spec, deg/h,\n"
      "as in tools/configs/gyro-heading.yaml)");
  const std::shared_ptr<bool> quiet = AddQuietFlag(sub);
  sub->footer(
      "Prints a JSON summary; with ground truth it includes precision and "
      "recall of the\n"
      "emitted constraints (correct: within 0.5 m and 2 deg of the true "
      "relative pose).");
  return [dir, out, cfg, quiet]() {
    RunConfig rc;
    if (Status s = LoadRunConfig(*cfg, &rc); !s.ok())
      return ReportStatus("constraints", s);
    std::vector<LoopConstraint> cs;
    LoopClosureSummary sum;
    Status s;
    const std::unique_ptr<Dataset> dataset = Dataset::Open(*dir, &s);
    if (!dataset) return ReportStatus("constraints", s);
    // Progress by phase: the matching reports no fraction of its own.
    Progress progress("constraints", *quiet);
    progress.Update(0, "matching");
    s = GenerateLoopClosures(*dataset, rc.frontend, rc.loop_closure, &cs, &sum);
    ConstraintScore score;
    if (s.ok()) {
      progress.Update(1, "scoring");
      s = ScoreConstraints(*dataset, sum, cs, &score);
    }
    if (s.ok()) s = WriteFileAtomically(*out, ConstraintsToCsv(cs));
    if (s.ok()) progress.Update(1, "done");
    progress.Done();
    if (!s.ok()) return ReportStatus("constraints", s);
    const nlohmann::json j = ConstraintSummaryJson(sum, score);
    std::cout << j.dump() << "\n";
    return 0;
  };
}

}  // namespace auvslam
