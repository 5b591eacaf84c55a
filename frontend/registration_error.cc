#include "frontend/registration_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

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
// and size. false when there are no soundings.
bool SetUpGrid(const std::vector<GeoPing>& pings, double cell_m,
               RegistrationErrorResult* r) {
  float xmin = std::numeric_limits<float>::max(), ymin = xmin, xmax = -xmin,
        ymax = -xmin;
  for (const GeoPing& p : pings)
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      xmin = std::min(xmin, s.x()), xmax = std::max(xmax, s.x());
      ymin = std::min(ymin, s.y()), ymax = std::max(ymax, s.y());
      ++r->soundings;
    }
  if (r->soundings == 0) return false;
  r->x0_m = std::floor(xmin / cell_m) * cell_m;
  r->y0_m = std::floor(ymin / cell_m) * cell_m;
  r->nx = static_cast<int>(std::floor((xmax - r->x0_m) / cell_m)) + 1;
  r->ny = static_cast<int>(std::floor((ymax - r->y0_m) / cell_m)) + 1;
  return true;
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
// submap. Sets r->submaps.
std::vector<Tagged> SegmentIntoSubmaps(const std::vector<GeoPing>& pings,
                                       const RegistrationErrorOptions& o,
                                       RegistrationErrorResult* r) {
  const size_t ncells = static_cast<size_t>(r->nx) * r->ny;
  // When each cell was first observed (by any submap).
  std::vector<double> first_seen(ncells,
                                 std::numeric_limits<double>::infinity());
  std::vector<Tagged> tagged;
  tagged.reserve(r->soundings);
  int submap = 0;
  bool overlapping = false;
  std::vector<uint32_t> cells;
  for (const GeoPing& p : pings) {
    cells.clear();
    int old_hits = 0;
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      const uint32_t c = CellOf(s, o.cell_m, *r);
      cells.push_back(c);
      if (first_seen[c] < p.t.seconds() - o.revisit_min_s) ++old_hits;
    }
    if (cells.empty()) continue;
    const bool now_overlapping = old_hits >= o.overlap_fraction * cells.size();
    if (now_overlapping && !overlapping) ++submap;
    overlapping = now_overlapping;
    size_t k = 0;
    for (const Eigen::Vector3f& s : p.points) {
      if (!s.allFinite()) continue;
      const uint32_t c = cells[k++];
      first_seen[c] = std::min(first_seen[c], p.t.seconds());
      tagged.push_back({c, submap, s.z()});
    }
  }
  r->submaps = submap + 1;
  return tagged;
}

// One submap's soundings in a cell: tagged[begin, end), sorted by depth.
struct Run {
  size_t begin, end;
  double mean;
};

// The difference of two submaps in a cell (options.statistic): their mean
// depths', or the minimum |za - zb| of two sorted lists (one merge pass).
double SubmapDifference(const std::vector<Tagged>& tagged, const Run& u,
                        const Run& v, bool use_min) {
  if (!use_min) return std::fabs(u.mean - v.mean);
  double d = std::numeric_limits<double>::infinity();
  size_t i = u.begin, j = v.begin;
  while (i < u.end && j < v.end) {
    d = std::min(d, static_cast<double>(std::fabs(tagged[i].z - tagged[j].z)));
    (tagged[i].z < tagged[j].z) ? ++i : ++j;
  }
  return d;
}

// Algorithm 5 lines 4-5: per cell, the per-submap depth sets, their
// pairwise differences and the maximum over pairs; the cell's mean depth.
void CellErrors(std::vector<Tagged>* tagged_in, bool use_min,
                RegistrationErrorResult* r) {
  std::vector<Tagged>& tagged = *tagged_in;
  std::sort(tagged.begin(), tagged.end(), [](const Tagged& a, const Tagged& b) {
    if (a.cell != b.cell) return a.cell < b.cell;
    if (a.submap != b.submap) return a.submap < b.submap;
    return a.z < b.z;
  });
  const size_t ncells = static_cast<size_t>(r->nx) * r->ny;
  r->cell_error_m.assign(ncells, std::numeric_limits<float>::quiet_NaN());
  r->depth_m.assign(ncells, std::numeric_limits<float>::quiet_NaN());
  std::vector<Run> runs;
  double sum = 0;
  for (size_t a = 0; a < tagged.size();) {
    size_t b = a;
    while (b < tagged.size() && tagged[b].cell == tagged[a].cell) ++b;
    runs.clear();
    double zsum = 0;
    for (size_t k = a; k < b; ++k) zsum += tagged[k].z;
    r->depth_m[tagged[a].cell] = static_cast<float>(zsum / (b - a));
    for (size_t k = a; k < b;) {
      size_t e = k;
      double m = 0;
      while (e < b && tagged[e].submap == tagged[k].submap) m += tagged[e++].z;
      runs.push_back({k, e, m / (e - k)});
      k = e;
    }
    if (runs.size() >= 2) {
      double cell_err = 0;
      for (size_t u = 0; u < runs.size(); ++u)
        for (size_t v = u + 1; v < runs.size(); ++v)
          cell_err = std::max(
              cell_err, SubmapDifference(tagged, runs[u], runs[v], use_min));
      r->cell_error_m[tagged[a].cell] = static_cast<float>(cell_err);
      r->errors_m.push_back(cell_err);
      sum += cell_err;
      r->max_m = std::max(r->max_m, cell_err);
    }
    a = b;
  }
  r->cells_with_overlap = static_cast<long>(r->errors_m.size());
  r->mean_m = r->errors_m.empty() ? 0.0 : sum / r->errors_m.size();
}

}  // namespace

// Barkby et al. 2012 §3.8, Algorithm 5.
Status ComputeRegistrationError(const std::vector<GeoPing>& pings,
                                const RegistrationErrorOptions& o,
                                RegistrationErrorResult* r) {
  AUVSLAM_CHECK(o.cell_m > 0);  // validated when read (Bind)
  *r = RegistrationErrorResult();
  r->cell_m = o.cell_m;
  if (!SetUpGrid(pings, o.cell_m, r)) return Status::Ok();
  std::vector<Tagged> tagged = SegmentIntoSubmaps(pings, o, r);
  CellErrors(&tagged, o.statistic == "min", r);
  return Status::Ok();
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

Status GeoreferenceDatasetPings(const Dataset& dataset, const PoseAt& pose_at,
                                std::vector<GeoPing>* pings) {
  Status s;
  auto reader = dataset.Read(&s, {StreamKind::kMultibeam});
  if (!reader) return s;
  const StreamInfo* info = reader->manifest().Find(StreamKind::kMultibeam);
  if (!info)
    return Status::InvalidInput(dataset.dir() +
                                ": the dataset has no multibeam stream");
  pings->clear();
  Event e;
  while (reader->Next(&e)) {
    const auto* ping = std::get_if<MultibeamPing>(&e.record);
    if (!ping) continue;
    const std::optional<SE3> pose = pose_at(ping->t);
    if (!pose) continue;
    GeoPing g;
    g.t = ping->t;
    GeoreferencePing(*ping, *pose, info->mount, &g.points);
    pings->push_back(std::move(g));
  }
  return reader->status();
}

}  // namespace auvslam
