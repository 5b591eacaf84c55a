// Map registration error (Barkby et al. 2012 §3.8, Algorithm 5, after Roman &
// Singh 2006): a measure of a bathymetric map's self-consistency that needs no
// ground truth. The soundings, georeferenced with a trajectory, are split
// into submaps: a new submap starts every time the swath is about to overlap
// previously explored terrain. In each grid cell seen by two or more
// submaps, the difference between two submaps is their depth difference in
// that cell (options.statistic), and the cell's error is the maximum of
// these over submap pairs. The map's error is the mean over
// those cells.
//
// It scores any trajectory the same way (the evaluation calls it for every
// backend) and the particle filter's offline final particle selection uses
// it on each candidate particle's trajectory.
#ifndef AUVSLAM_FRONTEND_REGISTRATION_ERROR_H_
#define AUVSLAM_FRONTEND_REGISTRATION_ERROR_H_

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "datasets/manifest.h"
#include "datasets/se3.h"
#include "datasets/sensors.h"
#include "datasets/status.h"
#include "datasets/time.h"

namespace auvslam {

struct RegistrationErrorOptions {
  double cell_m = 1.0;  // grid cell size of the error map, m
  // Terrain first observed more than this long before the current ping
  // counts as "previously explored" (shorter gaps are the same pass, e.g.
  // the inside of a turn), s.
  double revisit_min_s = 60.0;
  // A ping overlaps previously explored terrain when at least this fraction
  // of its soundings fall in cells explored by an older submap.
  double overlap_fraction = 0.05;
  // "mean" (default): the difference of the two submaps' mean depths in the
  // cell; "min": Algorithm 5 read literally, the minimum sounding-to-sounding
  // depth difference. With dense, noisy soundings (several per cell per
  // submap, 1 % range noise) the minimum is dominated by the noise and
  // cannot tell ground truth from dead reckoning; the mean can
  // (docs/BENCHMARKS.md, "Map registration error").
  std::string statistic = "mean";
  template <class B>
  void Bind(B& b) {
    b.Field("cell_m", &cell_m);
    b.Field("revisit_min_s", &revisit_min_s);
    b.Field("overlap_fraction", &overlap_fraction);
    b.Field("statistic", &statistic);
    b.Check(cell_m > 0, "cell_m", "must be > 0");
    b.Check(revisit_min_s >= 0, "revisit_min_s", "must be >= 0");
    b.Check(overlap_fraction > 0 && overlap_fraction <= 1, "overlap_fraction",
            "must be in (0, 1]");
    b.Check(statistic == "min" || statistic == "mean", "statistic",
            "must be min or mean");
  }
};

// Block averages of a grid's finite values (the report's maps): block
// (a, b) averages cells [a f, (a + 1) f) x [b f, (b + 1) f) of a grid of
// cells_x x cells_y cells, f the smallest factor that leaves at most
// max_blocks blocks a side. Cells are added in cell order (row-major by j)
// so that a block's sum is the same however the grid is held.
struct BlockAverages {
  int factor = 1;
  int nx = 0, ny = 0;       // blocks
  std::vector<double> sum;  // per block, row-major by b
  std::vector<int> count;   // finite values per block
  void Reset(int cells_x, int cells_y, int max_blocks);
  void Add(int i, int j, float v) {  // cell (i, j); non-finite skipped
    if (!std::isfinite(v)) return;
    const size_t k = static_cast<size_t>(j / factor) * nx + i / factor;
    sum[k] += v, ++count[k];
  }
};

// How the computation holds its memory and returns its grids; no effect on
// any number.
struct RegistrationErrorLayout {
  // 0: the full-resolution grids (cell_error_m, depth_m); > 0: their block
  // averages instead (cell_error_blocks, depth_blocks), at most this many
  // blocks a side.
  int max_blocks = 0;
  // With the `mean` statistic, the per-cell statistics of at most this many
  // cells at a time (0: no limit): a larger grid is scored in bands of
  // rows, one pass over the pings each, after a pass for the submaps.
  size_t max_cells_per_pass = 0;
};

// One ping's soundings in the world frame (x, y, z down), in ping order.
struct GeoPing {
  Time t;
  std::vector<Eigen::Vector3f> points;
};

struct RegistrationErrorResult {
  double mean_m = 0;  // mean of the cell errors (0 when no overlap)
  double max_m = 0;
  long cells_with_overlap = 0;
  int submaps = 0;
  long soundings = 0;
  // Per-cell error map (NaN where fewer than two submaps), cell (i, j)
  // centred at x0 + (i + 0.5) cell, y0 + (j + 0.5) cell; row-major by j.
  double x0_m = 0, y0_m = 0, cell_m = 1;
  int nx = 0, ny = 0;
  std::vector<float> cell_error_m;
  std::vector<float>
      depth_m;  // mean sounding depth per cell (NaN: none), the map

  // With RegistrationErrorLayout::max_blocks > 0, instead of the two
  // grids above (left empty): their block averages.
  BlockAverages cell_error_blocks, depth_blocks;

  std::vector<double> errors_m;  // the cell errors, for histograms
};

using GeoPingVisitor = std::function<void(const GeoPing&)>;
// A replayable stream of georeferenced pings in time order: each call
// visits the same pings in the same order (a ping is only valid during its
// visit), then returns the stream's status.
using GeoPingSource = std::function<Status(const GeoPingVisitor&)>;

// Algorithm 5 on georeferenced pings (time-ordered), with options as
// RegistrationErrorOptions::Bind accepts them. Reads `source` twice (the
// grid's extent, then the submaps and cell statistics) and holds no
// soundings with the `mean` statistic: per grid cell 20 bytes (its first
// observation, depth sum, count and submap), 32 more for a cell seen by
// two or more submaps; `min` holds 12 bytes per sounding besides. With
// layout.max_cells_per_pass below the grid's cells (`mean` only), the
// submaps take a pass of their own (4 bytes a cell) and the statistics
// (16 bytes a cell, 32 more for one seen twice) one pass per band of rows.
Status ComputeRegistrationError(const GeoPingSource& source,
                                const RegistrationErrorOptions& options,
                                RegistrationErrorResult* result,
                                const RegistrationErrorLayout& layout = {});
// The same on pings held in memory.
Status ComputeRegistrationError(const std::vector<GeoPing>& pings,
                                const RegistrationErrorOptions& options,
                                RegistrationErrorResult* result,
                                const RegistrationErrorLayout& layout = {});

// Vehicle pose (body in world) at a time, or nothing outside the trajectory.
using PoseAt = std::function<std::optional<SE3>(Time)>;

// Soundings of one ping in the world frame: body pose * mount * beam.
// Beams with quality <= 0 or range <= 0 are skipped.
void GeoreferencePing(const MultibeamPing& ping, const SE3& body_in_world,
                      const SensorMount& mount,
                      std::vector<Eigen::Vector3f>* points);

// Interpolates a time-ordered trajectory (linear in translation, slerp in
// rotation); nothing outside [first, last].
PoseAt InterpolatingPoseAt(const std::vector<std::pair<Time, SE3>>* trajectory);

// The dataset's multibeam stream, each ping georeferenced with `pose_at`
// as it is read (pings outside the trajectory are skipped); `dataset` must
// outlive the source. Error when the dataset has no multibeam stream.
GeoPingSource DatasetPingSource(const Dataset& dataset, PoseAt pose_at);

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_REGISTRATION_ERROR_H_
