#include "frontend/registration_error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "datasets/check.h"
#include "datasets/dataset.h"
#include "frontend/swath_raytrace.h"

namespace auvslam {

namespace {

// A sounding's cell, the submap it belongs to, and its depth.
struct Tagged {
  uint32_t cell;
  int32_t submap;
  float z;
};

// The error grid over the soundings' bounding box: r's soundings, origin
// and size (first pass over the pings). false when there are no soundings.
Status SetUpGrid(const GeoPingSource& source, double cell_m,
                 RegistrationErrorResult* r, bool* any) {
  float xmin = std::numeric_limits<float>::max(), ymin = xmin, xmax = -xmin,
        ymax = -xmin;
  if (Status s = source([&](const GeoPing& p) {
        for (const Eigen::Vector3f& q : p.points) {
          if (!q.allFinite()) continue;
          xmin = std::min(xmin, q.x()), xmax = std::max(xmax, q.x());
          ymin = std::min(ymin, q.y()), ymax = std::max(ymax, q.y());
          ++r->soundings;
        }
      });
      !s.ok())
    return s;
  *any = r->soundings > 0;
  if (!*any) return Status::Ok();
  r->x0_m = std::floor(xmin / cell_m) * cell_m;
  r->y0_m = std::floor(ymin / cell_m) * cell_m;
  r->nx = static_cast<int>(std::floor((xmax - r->x0_m) / cell_m)) + 1;
  r->ny = static_cast<int>(std::floor((ymax - r->y0_m) / cell_m)) + 1;
  return Status::Ok();
}

uint32_t CellOf(const Eigen::Vector3f& s, double cell_m,
                const RegistrationErrorResult& r) {
  const int i = std::clamp(
      static_cast<int>(std::floor((s.x() - r.x0_m) / cell_m)), 0, r.nx - 1);
  const int j = std::clamp(
      static_cast<int>(std::floor((s.y() - r.y0_m) / cell_m)), 0, r.ny - 1);
  return static_cast<uint32_t>(static_cast<size_t>(j) * r.nx + i);
}

// Algorithm 5 line 3: the soundings segmented into submaps, a new submap
// every time the swath is about to overlap terrain explored by an older
// submap (second pass over the pings). Calls sounding(cell, submap, z) for
// every finite sounding in ping order; submaps never decrease along it.
// Sets r->submaps.
class Segmenter {
 public:
  Segmenter(const RegistrationErrorOptions& o, const RegistrationErrorResult& r)
      : o_(o),
        r_(r),
        first_ping_(static_cast<size_t>(r.nx) * r.ny, kNever) {}

  template <class F>
  void Add(const GeoPing& p, const F& sounding) {
    cells_.clear();
    int old_hits = 0;
    const double t = p.t.seconds();
    // The cells first observed (by any submap) before t - revisit_min_s;
    // pings come in time order, so a cell's first ping has its earliest time.
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      const uint32_t c = CellOf(s, o_.cell_m, r_);
      cells_.push_back(c);
      if (first_ping_[c] != kNever &&
          ping_t_[first_ping_[c]] < t - o_.revisit_min_s)
        ++old_hits;
    }
    if (cells_.empty()) return;
    const bool now_overlapping =
        old_hits >= o_.overlap_fraction * cells_.size();
    if (now_overlapping && !overlapping_) ++submap_;
    overlapping_ = now_overlapping;
    // A cell first seen by this ping keeps the earliest time: the time of
    // the first ping that saw it unless a later ping is earlier (which
    // time-ordered pings never are; min keeps the held computation's rule).
    const uint32_t ping = static_cast<uint32_t>(ping_t_.size());
    ping_t_.push_back(t);
    size_t k = 0;
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      const uint32_t c = cells_[k++];
      if (first_ping_[c] == kNever || t < ping_t_[first_ping_[c]])
        first_ping_[c] = ping;
      sounding(c, submap_, s.z());
    }
  }
  int submaps() const { return submap_ + 1; }
  // The ping (index among those with soundings) that first saw cell c.
  uint32_t first_ping(uint32_t c) const { return first_ping_[c]; }

