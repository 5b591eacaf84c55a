#include "backend/rbpf/dp_grid_map.h"

#include "datasets/parallel.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace auvslam {

namespace {
// Entries of a cell are kept sorted by node id.
template <class V>
auto LowerBound(V& c, int32_t node) {
  return std::lower_bound(c.begin(), c.end(), node, [](const auto& e, int32_t n) { return e.node < n; });
}
}  // namespace

void DpGridMap::CellOf(double x, double y, int* i, int* j) const {
  *i = static_cast<int>(std::floor(x / o_.cell_m));
  *j = static_cast<int>(std::floor(y / o_.cell_m));
}

const std::vector<DpGridMap::Entry>* DpGridMap::Find(int i, int j) const {
  const int ti = (i >> kTileBits) - ti0_, tj = (j >> kTileBits) - tj0_;
  if (ti < 0 || tj < 0 || ti >= ntx_ || tj >= nty_) return nullptr;
  const Tile* t = tiles_[static_cast<size_t>(tj) * ntx_ + ti].get();
  if (!t) return nullptr;
  return &t->cells[((j & (kTile - 1)) << kTileBits) | (i & (kTile - 1))];
}

void DpGridMap::Reserve(int i0, int j0, int i1, int j1) {
  const int gi0 = i0 >> kTileBits, gj0 = j0 >> kTileBits, gi1 = i1 >> kTileBits, gj1 = j1 >> kTileBits;
  if (ntx_ > 0 && gi0 >= ti0_ && gj0 >= tj0_ && gi1 < ti0_ + ntx_ && gj1 < tj0_ + nty_) return;
  // Grow with a margin of 8 tiles.
  const int ni0 = ntx_ ? std::min(ti0_, gi0 - 8) : gi0 - 8, nj0 = nty_ ? std::min(tj0_, gj0 - 8) : gj0 - 8;
  const int ni1 = ntx_ ? std::max(ti0_ + ntx_, gi1 + 9) : gi1 + 9, nj1 = nty_ ? std::max(tj0_ + nty_, gj1 + 9) : gj1 + 9;
  std::vector<std::unique_ptr<Tile>> grown(static_cast<size_t>(ni1 - ni0) * (nj1 - nj0));
  for (int b = 0; b < nty_; ++b)
    for (int a = 0; a < ntx_; ++a)
      grown[static_cast<size_t>(tj0_ + b - nj0) * (ni1 - ni0) + (ti0_ + a - ni0)] = std::move(tiles_[static_cast<size_t>(b) * ntx_ + a]);
  tiles_ = std::move(grown);
  ti0_ = ni0, tj0_ = nj0, ntx_ = ni1 - ni0, nty_ = nj1 - nj0;
}

std::vector<DpGridMap::Entry>* DpGridMap::FindOrCreate(int i, int j, Tile** tile, int* index) {
  Reserve(i, j, i, j);
  const int gi = i >> kTileBits, gj = j >> kTileBits;
  auto& t = tiles_[static_cast<size_t>(gj - tj0_) * ntx_ + (gi - ti0_)];
  if (!t) t = std::make_unique<Tile>();
  const int k = ((j & (kTile - 1)) << kTileBits) | (i & (kTile - 1));
  if (tile) *tile = t.get(), *index = k;
  return &t->cells[k];
}

bool DpGridMap::Estimate(const AncestryTree& tree, AncestryTree::Node leaf, int i, int j, double* depth,
                         double* info) const {
  const std::vector<Entry>* c = Find(i, j);
  if (!c || c->empty()) return false;
  double I = 0, eta = 0;
  for (const Entry& e : *c)
    if (tree.IsAncestorOrSelf(e.node, leaf)) I += e.info, eta += static_cast<double>(e.info) * e.mean;
  if (I <= 0) return false;
  *depth = eta / I;
  *info = I;
  return true;
}

int DpGridMap::EntriesIn(int i, int j) const {
  const std::vector<Entry>* c = Find(i, j);
  return c ? static_cast<int>(c->size()) : 0;
}

void DpGridMap::ActiveSoundings(const PingGeometry& ping, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                                std::vector<char>* active) const {
  active->assign(ping.size(), 0);
  for (size_t b = 0; b < ping.size(); ++b) {
    int i0, j0, i1, j1;
    CellOf(lo.x() + ping.offset[b].x(), lo.y() + ping.offset[b].y(), &i0, &j0);
    CellOf(hi.x() + ping.offset[b].x(), hi.y() + ping.offset[b].y(), &i1, &j1);
    for (int i = i0; i <= i1 && !(*active)[b]; ++i)
      for (int j = j0; j <= j1; ++j) {
        const std::vector<Entry>* c = Find(i, j);
        if (c && !c->empty()) {
          (*active)[b] = 1;
          break;
        }
      }
  }
}

