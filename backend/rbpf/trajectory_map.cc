#include "backend/rbpf/trajectory_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "datasets/parallel.h"

namespace auvslam {
namespace {

uint64_t Mix(uint64_t h, uint64_t v) {  // splitmix64 of the combination
  uint64_t z = h ^ (v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2));
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
uint64_t Bits(double x) {
  uint64_t b;
  static_assert(sizeof(b) == sizeof(x));
  std::memcpy(&b, &x, sizeof(b));
  return b;
}
// Nearest multiple of q (equal values a rounding error apart stay equal
// unless they straddle a half-step).
uint64_t Quantize(double x, double q) {
  return static_cast<uint64_t>(static_cast<int64_t>(std::llround(x / q)));
}
// Fits shared by at least this many particles get a mean lattice.
constexpr int kLatticeMembers = 8;

uint64_t CellKey(int64_t i, int64_t j) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(i)) << 32) |
         static_cast<uint32_t>(j);
}

// Exact squared Euclidean distance transform along one line (Felzenszwalb
// & Huttenlocher 2012): d[q] = min_p (q - p)^2 + f[p].
void Edt1d(const std::vector<double>& f, std::vector<double>* d,
           std::vector<int>* v, std::vector<double>* z) {
  const int n = static_cast<int>(f.size());
  d->resize(n), v->resize(n), z->resize(n + 1);
  int k = 0;
  (*v)[0] = 0, (*z)[0] = -1e300, (*z)[1] = 1e300;
  for (int q = 1; q < n; ++q) {
    double s;
    while (true) {
      const int p = (*v)[k];
      s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * q - 2.0 * p);
      if (s <= (*z)[k] && k > 0)
        --k;
      else
        break;
    }
    if (s <= (*z)[k]) {  // k == 0 and the new parabola dominates
      (*v)[0] = q, (*z)[0] = -1e300, (*z)[1] = 1e300;
      continue;
    }
    ++k;
    (*v)[k] = q, (*z)[k] = s, (*z)[k + 1] = 1e300;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while ((*z)[k + 1] < q) ++k;
    const int p = (*v)[k];
    (*d)[q] = (q - p) * (q - p) + f[p];
  }
}

}  // namespace

// One GP over the training soundings near one tile (in the tile's frame):
// the predictive mean exact at any point (training points bucketed in cells
// of l / 2, Algorithm 2 line 3), the predictive variance bilinear on a
// lattice of spacing variance_lattice_fraction * l over the tile widened by
// tau_train * l / 2 on each side (lines 4-5), and the distance from each
// cell of a fine grid to the nearest raw training sounding (Algorithm 3
// line 9).
struct TrajectoryMap::Fit {
  bool has = false;
  double x0 = 0, y0 = 0;  // lattice origin (the widened tile's corner)
  double side = 0, l = 1, sigma0 = 1, mean0 = 0;
  std::vector<Eigen::Vector2f> X;
  std::vector<float> alpha;
  double wx0 = 0, wy0 = 0, cs = 1;  // buckets (CSR)
  int nx = 0, ny = 0;
  std::vector<int> start;
  int var_n = 0, dist_n = 0;
  double var_step = 1, dist_cell = 1;
  std::vector<float> var;
  std::vector<uint16_t> dist;  // in units of dist_cell / 16 (saturates)
  // For fits shared by many particles: the mean also on a lattice of l / 16
  // over the widened tile (bilinear; empty: exact only).
  int mean_n = 0;
  double mean_step = 1;
  std::vector<float> mean_lattice;