 private:
  static constexpr uint32_t kNever = std::numeric_limits<uint32_t>::max();
  const RegistrationErrorOptions& o_;
  const RegistrationErrorResult& r_;
  std::vector<uint32_t> first_ping_;  // per cell: index into ping_t_
  std::vector<double> ping_t_;        // times of the pings with soundings
  std::vector<uint32_t> cells_;
  int submap_ = 0;
  bool overlapping_ = false;
};

// One submap's soundings in a cell: tagged[begin, end), sorted by depth.
struct Run {
  size_t begin, end;
};

// The minimum |za - zb| of two sorted lists (one merge pass).
double MinDifference(const std::vector<Tagged>& tagged, const Run& u,
                     const Run& v) {
  double d = std::numeric_limits<double>::infinity();
  size_t i = u.begin, j = v.begin;
  while (i < u.end && j < v.end) {
    d = std::min(d, static_cast<double>(std::fabs(tagged[i].z - tagged[j].z)));
    (tagged[i].z < tagged[j].z) ? ++i : ++j;
  }
  return d;
}

// The cells' depths and errors into r as they are found, in cell order:
// the full-resolution grids, or their block averages (max_blocks > 0).
// Each grid is made by its Start call (again: kept).
class CellSink {
 public:
  CellSink(int max_blocks, RegistrationErrorResult* r)
      : max_blocks_(max_blocks), r_(r) {}

  void StartDepths() { Start(&r_->depth_m, &r_->depth_blocks); }
  // `more`: how many errors are to come (a reservation).
  void StartErrors(size_t more = 0) {
    Start(&r_->cell_error_m, &r_->cell_error_blocks);
    r_->errors_m.reserve(r_->errors_m.size() + more);
  }
  void Depth(size_t cell, float z) {
    if (max_blocks_ > 0)
      r_->depth_blocks.Add(static_cast<int>(cell % r_->nx),
                           static_cast<int>(cell / r_->nx), z);
    else
      r_->depth_m[cell] = z;
  }
  void Error(size_t cell, double cell_err, double* sum) {
    const float e = static_cast<float>(cell_err);
    if (max_blocks_ > 0)
      r_->cell_error_blocks.Add(static_cast<int>(cell % r_->nx),
                                static_cast<int>(cell / r_->nx), e);
    else
      r_->cell_error_m[cell] = e;
    r_->errors_m.push_back(cell_err);
    *sum += cell_err;
    r_->max_m = std::max(r_->max_m, cell_err);
  }

 private:
  void Start(std::vector<float>* grid, BlockAverages* blocks) {
    if (max_blocks_ > 0) {
      if (blocks->nx == 0) blocks->Reset(r_->nx, r_->ny, max_blocks_);
    } else if (grid->empty()) {
      grid->assign(static_cast<size_t>(r_->nx) * r_->ny,
                   std::numeric_limits<float>::quiet_NaN());
    }
  }
  int max_blocks_;
  RegistrationErrorResult* r_;
};

// Algorithm 5 lines 4-5 with the `min` statistic: per cell, the per-submap
// depth sets, their pairwise minimum differences and the maximum over
// pairs; the cell's mean depth. Needs every sounding (12 bytes each).
void CellErrorsMin(std::vector<Tagged>* tagged_in, double* sum,
                   CellSink* out) {
  std::vector<Tagged>& tagged = *tagged_in;
  std::sort(tagged.begin(), tagged.end(), [](const Tagged& a, const Tagged& b) {
    if (a.cell != b.cell) return a.cell < b.cell;
    if (a.submap != b.submap) return a.submap < b.submap;
    return a.z < b.z;
  });
  std::vector<Run> runs;
  for (size_t a = 0; a < tagged.size();) {
    size_t b = a;
    while (b < tagged.size() && tagged[b].cell == tagged[a].cell) ++b;
    runs.clear();
    double zsum = 0;
    for (size_t k = a; k < b; ++k) zsum += tagged[k].z;
    out->Depth(tagged[a].cell, static_cast<float>(zsum / (b - a)));
    for (size_t k = a; k < b;) {
      size_t e = k;
      while (e < b && tagged[e].submap == tagged[k].submap) ++e;
      runs.push_back({k, e});
      k = e;
    }
    if (runs.size() >= 2) {
      double cell_err = 0;
      for (size_t u = 0; u < runs.size(); ++u)
        for (size_t v = u + 1; v < runs.size(); ++v)
          cell_err = std::max(cell_err, MinDifference(tagged, runs[u], runs[v]));
      out->Error(tagged[a].cell, cell_err, sum);
    }
    a = b;
  }
}