int DpGridMap::Score(const AncestryTree& tree, AncestryTree::Node leaf, const Eigen::Vector2d& xy,
                     const PingGeometry& ping, float* loglik, float* diff, const char* active) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double model_var = o_.model_std_m * o_.model_std_m;
  const double uniform = o_.outlier_prob / o_.outlier_window_m;
  int scored = 0;
  for (size_t b = 0; b < ping.size(); ++b) {
    int i, j;
    CellOf(xy.x() + ping.offset[b].x(), xy.y() + ping.offset[b].y(), &i, &j);
    double depth, info;
    if ((active && !active[b]) || !Estimate(tree, leaf, i, j, &depth, &info)) {
      loglik[b] = diff[b] = static_cast<float>(nan);
      continue;
    }
    const double s2 = ping.var[b] + 1.0 / info + model_var;
    const double r = ping.depth[b] - depth;
    // Robust Gaussian likelihood of the sounding (seed 000 "Weighting").
    const double g = (1 - o_.outlier_prob) * std::exp(-0.5 * r * r / s2) / std::sqrt(2 * M_PI * s2);
    loglik[b] = static_cast<float>(std::log(g + uniform));
    diff[b] = static_cast<float>(std::fabs(r));
    ++scored;
  }
  return scored;
}

int DpGridMap::AddTo(std::vector<Entry>* c, AncestryTree::Node node, float w, float depth) {
  // Fast path: the youngest writer appends (owners arrive in id order).
  if (c->empty() || c->back().node < node) {
    c->push_back({node, w, depth});
    return 1;
  }
  auto it = c->back().node == node ? c->end() - 1 : LowerBound(*c, node);
  if (it == c->end() || it->node != node) {
    c->insert(it, {node, w, depth});
    return 1;
  }
  it->mean = (it->info * it->mean + w * depth) / (it->info + w);
  it->info += w;
  return 0;
}

void DpGridMap::Insert(AncestryTree::Node node, const Eigen::Vector2d& xy, const PingGeometry& ping) {
  for (size_t b = 0; b < ping.size(); ++b) {
    int i, j;
    CellOf(xy.x() + ping.offset[b].x(), xy.y() + ping.offset[b].y(), &i, &j);
    entries_ += AddTo(FindOrCreate(i, j), node, 1.0f / ping.var[b], ping.depth[b]);
  }
}

void DpGridMap::InsertMany(const std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>>& owners,
                           const PingGeometry& ping, int threads) {
  const size_t B = ping.size();
  if (owners.empty() || B == 0) return;
  std::vector<int> ci(owners.size() * B), cj(owners.size() * B);
  int i0 = std::numeric_limits<int>::max(), j0 = i0, i1 = std::numeric_limits<int>::min(), j1 = i1;
  for (size_t o = 0; o < owners.size(); ++o)
    for (size_t b = 0; b < B; ++b) {
      int i, j;
      CellOf(owners[o].second.x() + ping.offset[b].x(), owners[o].second.y() + ping.offset[b].y(), &i, &j);
      ci[o * B + b] = i, cj[o * B + b] = j;
      i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
    }
  Reserve(i0, j0, i1, j1);  // no directory growth inside the threads
  const int T = std::max(1, threads);
  std::vector<long> added(T, 0);
  ParallelFor(T, T, [&](int tb, int te) {
    for (int t = tb; t < te; ++t)
      for (size_t o = 0; o < owners.size(); ++o)
        for (size_t b = 0; b < B; ++b) {
          const int i = ci[o * B + b], j = cj[o * B + b];
          // Tile columns are dealt round-robin to the threads.
          if (((((i >> kTileBits) - ti0_) % T) + T) % T != t) continue;
          added[t] += AddTo(FindOrCreate(i, j), owners[o].first, 1.0f / ping.var[b], ping.depth[b]);
        }
  });
  for (long a : added) entries_ += a;
}

template <class F>
void DpGridMap::ForEachCellOf(AncestryTree::Node node, const F& f) {
  history_->ForEachInsertedPing(node, [&](int p, const Eigen::Vector2f& xy) {
    const PingGeometry& g = history_->ping(p);
    int last_i = std::numeric_limits<int>::min(), last_j = last_i;
    for (size_t b = 0; b < g.size(); ++b) {
      int i, j;
      CellOf(xy.x() + g.offset[b].x(), xy.y() + g.offset[b].y(), &i, &j);
      if (i == last_i && j == last_j) continue;  // neighbouring beams share cells: skip the repeat
      last_i = i, last_j = j;
      // The node wrote there, so the tile exists.
      const int ti = (i >> kTileBits) - ti0_, tj = (j >> kTileBits) - tj0_;
      Tile* tile = tiles_[static_cast<size_t>(tj) * ntx_ + ti].get();
      const int k = ((j & (kTile - 1)) << kTileBits) | (i & (kTile - 1));
      f(&tile->cells[k], tile, k);
    }
  });
}

