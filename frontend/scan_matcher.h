// 2D scan matching against a binarised occupancy (sub)map, behind one
// interface: input a scan (points in the body frame), a prior pose and a
// search window; output the pose, its covariance, the score and a summary.
//   exhaustive  every pose on a grid over the window (Mu et al. 2022 Table 1
//   baseline) ga          genetic algorithm alone (Mu et al. 2022 §3.3
//   baseline) pso-ga      Mu et al. 2022 §3.3: worse half dropped, single-point
//   crossover,
//               PSO-driven mutation that keeps only improving individuals
//   bnb         multi-resolution correlative matching with branch and bound
//               (Olson 2009; Hess et al. 2016): exact over the window's grid
// Any of them can be followed by a Ceres refinement of the pose on a
// bicubically interpolated, smoothed map (`refine`).
// Fitness (Mu et al. 2022 §3.3) = disagreement between the scan grid placed by
// an individual and the binarised local submap: the fraction of scan points
// that do not land on an occupied cell (lower is better).
#ifndef AUVSLAM_FRONTEND_SCAN_MATCHER_H_
#define AUVSLAM_FRONTEND_SCAN_MATCHER_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "datasets/se2.h"
#include "datasets/status.h"
#include "frontend/occupancy_grid.h"

namespace auvslam {

struct ScanMatchRequest {
  const std::vector<Eigen::Vector2d>* points_body = nullptr;
  SE2 prior;
  Eigen::Vector3d window =
      Eigen::Vector3d(2.0, 2.0, 0.2);  // +- x_m, y_m, yaw_rad
  uint64_t seed = 1;                   // randomised matchers
};

struct ScanMatchSummary {
  int iterations = 0;
  long evaluations = 0;
  double time_s = 0;
};

struct ScanMatchResult {
  bool success = false;
  SE2 pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  double score = 0;  // fraction of points on occupied cells, in [0, 1]
  ScanMatchSummary summary;
};

struct ScanMatcherOptions {
  std::string method = "pso-ga";  // exhaustive | ga | pso-ga | bnb
  // Exhaustive: translation step = the map resolution times this, yaw step
  // chosen so the farthest point moves by one such step.
  double exhaustive_step_cells = 1.0;
  // > 0: the grid is coarsened (all three steps scaled alike) until the
  // search, its plateau centre and its covariance (245 poses around the best)
  // take at most this many evaluations. Mu et al. 2022 §3.3: the exhaustive
  // method's candidates are "set up in advance" within a computing budget; set
  // it to another matcher's evaluations per match to compare at equal cost. 0
  // (default): no limit; otherwise at least 300.
  long exhaustive_max_evaluations = 0;
  // GA / PSO-GA.
  // The search width, for windows up to +-1 m, scaled up with the window's
  // half-width in metres: more individuals beat more generations
  // (docs/BENCHMARKS.md, "Scan matchers").
  int population = 160;
  int generations = 10;
  double mutation_std_fraction = 0.1;  // GA mutation, of the window
  double pso_inertia = 0.6, pso_c1 = 1.5, pso_c2 = 1.5;
  // Branch and bound: number of precomputed resolutions (2^levels cells).
  int bnb_levels = 5;
  // Ceres refinement after the search (continuous pose, sub-cell).
  bool refine = false;
  // A match is a success when at least this fraction of points agrees.
  double min_score = 0.5;
  static bool IsMethod(const std::string& m) {
    return m == "exhaustive" || m == "ga" || m == "pso-ga" || m == "bnb";
  }
  // The field list (datasets/config_binder.h), keys named as the fields. The
  // loop-closure and ekf options expose a subset of these under their own
  // keys (`matcher`, ...) and check those where they bind them.
  template <class B>
  void Bind(B& b) {
    b.OneOf("method", &method, {"exhaustive", "ga", "pso-ga", "bnb"});
    b.Field("exhaustive_step_cells", &exhaustive_step_cells);
    b.Check(exhaustive_step_cells > 0, "exhaustive_step_cells", "must be > 0");
    b.Field("exhaustive_max_evaluations", &exhaustive_max_evaluations);
    b.Check(
        exhaustive_max_evaluations == 0 || exhaustive_max_evaluations >= 300,
        "exhaustive_max_evaluations",
        "must be 0 or >= 300 (its covariance alone takes 245)");
    b.Field("population", &population);
    b.Check(population >= 4, "population", "must be >= 4");
    b.Field("generations", &generations);
    b.Check(generations >= 1, "generations", "must be >= 1");
    b.Field("mutation_std_fraction", &mutation_std_fraction);
    b.Field("pso_inertia", &pso_inertia);
    b.Field("pso_c1", &pso_c1);
    b.Field("pso_c2", &pso_c2);
    b.Field("bnb_levels", &bnb_levels);
    b.Field("refine", &refine);
    b.Field("min_score", &min_score);
    b.Check(min_score >= 0 && min_score <= 1, "min_score", "must be in [0, 1]");
  }
};

class ScanMatcher {
 public:
  virtual ~ScanMatcher() = default;
  static std::unique_ptr<ScanMatcher> Create(const ScanMatcherOptions& options);
  virtual ScanMatchResult Match(const BinaryGrid& map,
                                const ScanMatchRequest& request) const = 0;
};

// Gauss-Newton/LM refinement (Ceres) of `pose` maximising the bicubic
// interpolation of the map smoothed by a Gaussian of `blur_cells`:
// residuals 1 - M(T p) for every point.
SE2 RefinePose(const BinaryGrid& map,
               const std::vector<Eigen::Vector2d>& points, const SE2& pose,
               double blur_cells = 1.0);

// Fraction of `points` (placed at `pose`) that fall on occupied cells.
double MatchScore(const BinaryGrid& map,
                  const std::vector<Eigen::Vector2d>& points, const SE2& pose);

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_SCAN_MATCHER_H_