// Algorithm 5 lines 4-5 with the `mean` statistic, accumulated while the
// soundings stream by (their submaps never decrease): per cell the sum and
// count of all its depths and its latest submap; a cell seen by a second
// submap gets a record of its current submap's sum and count and the
// smallest and largest mean of its earlier submaps. The maximum over submap
// pairs of |mean_u - mean_v| is max - min (rounding is monotone, so also in
// floating point). 16 bytes per cell, 32 more per cell seen twice, instead
// of 12 per sounding. A cell's sums are in ping order (the held
// computation summed by depth): the same, since a sum of n floats in double
// is exact while log2(n) + log2(max |z| / min |z|) <= 30 (e.g. a million
// soundings in a cell between 1 m and 1 km deep).
class MeanCells {
 public:
  explicit MeanCells(size_t ncells)
      : sum_(ncells, 0.0), n_(ncells, 0), tag_(ncells, 0) {}

  // Empty statistics of `ncells` cells in the memory already held (a band
  // after another: no new allocations to fragment the heap).
  void Clear(size_t ncells) {
    sum_.assign(ncells, 0.0);
    n_.assign(ncells, 0);
    tag_.assign(ncells, 0);
    multi_.clear();
  }

  void Add(uint32_t c, int32_t submap, float z) {
    const uint32_t sub = static_cast<uint32_t>(submap);
    if (n_[c] == 0) {
      tag_[c] = sub;
    } else if (!(tag_[c] & kMulti) && tag_[c] != sub) {
      // A second submap: the first one's soundings are all the cell's so far.
      const double mean = sum_[c] / n_[c];
      tag_[c] = kMulti | static_cast<uint32_t>(multi_.size());
      multi_.push_back({0, 0, submap, mean, mean});
    }
    if (tag_[c] & kMulti) {
      Multi& m = multi_[tag_[c] & ~kMulti];
      if (m.submap != submap) {  // the latest submap is complete
        const double mean = m.sum / m.n;
        m.min_mean = std::min(m.min_mean, mean);
        m.max_mean = std::max(m.max_mean, mean);
        m.sum = 0, m.n = 0, m.submap = submap;
      }
      m.sum += z;
      ++m.n;
    }
    sum_[c] += z;
    ++n_[c];
  }

  // The cells' depths and errors into `out` (cell order; this object's
  // cell c is the grid's first_cell + c), the sum of the errors. With
  // `release`, frees the depths' sums before the error grid exists.
  void Finish(size_t first_cell, bool release, double* sum, CellSink* out) {
    const size_t ncells = n_.size();
    out->StartDepths();
    for (size_t c = 0; c < ncells; ++c)
      if (n_[c] > 0)
        out->Depth(first_cell + c, static_cast<float>(sum_[c] / n_[c]));
    if (release) std::vector<double>().swap(sum_);
    out->StartErrors(multi_.size());
    for (size_t c = 0; c < ncells; ++c) {
      if (n_[c] == 0 || !(tag_[c] & kMulti)) continue;
      const Multi& m = multi_[tag_[c] & ~kMulti];
      const double mean = m.sum / m.n;
      out->Error(first_cell + c,
                 std::max(m.max_mean, mean) - std::min(m.min_mean, mean), sum);
    }
  }

 private:
  static constexpr uint32_t kMulti = 0x80000000u;
  struct Multi {
    double sum;  // of the latest submap's depths
    uint32_t n;
    int32_t submap;             // the latest submap
    double min_mean, max_mean;  // over the earlier submaps
  };

  std::vector<double> sum_;   // of all the cell's depths
  std::vector<uint32_t> n_;   // soundings in the cell
  // The cell's only submap, or kMulti | its index in multi_.
  std::vector<uint32_t> tag_;
  std::vector<Multi> multi_;
};