  // Training points bucketed in cells of cs (CSR) with their weights.
  void Bucket(const std::vector<Eigen::Vector2d>& points,
              const Eigen::VectorXd& weights) {
    std::vector<int> cell_of(points.size());
    std::vector<int> count(static_cast<size_t>(nx) * ny + 1, 0);
    for (size_t k = 0; k < points.size(); ++k) {
      const int i = std::clamp(
          static_cast<int>(std::floor((points[k].x() - wx0) / cs)), 0, nx - 1);
      const int j = std::clamp(
          static_cast<int>(std::floor((points[k].y() - wy0) / cs)), 0, ny - 1);
      cell_of[k] = j * nx + i;
      ++count[cell_of[k] + 1];
    }
    start.assign(count.size(), 0);
    for (size_t c = 1; c < count.size(); ++c)
      start[c] = start[c - 1] + count[c];
    std::vector<int> fill(start.begin(), start.end() - 1);
    X.resize(points.size());
    alpha.resize(points.size());
    for (size_t k = 0; k < points.size(); ++k) {
      const int at = fill[cell_of[k]]++;
      X[at] = points[k].cast<float>();
      alpha[at] = static_cast<float>(weights(k));
    }
  }
  // The exact mean on a lattice of about l / 16 over the widened tile.
  void FillMeanLattice(double tau_train) {
    mean_n = 17 + static_cast<int>(std::ceil(16 * tau_train));
    mean_step = side / (mean_n - 1);
    mean_lattice.resize(static_cast<size_t>(mean_n) * mean_n);
    for (int j = 0; j < mean_n; ++j)
      for (int i = 0; i < mean_n; ++i)
        mean_lattice[static_cast<size_t>(j) * mean_n + i] = static_cast<float>(
            ExactMean(Eigen::Vector2d(x0 + i * mean_step, y0 + j * mean_step)));
  }
  // The predictive variance on a lattice of `fraction` * l (Algorithm 2
  // lines 4-5).
  void FillVarianceLattice(const GaussianProcess2d& gp, double tau_train,
                           double fraction) {
    var_n = static_cast<int>(std::ceil((1 + tau_train) / fraction)) + 1;
    var_step = side / (var_n - 1);
    std::vector<Eigen::Vector2d> nodes;
    for (int j = 0; j < var_n; ++j)
      for (int i = 0; i < var_n; ++i)
        nodes.emplace_back(x0 + i * var_step, y0 + j * var_step);
    Eigen::VectorXd v;
    gp.PredictMany(nodes, nullptr, &v);
    var.resize(nodes.size());
    for (size_t k = 0; k < nodes.size(); ++k)
      var[k] = static_cast<float>(std::max(v(k), 0.0));
  }
  // Distance from each fine cell to the nearest covered one (exact EDT,
  // rows then columns).
  void FillDistance(const std::vector<char>& covered) {
    const int dn = dist_n;
    std::vector<double> grid(static_cast<size_t>(dn) * dn), f(dn), d;
    std::vector<int> vv;
    std::vector<double> zz;
    for (size_t k = 0; k < grid.size(); ++k) grid[k] = covered[k] ? 0.0 : 1e20;
    // A row without a covered cell comes out as it went in: every value
    // is 1e20 + (q - p)^2, which rounds to 1e20 while (dn - 1)^2 is below
    // half its ulp (8192).
    const bool skip_empty = (dn - 1) * (dn - 1) < 8192;
    for (int j = 0; j < dn; ++j) {
      if (skip_empty &&
          std::none_of(covered.begin() + static_cast<size_t>(j) * dn,
                       covered.begin() + static_cast<size_t>(j + 1) * dn,
                       [](char c) { return c != 0; }))
        continue;
      for (int i = 0; i < dn; ++i) f[i] = grid[static_cast<size_t>(j) * dn + i];
      Edt1d(f, &d, &vv, &zz);
      for (int i = 0; i < dn; ++i) grid[static_cast<size_t>(j) * dn + i] = d[i];
    }
    for (int i = 0; i < dn; ++i) {
      for (int j = 0; j < dn; ++j) f[j] = grid[static_cast<size_t>(j) * dn + i];
      Edt1d(f, &d, &vv, &zz);
      for (int j = 0; j < dn; ++j) grid[static_cast<size_t>(j) * dn + i] = d[j];
    }
    dist.resize(grid.size());
    for (size_t k = 0; k < grid.size(); ++k)
      dist[k] =
          static_cast<uint16_t>(std::min(65535.0, std::sqrt(grid[k]) * 16));
  }

  bool empty() const { return !has; }
  size_t Bytes() const {
    return sizeof(*this) + X.capacity() * sizeof(Eigen::Vector2f) +
           alpha.capacity() * 4 + start.capacity() * 4 + var.capacity() * 4 +
           dist.capacity() * 2 + mean_lattice.capacity() * 4;
  }
  static double Bilinear(const std::vector<float>& a, int n, double step,
                         double du, double dv) {
    const double u = std::clamp(du / step, 0.0, n - 1.000001),
                 v = std::clamp(dv / step, 0.0, n - 1.000001);
    const int i = static_cast<int>(u), j = static_cast<int>(v);
    const double fu = u - i, fv = v - j;
    auto at = [&](int p, int q) {
      return static_cast<double>(a[static_cast<size_t>(q) * n + p]);
    };
    return (1 - fv) * ((1 - fu) * at(i, j) + fu * at(i + 1, j)) +
           fv * ((1 - fu) * at(i, j + 1) + fu * at(i + 1, j + 1));
  }
  double Mean(const Eigen::Vector2d& x) const {
    if (!mean_lattice.empty())
      return Bilinear(mean_lattice, mean_n, mean_step, x.x() - x0, x.y() - y0);
    return ExactMean(x);
  }
  double ExactMean(const Eigen::Vector2d& x) const {
    double sum = 0;
    const int ci = static_cast<int>(std::floor((x.x() - wx0) / cs)),
              cj = static_cast<int>(std::floor((x.y() - wy0) / cs));
    const double l2 = l * l;
    for (int j = std::max(0, cj - 2); j <= std::min(ny - 1, cj + 2); ++j)
      for (int i = std::max(0, ci - 2); i <= std::min(nx - 1, ci + 2); ++i) {
        const int c = j * nx + i;
        for (int k = start[c]; k < start[c + 1]; ++k) {
          const double dx = x.x() - X[k].x(), dy = x.y() - X[k].y(),
                       d2 = dx * dx + dy * dy;
          if (d2 < l2)
            sum += SparseKernelTabulated(std::sqrt(d2), l, sigma0) * alpha[k];
        }
      }
    return mean0 + sum;
  }
  double Variance(const Eigen::Vector2d& x) const {
    return Bilinear(var, var_n, var_step, x.x() - x0, x.y() - y0);
  }
  double Distance(const Eigen::Vector2d& x) const {
    const int i = static_cast<int>(std::floor((x.x() - x0) / dist_cell)),
              j = static_cast<int>(std::floor((x.y() - y0) / dist_cell));
    if (i < 0 || j < 0 || i >= dist_n || j >= dist_n)
      return std::numeric_limits<double>::infinity();
    return dist[static_cast<size_t>(j) * dist_n + i] * (dist_cell / 16);
  }
};

// Prepare's view of the old pings: the candidates (ascending) in runs of
// one translation, every particle's positions there, and the grouping.
struct TrajectoryMap::OldPings {
  std::vector<int> cand;      // old pings in view
  std::vector<int> chunk_of;  // per candidate: its run
  std::vector<int> anchor;    // per run: the ping its translation is taken at
  std::vector<uint32_t> steps, anchor_steps;
  std::vector<Eigen::Vector2f> pos, apos;  // per particle x candidate / run
  std::vector<uint64_t> exact;             // per particle: hash of those
  std::vector<Eigen::Vector2f> d_of_rep;   // per exact group x run
  std::vector<int> q_of_particle;          // per particle: its exact group
  std::vector<uint64_t> key;  // per particle: its group's key (bit 63: own)
  std::vector<int> rep;       // per group: its first particle
  int K() const { return static_cast<int>(cand.size()); }
  int C() const { return static_cast<int>(anchor.size()); }
};