void DpGridMap::Merge(AncestryTree::Node child, AncestryTree::Node into) {
  ForEachCellOf(child, [&](std::vector<Entry>* c, Tile*, int) {
    auto ce = LowerBound(*c, child);
    if (ce == c->end() || ce->node != child) return;  // already moved (a repeat)
    const Entry moved = *ce;
    c->erase(ce);
    auto pe = LowerBound(*c, into);
    if (pe == c->end() || pe->node != into) {
      c->insert(pe, {into, moved.info, moved.mean});  // the parent had nothing here
    } else {
      const float I = pe->info + moved.info;
      pe->mean = (pe->info * pe->mean + moved.info * moved.mean) / I;
      pe->info = I;
      --entries_;
    }
  });
}

void DpGridMap::Remove(AncestryTree::Node node) {
  if (dead_.size() <= static_cast<size_t>(node)) dead_.resize(node + 1, 0);
  dead_[node] = 1;
  ForEachCellOf(node, [&](std::vector<Entry>* c, Tile* t, int k) {
    if (t->mark[k] == epoch_) return;  // listed already
    t->mark[k] = epoch_;
    dirty_.push_back(c);
  });
}

void DpGridMap::Settle() {
  ++epoch_;
  for (std::vector<Entry>* c : dirty_) {
    const size_t before = c->size();
    c->erase(std::remove_if(c->begin(), c->end(),
                            [&](const Entry& e) { return static_cast<size_t>(e.node) < dead_.size() && dead_[e.node]; }),
             c->end());
    entries_ -= before - c->size();
    if (c->capacity() > 2 * c->size() + 8) c->shrink_to_fit();
  }
  dirty_.clear();
  std::fill(dead_.begin(), dead_.end(), 0);
}

void DpGridMap::Relabel(const std::vector<AncestryTree::Node>& new_id) {
  Settle();
  for (auto& t : tiles_) {
    if (!t) continue;
    for (auto& c : t->cells) {
      for (Entry& e : c) e.node = new_id[e.node];
      const size_t before = c.size();
      c.erase(std::remove_if(c.begin(), c.end(), [](const Entry& e) { return e.node == AncestryTree::kNone; }), c.end());
      entries_ -= before - c.size();
    }
  }
  dead_.clear();
}

GridMap DpGridMap::Render(const AncestryTree& tree, AncestryTree::Node leaf) const {
  GridMap m;
  m.kind = "bathymetry";
  m.cell_m = o_.cell_m;
  int i0 = std::numeric_limits<int>::max(), j0 = i0, i1 = std::numeric_limits<int>::min(), j1 = i1;
  for (int tj = 0; tj < nty_; ++tj)
    for (int ti = 0; ti < ntx_; ++ti) {
      if (!tiles_[static_cast<size_t>(tj) * ntx_ + ti]) continue;
      const Tile& t = *tiles_[static_cast<size_t>(tj) * ntx_ + ti];
      for (int k = 0; k < kTile * kTile; ++k) {
        if (t.cells[k].empty()) continue;
        const int i = ((ti + ti0_) << kTileBits) + (k & (kTile - 1)), j = ((tj + tj0_) << kTileBits) + (k >> kTileBits);
        i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
      }
    }
  if (i1 < i0) return m;
  m.nx = i1 - i0 + 1, m.ny = j1 - j0 + 1;
  // Cell centres (GridMap convention: cell (i, j) at x0 + i * cell).
  m.x0_m = (i0 + 0.5) * o_.cell_m, m.y0_m = (j0 + 0.5) * o_.cell_m;
  m.values.assign(static_cast<size_t>(m.nx) * m.ny, std::numeric_limits<double>::quiet_NaN());
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      double d, info;
      if (Estimate(tree, leaf, i, j, &d, &info)) m.values[static_cast<size_t>(j - j0) * m.nx + (i - i0)] = d;
    }
  return m;
}

size_t DpGridMap::MemoryBytes() const {
  size_t bytes = tiles_.size() * sizeof(void*);
  for (const auto& t : tiles_) {
    if (!t) continue;
    bytes += sizeof(Tile);
    for (const auto& c : t->cells) bytes += c.capacity() * sizeof(Entry);
  }
  return bytes;
}

}  // namespace auvslam