// The `mean` statistic in bands of rows_per_band rows (more than one band):
// one pass for the submaps (each ping's submap, Algorithm 5 line 3), then
// one per band for its cells' statistics. Each cell sees its soundings in
// the same order as in one pass, and the bands come in cell order, so
// every number is the one-pass computation's.
Status BandedMeanCells(const GeoPingSource& source,
                       const RegistrationErrorOptions& o, size_t rows_per_band,
                       double* sum, CellSink* out, RegistrationErrorResult* r) {
  std::vector<int32_t> ping_submap;  // per ping with a finite sounding
  {
    Segmenter segmenter(o, *r);
    // The cells a later submap sees again (the errors to come: reserved
    // once, not grown band by band).
    std::vector<bool> seen_again(static_cast<size_t>(r->nx) * r->ny, false);
    size_t again = 0;
    int32_t submap = -1;
    if (Status s = source([&](const GeoPing& p) {
          submap = -1;
          segmenter.Add(p, [&](uint32_t c, int32_t sub, float) {
            submap = sub;
            const uint32_t first = segmenter.first_ping(c);
            if (!seen_again[c] && first < ping_submap.size() &&
                ping_submap[first] != sub)
              seen_again[c] = true, ++again;
          });
          if (submap >= 0) ping_submap.push_back(submap);
        });
        !s.ok())
      return s;
    r->submaps = segmenter.submaps();
    r->errors_m.reserve(again);
  }
  const size_t nx = static_cast<size_t>(r->nx);
  MeanCells cells(0);  // one band's statistics at a time, in one allocation
  for (size_t j0 = 0; j0 < static_cast<size_t>(r->ny); j0 += rows_per_band) {
    const size_t j1 = std::min<size_t>(r->ny, j0 + rows_per_band);
    const size_t first = j0 * nx, end = j1 * nx;
    cells.Clear(end - first);
    size_t ping = 0;
    if (Status s = source([&](const GeoPing& p) {
          bool any = false;
          for (const Eigen::Vector3f& q : p.points) {
            if (!q.allFinite()) continue;
            if (!any) {
              // A stream that changed between passes would misalign here.
              AUVSLAM_CHECK(ping < ping_submap.size());
              any = true;
              ++ping;
            }
            const uint32_t c = CellOf(q, o.cell_m, *r);
            if (c >= first && c < end)
              cells.Add(static_cast<uint32_t>(c - first),
                        ping_submap[ping - 1], q.z());
          }
        });
        !s.ok())
      return s;
    cells.Finish(first, false, sum, out);
  }
  return Status::Ok();
}

}  // namespace

void BlockAverages::Reset(int cells_x, int cells_y, int max_blocks) {
  factor = std::max(1, (std::max(cells_x, cells_y) + max_blocks - 1) /
                           max_blocks);
  nx = (cells_x + factor - 1) / factor;
  ny = (cells_y + factor - 1) / factor;
  sum.assign(static_cast<size_t>(nx) * ny, 0.0);
  count.assign(sum.size(), 0);
}

// Barkby et al. 2012 §3.8, Algorithm 5, in two passes over the pings: the
// grid's extent, then the submaps and the per-cell statistics (or, in
// bands, more passes: BandedMeanCells).
Status ComputeRegistrationError(const GeoPingSource& source,
                                const RegistrationErrorOptions& o,
                                RegistrationErrorResult* r,
                                const RegistrationErrorLayout& layout) {
  AUVSLAM_CHECK(o.cell_m > 0);  // validated when read (Bind)
  *r = RegistrationErrorResult();
  r->cell_m = o.cell_m;
  bool any = false;
  if (Status s = SetUpGrid(source, o.cell_m, r, &any); !s.ok() || !any)
    return s;
  const size_t ncells = static_cast<size_t>(r->nx) * r->ny;
  CellSink out(layout.max_blocks, r);
  double sum = 0;
  const size_t rows_per_band =
      layout.max_cells_per_pass == 0
          ? static_cast<size_t>(r->ny)
          : std::max<size_t>(1, layout.max_cells_per_pass / r->nx);
  if (o.statistic == "mean" && rows_per_band < static_cast<size_t>(r->ny)) {
    if (Status s = BandedMeanCells(source, o, rows_per_band, &sum, &out, r);
        !s.ok())
      return s;
  } else if (o.statistic == "min") {
    std::optional<Segmenter> segmenter(std::in_place, o, *r);
    std::vector<Tagged> tagged;
    tagged.reserve(r->soundings);
    if (Status s = source([&](const GeoPing& p) {
          segmenter->Add(p, [&](uint32_t c, int32_t submap, float z) {
            tagged.push_back({c, submap, z});
          });
        });
        !s.ok())
      return s;
    r->submaps = segmenter->submaps();
    segmenter.reset();  // its grid
    out.StartErrors();
    out.StartDepths();
    CellErrorsMin(&tagged, &sum, &out);
  } else {
    std::optional<Segmenter> segmenter(std::in_place, o, *r);
    MeanCells cells(ncells);
    if (Status s = source([&](const GeoPing& p) {
          segmenter->Add(p, [&](uint32_t c, int32_t submap, float z) {
            cells.Add(c, submap, z);
          });
        });
        !s.ok())
      return s;
    r->submaps = segmenter->submaps();
    segmenter.reset();
    cells.Finish(0, true, &sum, &out);
  }
  r->cells_with_overlap = static_cast<long>(r->errors_m.size());
  r->mean_m = r->errors_m.empty() ? 0.0 : sum / r->errors_m.size();
  return Status::Ok();
}

