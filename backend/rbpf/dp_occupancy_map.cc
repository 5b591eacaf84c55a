#include "backend/rbpf/dp_occupancy_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/parallel.h"
#include "frontend/occupancy_grid.h"

namespace auvslam {

RangeBeams RangeBeamsOf(const FlsScan& f, double max_free_range_m) {
  RangeBeams s;
  s.t = f.t;
  const double max_free = std::min<double>(f.range_max_m, max_free_range_m);
  for (size_t b = 0; b < f.bearing_rad.size(); ++b) {
    const Eigen::Vector2d dir(std::cos(f.bearing_rad[b]),
                              std::sin(f.bearing_rad[b]));
    const bool hit = f.first_return_m[b] > 0;
    s.end_body.push_back(
        dir * (hit ? std::min<double>(f.first_return_m[b], f.range_max_m)
                   : max_free));
    s.hit.push_back(hit);
  }
  return s;
}

RangeBeams RangeBeamsOf(const RangeScan2d& r, double max_free_range_m) {
  RangeBeams s;
  s.t = r.t;
  const double max_free = std::min<double>(r.range_max_m, max_free_range_m);
  for (size_t b = 0; b < r.ranges_m.size(); ++b) {
    const double a = r.angle_min_rad + b * r.angle_increment_rad;
    const Eigen::Vector2d dir(std::cos(a), std::sin(a));
    const bool hit = r.ranges_m[b] > 0 && r.ranges_m[b] < r.range_max_m;
    s.end_body.push_back(dir * (hit ? r.ranges_m[b] : max_free));
    s.hit.push_back(hit);
  }
  return s;
}

namespace {
float LogOddsOf(double p) { return static_cast<float>(std::log(p / (1 - p))); }
}  // namespace

DpOccupancyMap::DpOccupancyMap(const DpOccupancyOptions& options)
    : o_(options),
      inv_cell_(1.0 / options.cell_m),
      l_hit_(LogOddsOf(options.p_hit)),
      l_miss_(LogOddsOf(options.p_miss)) {}

const DpOccupancyMap::Cell* DpOccupancyMap::Find(int i, int j) const {
  const int ti = (i >> kTileBits) - ti0_, tj = (j >> kTileBits) - tj0_;
  if (ti < 0 || tj < 0 || ti >= ntx_ || tj >= nty_) return nullptr;
  const Tile* t = tiles_[static_cast<size_t>(tj) * ntx_ + ti].get();
  return t ? &t->cells[((j & (kTile - 1)) << kTileBits) | (i & (kTile - 1))]
           : nullptr;
}

void DpOccupancyMap::Reserve(int i0, int j0, int i1, int j1) {
  const int gi0 = i0 >> kTileBits, gj0 = j0 >> kTileBits, gi1 = i1 >> kTileBits,
            gj1 = j1 >> kTileBits;
  if (ntx_ > 0 && gi0 >= ti0_ && gj0 >= tj0_ && gi1 < ti0_ + ntx_ &&
      gj1 < tj0_ + nty_)
    return;
  // Grow with a margin of 4 tiles.
  const int ni0 = ntx_ ? std::min(ti0_, gi0 - 4) : gi0 - 4,
            nj0 = nty_ ? std::min(tj0_, gj0 - 4) : gj0 - 4;
  const int ni1 = ntx_ ? std::max(ti0_ + ntx_, gi1 + 5) : gi1 + 5,
            nj1 = nty_ ? std::max(tj0_ + nty_, gj1 + 5) : gj1 + 5;
  std::vector<std::unique_ptr<Tile>> grown(static_cast<size_t>(ni1 - ni0) *
                                           (nj1 - nj0));
  for (int b = 0; b < nty_; ++b)
    for (int a = 0; a < ntx_; ++a)
      grown[static_cast<size_t>(tj0_ + b - nj0) * (ni1 - ni0) +
            (ti0_ + a - ni0)] =
          std::move(tiles_[static_cast<size_t>(b) * ntx_ + a]);
  tiles_ = std::move(grown);
  ti0_ = ni0, tj0_ = nj0, ntx_ = ni1 - ni0, nty_ = nj1 - nj0;
}

// Call only inside the reserved directory (no growth: other threads read it);
// creates the tile if missing (single-threaded callers only).
DpOccupancyMap::Cell* DpOccupancyMap::FindOrCreate(int i, int j) {
  auto& t = tiles_[static_cast<size_t>((j >> kTileBits) - tj0_) * ntx_ +
                   ((i >> kTileBits) - ti0_)];
  if (!t) t = std::make_unique<Tile>();
  return &t->cells[((j & (kTile - 1)) << kTileBits) | (i & (kTile - 1))];
}

const DpOccupancyMap::Entry* DpOccupancyMap::Deepest(const AncestryTree& tree,
                                                     Node node, const Cell& c) {
  // Ids grow with depth: the lineage's last entry is its deepest, and no
  // entry of a larger id than `node` is in its lineage.
  auto end = c.e.end();
  if (!c.e.empty() && c.e.back().node > node)
    end = std::upper_bound(c.e.begin(), c.e.end(), node,
                           [](Node n, const Entry& e) { return n < e.node; });
  for (auto it = end; it != c.e.begin();) {
    --it;
    if (tree.IsAncestorOrSelf(it->node, node)) return &*it;
  }
  return nullptr;
}

bool DpOccupancyMap::LogOdds(const AncestryTree& tree, Node leaf, int i, int j,
                             float* l) const {
  const Cell* c = Find(i, j);
  const Entry* e = c ? Deepest(tree, leaf, *c) : nullptr;
  *l = e ? e->l : 0.0f;
  return e != nullptr;
}

int DpOccupancyMap::EntriesIn(int i, int j) const {
  const Cell* c = Find(i, j);
  return c ? static_cast<int>(c->e.size()) : 0;
}

int DpOccupancyMap::Apply(const AncestryTree& tree, Node node, Cell* c,
                          float delta, std::vector<Cell*>* cells) const {
  Entry* deepest = const_cast<Entry*>(Deepest(tree, node, *c));
  const float before = deepest ? deepest->l : 0.0f;
  // eq. (6), clamped: l_t = l_{t-1} + inverse_sensor_model - l_0 (l_0 = 0).
  const float after = std::clamp(before + delta, static_cast<float>(o_.l_min),
                                 static_cast<float>(o_.l_max));
  if (deepest && deepest->node == node) {
    deepest->l = after;
    return 0;
  }
  if (deepest && after == before)
    return 0;  // saturated: the ancestor's value stands
  auto it = std::lower_bound(c->e.begin(), c->e.end(), node,
                             [](const Entry& e, Node n) { return e.node < n; });
  c->e.insert(it, {node, after});
  cells->push_back(c);
  return 1;
}

void DpOccupancyMap::ScanUpdates(const SE2& pose, const RangeBeams& scan,
                                 std::vector<Update>* out,
                                 std::vector<uint32_t>* stamp,
                                 uint32_t* serial) const {
  out->clear();
  int i0, j0;
  CellOf(pose.translation(), &i0, &j0);
  double reach = 0;
  for (const auto& e : scan.end_body) reach = std::max(reach, e.norm());
  const int H = static_cast<int>(std::ceil(reach * inv_cell_)) + 2,
            W = 2 * H + 1;
  if (stamp->size() < static_cast<size_t>(W) * W)
    stamp->assign(static_cast<size_t>(W) * W, 0);
  if (++*serial == 0) std::fill(stamp->begin(), stamp->end(), 0), *serial = 1;
  const uint32_t s = *serial;
  auto first = [&](int i, int j) {
    uint32_t& m = (*stamp)[static_cast<size_t>(j - j0 + H) * W + (i - i0 + H)];
    if (m == s) return false;
    m = s;
    return true;
  };
  thread_local std::vector<std::pair<int, int>> ray;
  thread_local std::vector<std::pair<int, int>> ends;
  ends.resize(scan.size());
  for (size_t b = 0; b < scan.size(); ++b) {
    CellOf(pose * scan.end_body[b], &ends[b].first, &ends[b].second);
    // eq. (7): a cell where a return lies is a hit for this scan.
    if (scan.hit[b] && first(ends[b].first, ends[b].second))
      out->push_back({ends[b].first, ends[b].second, l_hit_, nullptr});
  }
  for (size_t b = 0; b < scan.size(); ++b) {
    BresenhamLine(i0, j0, ends[b].first, ends[b].second, &ray);
    // ... and a cell only crossed by beams (or a no-return end) a miss.
    for (const auto& [i, j] : ray)
      if (first(i, j)) out->push_back({i, j, l_miss_, nullptr});
  }
}

void DpOccupancyMap::Insert(const AncestryTree& tree, Node node,
                            const SE2& pose, const RangeBeams& scan) {
  InsertMany(tree, {{node, pose}}, scan, 1);
}

void DpOccupancyMap::InsertMany(const AncestryTree& tree,
                                const std::vector<std::pair<Node, SE2>>& owners,
                                const RangeBeams& scan, int threads) {
  if (owners.empty() || scan.size() == 0) return;
  const int T = std::max(1, threads);
  const size_t O = owners.size();
  if (stamp_.size() < static_cast<size_t>(T))
    stamp_.resize(T), serial_.resize(T, 0);
  // The directory covers every cell a beam can reach (no growth in threads).
  double reach = 0;
  for (const auto& e : scan.end_body) reach = std::max(reach, e.norm());
  int i0 = std::numeric_limits<int>::max(), j0 = i0,
      i1 = std::numeric_limits<int>::min(), j1 = i1;
  for (const auto& [node, pose] : owners) {
    int a, b, c, d;
    CellOf(pose.translation() - Eigen::Vector2d::Constant(reach + o_.cell_m),
           &a, &b);
    CellOf(pose.translation() + Eigen::Vector2d::Constant(reach + o_.cell_m),
           &c, &d);
    i0 = std::min(i0, a), j0 = std::min(j0, b), i1 = std::max(i1, c),
    j1 = std::max(j1, d);
  }
  Reserve(i0, j0, i1, j1);
  // Each owner's updates (independent of the thread count), with the cells
  // of existing tiles; missing tiles are created afterwards, serially.
  if (lists_.size() < O) lists_.resize(O);
  std::vector<char> missing(O, 0);
  ParallelFor(T, T, [&](int tb, int te) {
    for (int t = tb; t < te; ++t)
      for (size_t o = t; o < O; o += T) {
        ScanUpdates(owners[o].second, scan, &lists_[o], &stamp_[t],
                    &serial_[t]);
        for (Update& u : lists_[o]) {
          u.cell = const_cast<Cell*>(Find(u.i, u.j));
          if (!u.cell) missing[o] = 1;
        }
      }
  });
  for (size_t o = 0; o < O; ++o)
    if (missing[o])
      for (Update& u : lists_[o])
        if (!u.cell) u.cell = FindOrCreate(u.i, u.j);
  for (const auto& [node, pose] : owners) CellsOf(node);
  // The updates are applied on this thread, owner by owner: splitting them
  // over threads by cell blocks costs more in allocation and cache traffic
  // between the threads than it saves.
  for (size_t o = 0; o < O; ++o) {
    std::vector<Cell*>& list = cells_of_[owners[o].first];
    for (const Update& u : lists_[o])
      entries_ += Apply(tree, owners[o].first, u.cell, u.delta, &list);
  }
}

void DpOccupancyMap::Merge(Node child, Node into) {
  if (static_cast<size_t>(child) >= cells_of_.size()) return;
  std::vector<Cell*> moved = std::move(cells_of_[child]);
  cells_of_[child].clear();
  std::vector<Cell*>& target = CellsOf(into);
  auto by_node = [](const Entry& e, Node n) { return e.node < n; };
  for (Cell* c : moved) {
    auto ce = std::lower_bound(c->e.begin(), c->e.end(), child, by_node);
    if (ce == c->e.end() || ce->node != child) continue;
    const float l = ce->l;
    c->e.erase(ce);
    auto pe = std::lower_bound(c->e.begin(), c->e.end(), into, by_node);
    if (pe != c->e.end() && pe->node == into) {
      pe->l = l;  // the only child's value is the lineage's latest
      --entries_;
    } else {
      c->e.insert(pe, {into, l});
      target.push_back(c);
    }
  }
}

void DpOccupancyMap::Remove(Node node) {
  if (dead_.size() <= static_cast<size_t>(node)) dead_.resize(node + 1, 0);
  dead_[node] = 1;
  if (static_cast<size_t>(node) >= cells_of_.size()) return;
  for (Cell* c : cells_of_[node]) {
    if (c->mark == epoch_) continue;  // listed already
    c->mark = epoch_;
    dirty_.push_back(c);
  }
  std::vector<Cell*>().swap(cells_of_[node]);
}

void DpOccupancyMap::Settle() {
  ++epoch_;
  for (Cell* c : dirty_) {
    const size_t before = c->e.size();
    c->e.erase(std::remove_if(c->e.begin(), c->e.end(),
                              [&](const Entry& e) {
                                return static_cast<size_t>(e.node) <
                                           dead_.size() &&
                                       dead_[e.node];
                              }),
               c->e.end());
    entries_ -= before - c->e.size();
    if (c->e.capacity() > 2 * c->e.size() + 8) c->e.shrink_to_fit();
  }
  dirty_.clear();
  std::fill(dead_.begin(), dead_.end(), 0);
}

void DpOccupancyMap::Relabel(const std::vector<Node>& new_id) {
  Settle();
  for (auto& t : tiles_) {
    if (!t) continue;
    for (Cell& c : t->cells)
      for (Entry& e : c.e)
        e.node = new_id[e.node];  // live nodes only after Settle
  }
  std::vector<std::vector<Cell*>> cells;
  for (size_t n = 0; n < cells_of_.size() && n < new_id.size(); ++n) {
    if (new_id[n] == AncestryTree::kNone) continue;
    if (cells.size() <= static_cast<size_t>(new_id[n]))
      cells.resize(new_id[n] + 1);
    cells[new_id[n]] = std::move(cells_of_[n]);
  }
  cells_of_ = std::move(cells);
  dead_.clear();
}

GridMap DpOccupancyMap::Render(const AncestryTree& tree, Node leaf) const {
  GridMap m;
  m.kind = "occupancy";
  m.cell_m = o_.cell_m;
  int i0 = std::numeric_limits<int>::max(), j0 = i0,
      i1 = std::numeric_limits<int>::min(), j1 = i1;
  for (int tj = 0; tj < nty_; ++tj)
    for (int ti = 0; ti < ntx_; ++ti) {
      const Tile* t = tiles_[static_cast<size_t>(tj) * ntx_ + ti].get();
      if (!t) continue;
      for (int k = 0; k < kTile * kTile; ++k) {
        if (t->cells[k].e.empty()) continue;
        // Tile origins times kTile, not shifted: they can be negative.
        const int i = (ti + ti0_) * kTile + (k & (kTile - 1)),
                  j = (tj + tj0_) * kTile + (k >> kTileBits);
        i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j),
        j1 = std::max(j1, j);
      }
    }
  if (i1 < i0) return m;
  m.nx = i1 - i0 + 1, m.ny = j1 - j0 + 1;
  m.x0_m = (i0 + 0.5) * o_.cell_m,
  m.y0_m = (j0 + 0.5) * o_.cell_m;  // cell centres
  m.values.assign(static_cast<size_t>(m.nx) * m.ny,
                  std::numeric_limits<double>::quiet_NaN());
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      float l;
      if (LogOdds(tree, leaf, i, j, &l))
        m.values[static_cast<size_t>(j - j0) * m.nx + (i - i0)] =
            1.0 - 1.0 / (1.0 + std::exp(l));  // eq. (8)
    }
  return m;
}

size_t DpOccupancyMap::MemoryBytes() const {
  size_t bytes = tiles_.size() * sizeof(void*) +
                 cells_of_.capacity() * sizeof(std::vector<Cell*>);
  for (const auto& t : tiles_) {
    if (!t) continue;
    bytes += sizeof(Tile);
    for (const Cell& c : t->cells) bytes += c.e.capacity() * sizeof(Entry);
  }
  for (const auto& l : cells_of_) bytes += l.capacity() * sizeof(Cell*);
  return bytes;
}

}  // namespace auvslam