TrajectoryMap::~TrajectoryMap() = default;

void TrajectoryMap::Index(int p) {
  const PingGeometry& g = history_->ping(p);
  const PingPlace& pl = history_->place(p);
  if (footprint_.size() <= static_cast<size_t>(p))
    footprint_.resize(p + 1, Eigen::Vector4f::Zero());
  Eigen::Vector4f fp(std::numeric_limits<float>::infinity(),
                     std::numeric_limits<float>::infinity(),
                     -std::numeric_limits<float>::infinity(),
                     -std::numeric_limits<float>::infinity());
  std::vector<uint64_t> cells;
  for (size_t b = 0; b < g.size(); ++b) {
    const Eigen::Vector2f x = pl.cloud_mean + g.offset[b];
    fp = Eigen::Vector4f(std::min(fp(0), x.x()), std::min(fp(1), x.y()),
                         std::max(fp(2), x.x()), std::max(fp(3), x.y()));
    cells.push_back(
        CellKey(static_cast<int64_t>(std::floor(x.x() / index_cell_m_)),
                static_cast<int64_t>(std::floor(x.y() / index_cell_m_))));
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  for (uint64_t c : cells) index_[c].push_back(p);
  footprint_[p] = fp;
  max_radius_ = std::max(max_radius_, pl.cloud_radius_m);
  soundings_ += g.size();
}

void TrajectoryMap::Insert(AncestryTree::Node, const Eigen::Vector2d&,
                           const PingGeometry&) {
  const int p = history_->inserted();
  if (p < static_cast<int>(footprint_.size()) &&
      footprint_[p] != Eigen::Vector4f::Zero())
    return;  // once per ping
  Index(p);
}

void TrajectoryMap::InsertMany(
    const std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>>&,
    const PingGeometry&, int) {
  Index(history_->inserted());
}

// §3.4: learn (l, s0, noise) on recent DR-georeferenced soundings.
void TrajectoryMap::Relearn(Time t) {
  const int last = history_->pings() - 1;
  if (last < 0) return;
  const Eigen::Vector2f centre = history_->place(last).dr;
  const float half = static_cast<float>(o_.relearn_patch_m / 2);
  std::vector<Eigen::Vector2d> X;
  std::vector<double> z, var;
  for (int p = last; p >= 0 && history_->ping(p).t.seconds() >=
                                   t.seconds() - o_.relearn_window_s;
       --p) {
    const PingGeometry& g = history_->ping(p);
    const Eigen::Vector2f dr = history_->place(p).dr;
    for (size_t b = 0; b < g.size(); ++b) {
      const Eigen::Vector2f x = dr + g.offset[b];
      if (std::fabs(x.x() - centre.x()) > half ||
          std::fabs(x.y() - centre.y()) > half)
        continue;
      X.emplace_back(x.cast<double>());
      z.push_back(g.depth[b]);
      var.push_back(g.var[b]);
    }
  }
  if (X.size() < 50) return;  // too little terrain yet: try again next ping
  // Thin deterministically to the point budget.
  const size_t stride =
      (X.size() + o_.relearn_max_points - 1) / o_.relearn_max_points;
  std::vector<Eigen::Vector2d> Xs;
  Eigen::VectorXd zs((X.size() + stride - 1) / stride), vs(zs.size());
  for (size_t k = 0, m = 0; k < X.size(); k += stride, ++m)
    Xs.push_back(X[k]), zs(m) = z[k], vs(m) = var[k];
  GpLearnOptions lo;
  lo.min_length_m = 1.0;
  lo.max_length_m = 200.0;
  GpLearnResult r;
  // Every relearning starts afresh (one degenerate patch must not stick).
  GpHyperparameters start = o_.initial;
  start.sigma0 = std::max(1e-3, (zs.array() - zs.mean()).square().mean());
  last_learn_s_ = t.seconds();
  ++c_.relearns;
  if (!LearnGpHyperparameters(Xs, zs, vs, start, lo, &r).ok()) return;
  h_ = r.h;
  learned_ = true;
}

std::shared_ptr<const TrajectoryMap::Fit> TrajectoryMap::BuildFit(
    int64_t tx, int64_t ty, const std::vector<int>& pings,
    const std::vector<Eigen::Vector2f>& pos, bool lattice) const {
  auto fit = std::make_shared<Fit>();
  const double l = h_.length_m, reach = o_.tau_train * l;
  const double wx0 = tx * l - reach, wy0 = ty * l - reach, side = l + 2 * reach;
  // The lattices cover the tile widened by reach / 2 (Score's guard).
  fit->x0 = tx * l - reach / 2, fit->y0 = ty * l - reach / 2,
  fit->side = l + reach;
  // Cells of prox / 8: a test point's distance to the map is known to
  // within prox * sqrt(2) / 8.
  fit->dist_cell =
      std::max(0.02, std::max(o_.tau_lc * l, o_.observed_radius_m) / 8);
  fit->dist_n = static_cast<int>(std::ceil(fit->side / fit->dist_cell));
  // The training soundings averaged into cells (Algorithm 3 line 10).
  std::vector<char> covered;
  std::vector<Eigen::Vector2d> X;
  std::vector<double> z, var;
  AverageTraining(pings, pos, wx0, wy0, side, *fit, &covered, &X, &z, &var);
  if (X.size() < 3) return fit;  // empty: nothing to predict from
  // The GP (§3.4, the sparse kernel of eq. 3).
  GaussianProcess2d gp;
  gp.set_tabulated_kernel(true);
  const auto solver = X.size() > 1500
                          ? GaussianProcess2d::Solver::kSparseCholmod
                          : GaussianProcess2d::Solver::kDense;
  if (!gp.Fit(X, Eigen::Map<Eigen::VectorXd>(z.data(), z.size()),
              Eigen::Map<Eigen::VectorXd>(var.data(), var.size()), h_, solver)
           .ok())
    return fit;
  fit->l = l, fit->sigma0 = h_.sigma0, fit->mean0 = gp.training_mean();
  // Its predictive mean (Algorithm 2 line 3), the mean lattice for shared
  // fits, the variance lattice (lines 4-5), the distance to the map (line 9).
  fit->wx0 = wx0, fit->wy0 = wy0, fit->cs = l / 2;
  fit->nx = fit->ny = std::max(1, static_cast<int>(std::ceil(side / fit->cs)));
  fit->Bucket(X, gp.alpha());
  if (lattice) fit->FillMeanLattice(o_.tau_train);
  fit->FillVarianceLattice(gp, o_.tau_train, o_.variance_lattice_fraction);
  fit->FillDistance(covered);
  fit->has = true;
  return fit;
}

// Averages the soundings of `pings` (at `pos`) inside the window [wx0, wx0
// + side] x [wy0, wy0 + side] into cells of train_cell_fraction * l
// (information-weighted depth, mean position), and flags the fit's fine
// distance cells that hold a raw sounding.
void TrajectoryMap::AverageTraining(const std::vector<int>& pings,
                                    const std::vector<Eigen::Vector2f>& pos,
                                    double wx0, double wy0, double side,
                                    const Fit& fit, std::vector<char>* covered,
                                    std::vector<Eigen::Vector2d>* X,
                                    std::vector<double>* z,
                                    std::vector<double>* var) const {
  covered->assign(static_cast<size_t>(fit.dist_n) * fit.dist_n, 0);
  const double cell = o_.train_cell_fraction * h_.length_m;
  const int nc = std::max(1, static_cast<int>(std::ceil(side / cell)));
  struct Acc {
    double w = 0, wx = 0, wy = 0, wz = 0;
  };
  std::vector<Acc> acc(static_cast<size_t>(nc) * nc);
  for (size_t k = 0; k < pings.size(); ++k) {
    const PingGeometry& g = history_->ping(pings[k]);
    for (size_t b = 0; b < g.size(); ++b) {
      const double x = pos[k].x() + g.offset[b].x(),
                   y = pos[k].y() + g.offset[b].y();
      const int i = static_cast<int>(std::floor((x - wx0) / cell)),
                j = static_cast<int>(std::floor((y - wy0) / cell));
      if (i < 0 || j < 0 || i >= nc || j >= nc) continue;
      Acc& a = acc[static_cast<size_t>(j) * nc + i];
      const double w = 1.0 / g.var[b];
      a.w += w, a.wx += w * x, a.wy += w * y, a.wz += w * g.depth[b];
      const int di = static_cast<int>(std::floor((x - fit.x0) / fit.dist_cell));
      const int dj = static_cast<int>(std::floor((y - fit.y0) / fit.dist_cell));
      if (di >= 0 && dj >= 0 && di < fit.dist_n && dj < fit.dist_n)
        (*covered)[static_cast<size_t>(dj) * fit.dist_n + di] = 1;
    }
  }
  for (const Acc& a : acc)
    if (a.w > 0)
      X->emplace_back(a.wx / a.w, a.wy / a.w), z->push_back(a.wz / a.w),
          var->push_back(1.0 / a.w);
}

// Algorithm 3 lines 1-4 and the shared part of lines 9-10: the
// hyperparameters, and per group of particles that see the same training
// data (up to a translation) one GP fit per tile their test points fall in.
bool TrajectoryMap::Prepare(const AncestryTree& tree,
                            const std::vector<Eigen::Vector2d>& xy,
                            const PingGeometry& ping, int threads) {
  ++c_.prepared;
  groups_.clear();
  have_training_ = false;
  // Lines 1-4: relearn when due; no weighting on flat terrain.
  if (!UpdateHyperparameters(ping.t)) return false;
  const int n = static_cast<int>(xy.size());
  particle_of_leaf_.clear();
  for (int i = 0; i < n; ++i) particle_of_leaf_[tree.leaf(i)] = i;
  // Line 10's training data: the old pings in view, in runs of one
  // translation, and every particle's positions at them.
  OldPings old;
  old.cand = OldPingsInView(xy, ping);
  if (old.cand.empty()) return true;
  SplitIntoRuns(&old);
  PositionsAtOldPings(tree, n, threads, &old);
  // Particles that share fits, then per group and tile the training pings.
  GroupParticles(n, threads, &old);
  std::vector<Need> needs = TilesNeeded(xy, ping, old);
  // The fits: cached, or built in parallel; the cache kept in budget.
  FetchFits(old, threads, &needs);
  EvictFits();
  have_training_ = true;
  return true;
}

bool TrajectoryMap::UpdateHyperparameters(Time t_ping) {
  const double t = t_ping.seconds();
  if (!o_.learn) {
    h_ = o_.initial;
    learned_ = true;
  } else if (!learned_ || t - last_learn_s_ >= o_.relearn_interval_s) {
    Relearn(t_ping);
  }
  // Algorithm 3 line 4; and terrain whose learned relief is below the
  // soundings' noise is as flat for the filter as a long length scale.
  return learned_ && !(std::log(h_.length_m) > o_.log_l_max) &&
         !(std::sqrt(h_.sigma0) < o_.min_signal_std_m);
}

// Old pings whose soundings may lie within reach of some test point
// (ascending; empty for an empty ping).
std::vector<int> TrajectoryMap::OldPingsInView(
    const std::vector<Eigen::Vector2d>& xy, const PingGeometry& ping) const {
  const double l = h_.length_m, reach = o_.tau_train * l;
  const double t = ping.t.seconds();
  Eigen::Vector2d lo = xy[0], hi = xy[0];
  for (const auto& x : xy) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  Eigen::Vector2d olo = Eigen::Vector2d::Constant(
                      std::numeric_limits<double>::infinity()),
                  ohi = -olo;
  for (const auto& o : ping.offset)
    olo = olo.cwiseMin(o.cast<double>()), ohi = ohi.cwiseMax(o.cast<double>());
  std::vector<int> cand;
  if (ping.size() == 0) return cand;
  const double grow = reach + 2 * max_radius_ + l;
  const Eigen::Vector2d qlo = lo + olo - Eigen::Vector2d::Constant(grow),
                        qhi = hi + ohi + Eigen::Vector2d::Constant(grow);
  for (int64_t j = static_cast<int64_t>(std::floor(qlo.y() / index_cell_m_));
       j <= static_cast<int64_t>(std::floor(qhi.y() / index_cell_m_)); ++j)
    for (int64_t i = static_cast<int64_t>(std::floor(qlo.x() / index_cell_m_));
         i <= static_cast<int64_t>(std::floor(qhi.x() / index_cell_m_)); ++i) {
      auto it = index_.find(CellKey(i, j));
      if (it == index_.end()) continue;
      for (int p : it->second) {
        if (history_->ping(p).t.seconds() > t - o_.loop_min_age_s)
          break;  // ascending: the rest are younger
        const Eigen::Vector4f& f = footprint_[p];
        if (f(2) < qlo.x() || f(0) > qhi.x() || f(3) < qlo.y() ||
            f(1) > qhi.y())
          continue;
        cand.push_back(p);
      }
    }
  std::sort(cand.begin(), cand.end());
  cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
  return cand;
}

// Runs of pings: fixed blocks of rigid_run_s seconds of the log (fixed, so
// the same old pings get the same translations from one ping to the next);
// a run's translation is taken at the ping in the middle of its block (the
// anchor).
void TrajectoryMap::SplitIntoRuns(OldPings* o) const {
  auto block = [&](int p) {
    return static_cast<int64_t>(
        std::floor(history_->ping(p).t.seconds() / o_.rigid_run_s));
  };
  auto anchor_of = [&](int64_t blk) {
    const double tm = (blk + 0.5) * o_.rigid_run_s;
    int lo = 0, hi = history_->pings() - 1;  // first ping at or after tm
    while (lo < hi) {
      const int mid = (lo + hi) / 2;
      if (history_->ping(mid).t.seconds() < tm)
        lo = mid + 1;
      else
        hi = mid;
    }
    return lo;
  };
  const std::vector<int>& cand = o->cand;
  const int K = static_cast<int>(cand.size());
  o->chunk_of.resize(K);
  for (int k = 0; k < K; ++k) {
    if (k == 0 || block(cand[k]) != block(cand[k - 1]))
      o->anchor.push_back(anchor_of(block(cand[k])));
    o->chunk_of[k] = static_cast<int>(o->anchor.size()) - 1;
  }
  const int C = static_cast<int>(o->anchor.size());
  o->steps.resize(K), o->anchor_steps.resize(C);
  for (int k = 0; k < K; ++k) o->steps[k] = history_->ping_step(cand[k]);
  for (int c = 0; c < C; ++c)
    o->anchor_steps[c] = history_->ping_step(o->anchor[c]);
}

// Every particle's positions at the old pings and the anchors, and a hash
// of them (particles with identical positions share a lineage there).
void TrajectoryMap::PositionsAtOldPings(const AncestryTree& tree, int n,
                                        int threads, OldPings* o) const {
  const int K = o->K(), C = o->C();
  o->pos.resize(static_cast<size_t>(n) * K);
  o->apos.resize(static_cast<size_t>(n) * C);
  o->exact.resize(n);
  // Particles whose lineages meet after the newest of these steps have the
  // same positions there: walk one lineage per meeting node, copy the rest.
  uint32_t last = 0;
  for (uint32_t s : o->steps) last = std::max(last, s);
  for (uint32_t s : o->anchor_steps) last = std::max(last, s);
  std::vector<int> first(n);  // per particle: the first with its node
  std::vector<int> walk;      // the particles whose lineages are walked
  {
    std::unordered_map<AncestryTree::Node, int> first_of;
    for (int i = 0; i < n; ++i) {
      const AncestryTree::Node a =
          history_->SettledAncestor(tree, tree.leaf(i), last);
      const auto [it, added] = first_of.emplace(a, i);
      first[i] = it->second;
      if (added) walk.push_back(i);
    }
  }
  ParallelFor(static_cast<int>(walk.size()), threads, [&](int b, int e) {
    for (int w = b; w < e; ++w) {
      const int i = walk[w];
      Eigen::Vector2f* p = &o->pos[static_cast<size_t>(i) * K];
      Eigen::Vector2f* a = &o->apos[static_cast<size_t>(i) * C];
      history_->PositionsAt(tree, tree.leaf(i), o->steps, p);
      history_->PositionsAt(tree, tree.leaf(i), o->anchor_steps, a);
      uint64_t h = 0x510e527fade682d1ULL;
      auto add = [&h](const Eigen::Vector2f& v) {
        uint32_t bx, by;
        std::memcpy(&bx, &v.x(), 4);
        std::memcpy(&by, &v.y(), 4);
        h = Mix(h, (static_cast<uint64_t>(bx) << 32) | by);
      };
      for (int k = 0; k < K; ++k) add(p[k]);
      for (int c = 0; c < C; ++c) add(a[c]);
      o->exact[i] = h;
    }
  });
  for (int i = 0; i < n; ++i) {
    const int f = first[i];
    if (f == i) continue;
    std::copy_n(&o->pos[static_cast<size_t>(f) * K], K,
                &o->pos[static_cast<size_t>(i) * K]);
    std::copy_n(&o->apos[static_cast<size_t>(f) * C], C,
                &o->apos[static_cast<size_t>(i) * C]);
    o->exact[i] = o->exact[f];
  }
}

// Particles with identical positions form exact groups; an exact group
// whose positions differ from the dead-reckoned ones by one translation
// per run (within rigid_tolerance_m) joins the groups with the same
// relative translations between runs, evaluated shifted by its first
// translation. Sets group_of_, shift_ and groups_.
void TrajectoryMap::GroupParticles(int n, int threads, OldPings* o) {
  const int K = o->K(), C = o->C();
  std::unordered_map<uint64_t, int> q_of;  // exact key -> exact group
  std::vector<int> reps;
  for (int i = 0; i < n; ++i)
    if (q_of.emplace(o->exact[i], static_cast<int>(reps.size())).second)
      reps.push_back(i);
  const int Q = static_cast<int>(reps.size());
  std::vector<uint64_t> key_of_rep(Q);
  o->d_of_rep.assign(static_cast<size_t>(Q) * C,
                     Eigen::Vector2f::Zero());  // translations
  const double tol = o_.rigid_tolerance_m, quantum = tol / 2;
  ParallelFor(Q, threads, [&](int b, int e) {
    for (int q = b; q < e; ++q) {
      const Eigen::Vector2f* p = &o->pos[static_cast<size_t>(reps[q]) * K];
      const Eigen::Vector2f* a = &o->apos[static_cast<size_t>(reps[q]) * C];
      Eigen::Vector2f* d = &o->d_of_rep[static_cast<size_t>(q) * C];
      for (int c = 0; c < C; ++c)
        d[c] = a[c] - history_->place(o->anchor[c]).dr;
      bool rigid = true;
      for (int k = 0; k < K && rigid; ++k)
        rigid = (p[k] - history_->place(o->cand[k]).dr - d[o->chunk_of[k]])
                    .norm() <= tol;
      if (rigid) {
        uint64_t h = 0x6a09e667f3bcc908ULL;
        for (int c = 1; c < C; ++c) {
          const Eigen::Vector2f r = d[c] - d[0];
          h = Mix(Mix(h, Quantize(r.x(), quantum)), Quantize(r.y(), quantum));
        }
        key_of_rep[q] = h & 0x7fffffffffffffffULL;
      } else {
        key_of_rep[q] = o->exact[reps[q]] |
                        0x8000000000000000ULL;  // its own fit, unshifted
        std::fill(d, d + C, Eigen::Vector2f::Zero());
      }
    }
  });
  o->key.resize(n);
  o->q_of_particle.resize(n);
  shift_.assign(n, Eigen::Vector2d::Zero());
  for (int i = 0; i < n; ++i) {
    const int q = q_of.at(o->exact[i]);
    o->q_of_particle[i] = q;
    o->key[i] = key_of_rep[q];
    shift_[i] = o->d_of_rep[static_cast<size_t>(q) * C].cast<double>();
  }
  group_of_.assign(n, -1);
  std::unordered_map<uint64_t, int> by_key;
  for (int i = 0; i < n; ++i) {
    auto [it, added] =
        by_key.emplace(o->key[i], static_cast<int>(o->rep.size()));
    if (added) o->rep.push_back(i);
    group_of_[i] = it->second;
  }
  const int G = static_cast<int>(o->rep.size());
  groups_.resize(G);
  c_.groups += G;
}

// The tiles each group's test points fall in (group frame), and per
// (group, tile) the old pings near it with their tile-frame positions and
// the fit's content key.
std::vector<TrajectoryMap::Need> TrajectoryMap::TilesNeeded(
    const std::vector<Eigen::Vector2d>& xy, const PingGeometry& ping,
    const OldPings& o) const {
  const int n = static_cast<int>(xy.size()), K = o.K(), C = o.C();
  const double l = h_.length_m;
  std::vector<Need> needs;
  for (int g = 0; g < static_cast<int>(o.rep.size()); ++g) {
    std::vector<uint64_t> tiles;
    for (int i = 0; i < n; ++i) {
      if (group_of_[i] != g) continue;
      for (size_t b = 0; b < ping.size(); ++b) {
        const Eigen::Vector2d x =
            xy[i] + ping.offset[b].cast<double>() - shift_[i];
        const uint64_t tk =
            CellKey(static_cast<int64_t>(std::floor(x.x() / l)),
                    static_cast<int64_t>(std::floor(x.y() / l)));
        // Neighbouring beams mostly share a tile: fewer keys to sort.
        if (tiles.empty() || tiles.back() != tk) tiles.push_back(tk);
      }
    }
    std::sort(tiles.begin(), tiles.end());
    tiles.erase(std::unique(tiles.begin(), tiles.end()), tiles.end());
    const int r = o.rep[g];
    int members = 0;
    for (int i = 0; i < n; ++i) members += group_of_[i] == g;
    const Eigen::Vector2f* d =
        &o.d_of_rep[static_cast<size_t>(o.q_of_particle[r]) * C];
    for (uint64_t tk : tiles) {
      Need need;
      need.group = g;
      need.members = members;
      need.tx = static_cast<int32_t>(tk >> 32);
      need.ty = static_cast<int32_t>(tk & 0xffffffffu);
      if (TileTraining(o, &o.pos[static_cast<size_t>(r) * K], d, &need))
        needs.push_back(std::move(need));
    }
  }
  return needs;
}

// One (group, tile)'s training pings: the old pings whose footprint,
// moved to the group's positions `pos` (translations `d`), reaches the
// tile widened by tau_train * l; false when there are none.
bool TrajectoryMap::TileTraining(const OldPings& o, const Eigen::Vector2f* pos,
                                 const Eigen::Vector2f* d, Need* need) const {
  const double l = h_.length_m, reach = o_.tau_train * l;
  const float wx0 = static_cast<float>(need->tx * l - reach),
              wy0 = static_cast<float>(need->ty * l - reach);
  const float wx1 = static_cast<float>((need->tx + 1) * l + reach),
              wy1 = static_cast<float>((need->ty + 1) * l + reach);
  int first_chunk = -1;
  for (int k = 0; k < o.K(); ++k) {
    const Eigen::Vector2f gp = pos[k] - d[0];  // group frame
    if (!std::isfinite(gp.x())) continue;
    const Eigen::Vector2f delta = gp - history_->place(o.cand[k]).cloud_mean;
    const Eigen::Vector4f& f = footprint_[o.cand[k]];
    if (f(2) + delta.x() < wx0 || f(0) + delta.x() > wx1 ||
        f(3) + delta.y() < wy0 || f(1) + delta.y() > wy1)
      continue;
    if (first_chunk < 0) first_chunk = o.chunk_of[k];
    need->pings.push_back(o.cand[k]);
    need->pos.push_back(pos[k]);
  }
  if (need->pings.empty()) return false;
  // The tile's own frame: shifted by the translation of its first run, so
  // its content (and cache key) does not depend on which other old pings
  // are in view.
  const Eigen::Vector2f own = d[first_chunk];
  need->offset = (own - d[0]).cast<double>();
  const uint64_t tk = CellKey(need->tx, need->ty);
  uint64_t h =
      Mix(Mix(Mix(tk, Bits(l)), Bits(h_.sigma0)), Bits(h_.noise_std_m));
  for (size_t k = 0; k < need->pings.size(); ++k) {
    need->pos[k] -= own;
    h = Mix(Mix(Mix(h, static_cast<uint64_t>(need->pings[k])),
                Quantize(need->pos[k].x(), 1e-4)),
            Quantize(need->pos[k].y(), 1e-4));
  }
  need->key = h;
  return true;
}

// Fits from the cache, the missing ones built in parallel (each once), and
// every group's tiles pointed at theirs.
void TrajectoryMap::FetchFits(const OldPings& o, int threads,
                              std::vector<Need>* needs_ptr) {
  std::vector<Need>& needs = *needs_ptr;
  std::vector<std::shared_ptr<const Fit>> fits(needs.size());
  std::vector<int> missing;
  std::unordered_map<uint64_t, int> first_need;
  for (size_t k = 0; k < needs.size(); ++k) {
    auto it = cache_.find(needs[k].key);
    if (it != cache_.end()) {
      it->second.used = ++clock_;
      fits[k] = it->second.fit;
      ++c_.cache_hits;
    } else if (first_need.emplace(needs[k].key, static_cast<int>(k)).second) {
      missing.push_back(static_cast<int>(k));
    }
  }
  ParallelFor(static_cast<int>(missing.size()), threads, [&](int b, int e) {
    for (int m = b; m < e; ++m) {
      const Need& need = needs[missing[m]];
      fits[missing[m]] = BuildFit(need.tx, need.ty, need.pings, need.pos,
                                  need.members >= kLatticeMembers);
    }
  });
  for (int m : missing) {
    c_.fits += 1;
    c_.own_fits += o.key[o.rep[needs[m].group]] >> 63;
    cache_bytes_ += fits[m]->Bytes();
    cache_[needs[m].key] = Cached{fits[m], ++clock_};
  }
  for (size_t k = 0; k < needs.size(); ++k) {
    if (!fits[k]) fits[k] = fits[first_need.at(needs[k].key)];
    groups_[needs[k].group].tiles[CellKey(needs[k].tx, needs[k].ty)] = {
        fits[k], needs[k].offset};
  }
}

// Evicts the least recently used fits beyond the budget.
void TrajectoryMap::EvictFits() {
  if (!(cache_bytes_ > o_.cache_mb * 1048576.0)) return;
  std::vector<std::pair<uint64_t, uint64_t>> age;
  for (const auto& [k, v] : cache_) age.emplace_back(v.used, k);
  std::sort(age.begin(), age.end());
  for (const auto& [used, k] : age) {
    if (cache_bytes_ <= 0.75 * o_.cache_mb * 1048576.0) break;
    cache_bytes_ -= cache_[k].fit->Bytes();
    cache_.erase(k);
  }
}

void TrajectoryMap::ReleaseFits() {
  std::unordered_map<uint64_t, Cached>().swap(cache_);
  cache_bytes_ = 0;
  std::vector<Group>().swap(groups_);
  have_training_ = false;
}

int TrajectoryMap::Score(const AncestryTree&, AncestryTree::Node leaf,
                         const Eigen::Vector2d& xy, const PingGeometry& ping,
                         float* loglik, float* diff, const char* active) const {
  const int B = static_cast<int>(ping.size());
  std::fill(loglik, loglik + B, std::numeric_limits<float>::quiet_NaN());
  std::fill(diff, diff + B, std::numeric_limits<float>::quiet_NaN());
  if (!have_training_) return 0;
  const auto it = particle_of_leaf_.find(leaf);
  if (it == particle_of_leaf_.end()) return 0;
  const int i = it->second;
  const Group& g = groups_[group_of_[i]];
  if (g.tiles.empty()) return 0;
  const double l = h_.length_m;
  const double prox = std::max(o_.tau_lc * l, o_.observed_radius_m);
  const double noise2 =
      h_.noise_std_m * h_.noise_std_m + o_.model_std_m * o_.model_std_m;
  const double uniform = o_.outlier_prob / o_.outlier_window_m;
  int n = 0;
  // Neighbouring beams mostly fall in the same tile: the last look-up.
  uint64_t last_key = 0;
  const TileFit* tile = nullptr;
  bool looked_up = false;
  for (int b = 0; b < B; ++b) {
    if (active && !active[b]) continue;
    const Eigen::Vector2d xg =
        xy + ping.offset[b].cast<double>() - shift_[i];  // group frame
    const int64_t tx = static_cast<int64_t>(std::floor(xg.x() / l)),
                  ty = static_cast<int64_t>(std::floor(xg.y() / l));
    const uint64_t key = CellKey(tx, ty);
    if (!looked_up || key != last_key) {
      const auto t = g.tiles.find(key);
      tile = t == g.tiles.end() ? nullptr : &t->second;
      last_key = key, looked_up = true;
    }
    if (!tile || tile->fit->empty()) continue;
    const Eigen::Vector2d x = xg - tile->offset;  // tile frame
    // Far from the tile (old runs translated differently): outside the
    // window's guaranteed training coverage.
    if (x.x() < (tx - 0.5 * o_.tau_train) * l ||
        x.x() > (tx + 1 + 0.5 * o_.tau_train) * l ||
        x.y() < (ty - 0.5 * o_.tau_train) * l ||
        x.y() > (ty + 1 + 0.5 * o_.tau_train) * l)
      continue;
    const Fit& fit = *tile->fit;
    if (fit.Distance(x) > prox) continue;  // Algorithm 3 line 9
    const double mean = fit.Mean(x);
    const double s2 = ping.var[b] + noise2 + fit.Variance(x);
    const double r = ping.depth[b] - mean;
    // eq. (5), robust.
    const double p = (1 - o_.outlier_prob) * std::exp(-0.5 * r * r / s2) /
                         std::sqrt(2 * M_PI * s2) +
                     uniform;
    loglik[b] = static_cast<float>(std::log(p));
    diff[b] = static_cast<float>(std::fabs(r));
    ++n;
  }
  return n;
}

GridMap TrajectoryMap::Render(const AncestryTree& tree,
                              AncestryTree::Node leaf) const {
  GridMap m;
  m.kind = "bathymetry";
  m.cell_m = 1.0;
  const std::vector<Eigen::Vector2f> path = history_->Path(tree, leaf);
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0,
         y1 = -x0;
  for (int p = 0; p < history_->pings(); ++p) {
    const PingGeometry& g = history_->ping(p);
    const Eigen::Vector2f v = path[history_->ping_step(p)];
    for (size_t b = 0; b < g.size(); ++b) {
      x0 = std::min<double>(x0, v.x() + g.offset[b].x()),
      x1 = std::max<double>(x1, v.x() + g.offset[b].x());
      y0 = std::min<double>(y0, v.y() + g.offset[b].y()),
      y1 = std::max<double>(y1, v.y() + g.offset[b].y());
    }
  }
  if (!(x1 >= x0)) return m;
  m.x0_m = std::floor(x0), m.y0_m = std::floor(y0);
  m.nx = static_cast<int>(std::floor(x1 - m.x0_m)) + 1;
  m.ny = static_cast<int>(std::floor(y1 - m.y0_m)) + 1;
  // Per cell: depth sum, sum of squares and count; the first two become
  // the mean and its standard error in place (the map of a long mission
  // has millions of cells).
  std::vector<double> sum(static_cast<size_t>(m.nx) * m.ny, 0.0),
      sum2(sum.size(), 0.0);
  std::vector<uint32_t> cnt(sum.size(), 0);
  for (int p = 0; p < history_->pings(); ++p) {
    const PingGeometry& g = history_->ping(p);
    const Eigen::Vector2f v = path[history_->ping_step(p)];
    for (size_t b = 0; b < g.size(); ++b) {
      const int i = std::clamp(
          static_cast<int>(v.x() + g.offset[b].x() - m.x0_m), 0, m.nx - 1);
      const int j = std::clamp(
          static_cast<int>(v.y() + g.offset[b].y() - m.y0_m), 0, m.ny - 1);
      sum[static_cast<size_t>(j) * m.nx + i] += g.depth[b];
      sum2[static_cast<size_t>(j) * m.nx + i] +=
          static_cast<double>(g.depth[b]) * g.depth[b];
      cnt[static_cast<size_t>(j) * m.nx + i] += 1;
    }
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (size_t k = 0; k < sum.size(); ++k) {
    const double n = cnt[k];
    const double mean = n > 0 ? sum[k] / n : kNaN;
    // The standard error of the cell's mean: the soundings' sample spread
    // over sqrt(n); unknown for fewer than two soundings.
    const double var =
        n > 1 ? std::max(0.0, (sum2[k] - sum[k] * mean) / (n - 1)) : kNaN;
    sum2[k] = std::sqrt(var / n);
    sum[k] = mean;
  }
  std::vector<uint32_t>().swap(cnt);
  m.values = std::move(sum);
  m.std_m = std::move(sum2);
  return m;
}

size_t TrajectoryMap::MemoryBytes() const {
  size_t b = cache_bytes_ + footprint_.capacity() * sizeof(Eigen::Vector4f);
  for (const auto& [k, v] : index_) b += 48 + v.capacity() * 4;
  return b;
}

}  // namespace auvslam