Status ComputeRegistrationError(const std::vector<GeoPing>& pings,
                                const RegistrationErrorOptions& o,
                                RegistrationErrorResult* r,
                                const RegistrationErrorLayout& layout) {
  return ComputeRegistrationError(
      [&pings](const GeoPingVisitor& visit) {
        for (const GeoPing& p : pings) visit(p);
        return Status::Ok();
      },
      o, r, layout);
}

void GeoreferencePing(const MultibeamPing& ping, const SE3& body,
                      const SensorMount& mount,
                      std::vector<Eigen::Vector3f>* points) {
  points->clear();
  const Eigen::Matrix3d R =
      body.rotation() * QuaternionFromRollPitchYaw(mount.rpy_rad(0),
                                                   mount.rpy_rad(1),
                                                   mount.rpy_rad(2))
                            .toRotationMatrix();
  const Eigen::Vector3d origin = body * mount.lever_arm_m;
  for (const MultibeamBeam& b : ping.beams) {
    if (b.quality <= 0 || b.range_m <= 0) continue;
    points->push_back(
        (origin + b.range_m * (R * BeamDirection(b))).cast<float>());
  }
}

PoseAt InterpolatingPoseAt(const std::vector<std::pair<Time, SE3>>* traj) {
  return [traj](Time t) -> std::optional<SE3> {
    if (traj->empty() || t < traj->front().first || traj->back().first < t)
      return std::nullopt;
    auto it = std::lower_bound(
        traj->begin(), traj->end(), t,
        [](const std::pair<Time, SE3>& p, Time x) { return p.first < x; });
    if (it == traj->begin() || it->first == t) return it->second;
    const auto& [tb, b] = *it;
    const auto& [ta, a] = *(it - 1);
    const double s = (t - ta).seconds() / (tb - ta).seconds();
    return SE3(a.quaternion().slerp(s, b.quaternion()),
               (1 - s) * a.translation() + s * b.translation());
  };
}

GeoPingSource DatasetPingSource(const Dataset& dataset, PoseAt pose_at) {
  return [&dataset, pose_at = std::move(pose_at)](const GeoPingVisitor& visit) {
    Status s;
    auto reader = dataset.Read(&s, {StreamKind::kMultibeam});
    if (!reader) return s;
    const StreamInfo* info = reader->manifest().Find(StreamKind::kMultibeam);
    if (!info)
      return Status::InvalidInput(dataset.dir() +
                                  ": the dataset has no multibeam stream");
    Event e;
    GeoPing g;  // one ping held at a time
    while (reader->Next(&e)) {
      const auto* ping = std::get_if<MultibeamPing>(&e.record);
      if (!ping) continue;
      const std::optional<SE3> pose = pose_at(ping->t);
      if (!pose) continue;
      g.t = ping->t;
      GeoreferencePing(*ping, *pose, info->mount, &g.points);
      visit(g);
    }
    return reader->status();
  };
}

}  // namespace auvslam
