#include "frontend/scan_matcher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "datasets/random.h"

namespace auvslam {

double MatchScore(const BinaryGrid& map,
                  const std::vector<Eigen::Vector2d>& pts, const SE2& pose) {
  if (pts.empty()) return 0;
  // In cell units: no division per point (the matchers' inner loop).
  const double inv = 1.0 / map.resolution_m;
  const double c = std::cos(pose.yaw()) * inv, s = std::sin(pose.yaw()) * inv;
  const double ox = (pose.x() - map.x0_m) * inv,
               oy = (pose.y() - map.y0_m) * inv;
  int hits = 0;
  for (const auto& p : pts)
    hits += map.At(static_cast<int>(std::floor(ox + c * p.x() - s * p.y())),
                   static_cast<int>(std::floor(oy + s * p.x() + c * p.y())));
  return static_cast<double>(hits) / pts.size();
}

namespace {

using Pose3 = Eigen::Vector3d;  // x, y, yaw

struct Evaluator {
  const BinaryGrid& map;
  const std::vector<Eigen::Vector2d>& pts;
  long evaluations = 0;
  // Disagreement (Mu et al. 2022 fitness): lower is better.
  double Disagreement(const Pose3& x) {
    ++evaluations;
    return 1.0 - MatchScore(map, pts, SE2(x(0), x(1), x(2)));
  }
};

// The hit-fraction fitness is flat over a band of poses (a wall band is
// several cells thick): take the centre of the equally best poses, not the
// first one met, which biases the matchers in their search order (yaw bias
// of -0.5 deg on harbor-fls, docs/BENCHMARKS.md). Where the tied poses lie
// on separate plateaus their centre scores worse: then keep `best`.
Pose3 PlateauCentre(const Pose3& centre, const Pose3& best, double best_f,
                    Evaluator* ev) {
  return ev->Disagreement(centre) <= best_f ? centre : best;
}

// Covariance from the evaluated samples: weights exp(-N (f - f*) / 2) with N
// the number of points (a likelihood in the number of disagreeing points),
// floored at the map's resolution.
Eigen::Matrix3d SampleCovariance(const std::vector<Pose3>& xs,
                                 const std::vector<double>& fs,
                                 const Pose3& best, double best_f, int n_points,
                                 double resolution, double yaw_floor) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  double wsum = 0;
  for (size_t k = 0; k < xs.size(); ++k) {
    const double a = -0.5 * n_points * (fs[k] - best_f);
    if (a < -60) continue;  // weight below 1e-26: no contribution
    const double w = std::exp(a);
    Pose3 d = xs[k] - best;
    if (std::abs(d(2)) > M_PI) d(2) = WrapAngle(d(2));
    C += w * d * d.transpose();
    wsum += w;
  }
  if (wsum > 0) C /= wsum;
  const double sr = resolution / 2;
  C += Eigen::Vector3d(sr * sr, sr * sr, yaw_floor * yaw_floor).asDiagonal();
  return 0.5 * (C + C.transpose());
}

// The covariance from the 5 x 7 x 7 neighbourhood of the best pose (steps
// dt in translation, dyaw in yaw), yaw floored at dyaw / 2.
Eigen::Matrix3d NeighbourhoodCovariance(const Pose3& best, double best_f,
                                        double dt, double dyaw,
                                        double resolution, Evaluator* ev) {
  std::vector<Pose3> xs;
  std::vector<double> fs;
  for (int a = -2; a <= 2; ++a)
    for (int i = -3; i <= 3; ++i)
      for (int j = -3; j <= 3; ++j) {
        const Pose3 x = best + Pose3(i * dt, j * dt, a * dyaw);
        xs.push_back(x);
        fs.push_back(ev->Disagreement(x));
      }
  return SampleCovariance(xs, fs, best, best_f,
                          static_cast<int>(ev->pts.size()), resolution,
                          dyaw / 2);
}

class ExhaustiveMatcher : public ScanMatcher {
 public:
  explicit ExhaustiveMatcher(const ScanMatcherOptions& o) : o_(o) {}
  ScanMatchResult Match(const BinaryGrid& map,
                        const ScanMatchRequest& r) const override {
    const auto t0 = std::chrono::steady_clock::now();
    Evaluator ev{map, *r.points_body};
    double max_range = 1.0;
    for (const auto& p : *r.points_body)
      max_range = std::max(max_range, p.norm());
    double dt = map.resolution_m * o_.exhaustive_step_cells,
           dyaw = dt / max_range;
    const Pose3 prior(r.prior.x(), r.prior.y(), r.prior.yaw());
    int nx, ny, na;
    auto size_grid = [&] {
      nx = static_cast<int>(std::ceil(r.window(0) / dt));
      ny = static_cast<int>(std::ceil(r.window(1) / dt));
      na = static_cast<int>(std::ceil(r.window(2) / dyaw));
      return (2.0 * nx + 1) * (2.0 * ny + 1) * (2.0 * na + 1);
    };
    // Within the budget, the plateau centre and the covariance's 5 x 7 x 7
    // neighbourhood (below) included: coarsen every step by 2 % until the
    // grid fits.
    const double budget =
        std::max(1.0, static_cast<double>(o_.exhaustive_max_evaluations) - 1 -
                          5 * 7 * 7);
    while (size_grid() > budget && o_.exhaustive_max_evaluations > 0 &&
           (nx > 0 || ny > 0 || na > 0)) {
      dt *= 1.02;
      dyaw *= 1.02;
    }
    Pose3 best = prior, tied_sum = Pose3::Zero();
    double best_f = 2;
    int tied = 0;
    for (int a = -na; a <= na; ++a)
      for (int i = -nx; i <= nx; ++i)
        for (int j = -ny; j <= ny; ++j) {
          const Pose3 x = prior + Pose3(i * dt, j * dt, a * dyaw);
          const double f = ev.Disagreement(x);
          if (f < best_f) {
            best_f = f;
            best = x;
            tied_sum = x;
            tied = 1;
          } else if (f == best_f) {
            tied_sum += x;
            ++tied;
          }
        }
    if (tied > 1) best = PlateauCentre(tied_sum / tied, best, best_f, &ev);
    ScanMatchResult res;
    res.pose = SE2(best(0), best(1), best(2));
    res.score = 1 - best_f;
    res.success = res.score >= o_.min_score;
    res.covariance =
        NeighbourhoodCovariance(best, best_f, dt, dyaw, map.resolution_m, &ev);
    res.summary.iterations = 1;
    res.summary.evaluations = ev.evaluations;
    res.summary.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    return res;
  }

 private:
  ScanMatcherOptions o_;
};

// One GA / PSO-GA search (Mu et al. 2022 §3.3, Fig. 6): the population,
// each individual's PSO velocity and personal best, and every pose
// evaluated (for the covariance).
class GeneticSearch {
 public:
  GeneticSearch(const ScanMatcherOptions& o, bool pso,
                const ScanMatchRequest& r, Evaluator* ev)
      : o_(o),
        pso_(pso),
        ev_(ev),
        rng_(r.seed),
        prior_(r.prior.x(), r.prior.y(), r.prior.yaw()),
        w_(r.window),
        // Keep the search density when the window grows: the population
        // scales with the window's extent in units of 1 m (at least the
        // configured one).
        n_(static_cast<int>(std::ceil(
            o.population * std::max(1.0, std::max(w_(0), w_(1)) / 1.0)))) {
    Initialize();
  }

  // One generation: selection and crossover, then mutation.
  void Generation() {
    Crossover();
    Mutate();
  }

  // The best individual's index.
  int Best() const {
    return static_cast<int>(std::min_element(f_.begin(), f_.end()) -
                            f_.begin());
  }
  const std::vector<Pose3>& x() const { return x_; }
  const std::vector<double>& f() const { return f_; }
  const std::vector<Pose3>& all_x() const { return all_x_; }
  const std::vector<double>& all_f() const { return all_f_; }

 private:
  // Initial population: uniform in the window, the prior included.
  void Initialize() {
    const int n = n_;
    const Pose3& prior = prior_;
    const Pose3& w = w_;
    Rng& rng = rng_;
    x_.resize(n), v_.assign(n, Pose3::Zero()), pbest_.resize(n);
    f_.resize(n), pbest_f_.resize(n);
    for (int k = 0; k < n; ++k) {
      x_[k] = k == 0 ? prior : prior + UniformVector<3>(rng, -w, w);
      f_[k] = ev_->Disagreement(x_[k]);
      pbest_[k] = x_[k];
      pbest_f_[k] = f_[k];
    }
    all_x_ = x_;
    all_f_ = f_;
  }

  // Rank by fitness, drop the worse half, and refill the population by
  // single-point crossover between random survivors.
  void Crossover() {
    const int n = n_;
    Rng& rng = rng_;
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return f_[a] < f_[b]; });
    const int half = n / 2;
    std::vector<Pose3> nx(n), nv(n), npb(n);
    std::vector<double> nf(n), npbf(n);
    for (int k = 0; k < half; ++k) {
      nx[k] = x_[order[k]];
      nf[k] = f_[order[k]];
      nv[k] = v_[order[k]];
      npb[k] = pbest_[order[k]];
      npbf[k] = pbest_f_[order[k]];
    }
    for (int k = half; k < n; ++k) {
      const int a = static_cast<int>(rng.UniformInt(half));
      const int b = static_cast<int>(rng.UniformInt(half));
      const int cut = 1 + static_cast<int>(rng.UniformInt(
                              2));  // genes [0, cut) from a, the rest from b
      Pose3 child;
      for (int g = 0; g < 3; ++g) child(g) = g < cut ? nx[a](g) : nx[b](g);
      nx[k] = child;
      nf[k] = ev_->Disagreement(child);
      all_x_.push_back(child);
      all_f_.push_back(nf[k]);
      // The child carries parent a's velocity and the better of its own
      // pose and a's personal best (the swarm's memory survives crossover).
      nv[k] = nv[a];
      if (npbf[a] < nf[k]) {
        npb[k] = npb[a];
        npbf[k] = npbf[a];
      } else {
        npb[k] = child;
        npbf[k] = nf[k];
      }
    }
    x_.swap(nx);
    f_.swap(nf);
    v_.swap(nv);
    pbest_.swap(npb);
    pbest_f_.swap(npbf);
  }

  // Mutation: GA perturbs at random; PSO-GA moves each individual by a PSO
  // velocity update and keeps the move only where fitness improves.
  void Mutate() {
    const int n = n_;
    const Pose3& w = w_;
    Rng& rng = rng_;
    const int g_best = Best();
    const Pose3 gbest = x_[g_best];
    for (int k = 0; k < n; ++k) {
      if (k == g_best) continue;
      Pose3 cand;
      if (pso_) {
        const Pose3 r1 = UniformVector<3>(rng);
        const Pose3 r2 = UniformVector<3>(rng);
        v_[k] = o_.pso_inertia * v_[k] +
                o_.pso_c1 * r1.cwiseProduct(pbest_[k] - x_[k]) +
                o_.pso_c2 * r2.cwiseProduct(gbest - x_[k]);
        cand = Clamp(x_[k] + v_[k]);
      } else {
        cand = Clamp(x_[k] + o_.mutation_std_fraction *
                                 GaussianVector<3>(rng).cwiseProduct(w));
      }
      const double fc = ev_->Disagreement(cand);
      all_x_.push_back(cand);
      all_f_.push_back(fc);
      if (!pso_ || fc <= f_[k]) {  // GA always mutates (elitism spares the
                                   // best); PSO-GA keeps improvements
        x_[k] = cand;
        f_[k] = fc;
        if (fc < pbest_f_[k]) {
          pbest_[k] = cand;
          pbest_f_[k] = fc;
        }
      }
    }
  }

  // A pose kept inside the search window.
  Pose3 Clamp(Pose3 x) const {
    for (int k = 0; k < 3; ++k)
      x(k) = std::clamp(x(k), prior_(k) - w_(k), prior_(k) + w_(k));
    return x;
  }

  const ScanMatcherOptions& o_;
  const bool pso_;
  Evaluator* ev_;
  Rng rng_;
  const Pose3 prior_, w_;
  const int n_;
  std::vector<Pose3> x_, v_, pbest_;
  std::vector<double> f_, pbest_f_;
  std::vector<Pose3> all_x_;
  std::vector<double> all_f_;
};

// GA and PSO-GA share the population machinery (Mu et al. 2022 §3.3).
class GeneticMatcher : public ScanMatcher {
 public:
  GeneticMatcher(const ScanMatcherOptions& o, bool pso) : o_(o), pso_(pso) {}
  ScanMatchResult Match(const BinaryGrid& map,
                        const ScanMatchRequest& r) const override {
    const auto t0 = std::chrono::steady_clock::now();
    Evaluator ev{map, *r.points_body};
    GeneticSearch search(o_, pso_, r, &ev);
    int gen = 0;
    for (; gen < o_.generations; ++gen) search.Generation();
    const std::vector<Pose3>& x = search.x();
    const std::vector<double>& f = search.f();
    const std::vector<Pose3>& all_x = search.all_x();
    const std::vector<double>& all_f = search.all_f();
    const int b = search.Best();
    Pose3 tied_sum = Pose3::Zero();
    int tied = 0;
    for (size_t k = 0; k < all_x.size(); ++k)
      if (all_f[k] == f[b]) {
        tied_sum += all_x[k];
        ++tied;
      }
    const Pose3 best =
        tied > 1 ? PlateauCentre(tied_sum / tied, x[b], f[b], &ev) : x[b];
    ScanMatchResult res;
    res.pose = SE2(best(0), best(1), best(2));
    res.score = 1 - f[b];
    res.success = res.score >= o_.min_score;
    res.covariance = SampleCovariance(
        all_x, all_f, best, f[b], static_cast<int>(r.points_body->size()),
        map.resolution_m, map.resolution_m / 20.0);
    res.summary.iterations = gen;
    res.summary.evaluations = ev.evaluations;
    res.summary.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    return res;
  }

 private:
  ScanMatcherOptions o_;
  bool pso_;
};

// Max-grids of levels 0..H: level h value at (i, j) = max of base cells
// [i, i + 2^h) x [j, j + 2^h).
std::vector<std::vector<uint8_t>> MaxGrids(const BinaryGrid& map, int H) {
  std::vector<std::vector<uint8_t>> levels(H + 1);
  levels[0] = map.occupied;
  for (int h = 1; h <= H; ++h) {
    const int step = 1 << (h - 1);
    levels[h].assign(map.occupied.size(), 0);
    for (int j = 0; j < map.ny; ++j)
      for (int i = 0; i < map.nx; ++i) {
        uint8_t v = 0;
        for (int dj = 0; dj <= step; dj += step)
          for (int di = 0; di <= step; di += step) {
            const int a = i + di, b = j + dj;
            if (a < map.nx && b < map.ny)
              v = std::max(v,
                           levels[h - 1][static_cast<size_t>(b) * map.nx + a]);
          }
        levels[h][static_cast<size_t>(j) * map.nx + i] = v;
      }
  }
  return levels;
}

// Multi-resolution branch and bound (Hess et al. 2016, Algorithm 3): for
// each yaw, translations are searched over tiles of 2^h cells whose score on
// the precomputed max-grid of level h bounds every pose inside the tile.
class BranchAndBoundMatcher : public ScanMatcher {
 public:
  explicit BranchAndBoundMatcher(const ScanMatcherOptions& o) : o_(o) {}
  ScanMatchResult Match(const BinaryGrid& map,
                        const ScanMatchRequest& r) const override {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Eigen::Vector2d>& pts = *r.points_body;
    const int H = std::max(0, o_.bnb_levels);
    const std::vector<std::vector<uint8_t>> levels = MaxGrids(map, H);
    double max_range = 1.0;
    for (const auto& p : pts) max_range = std::max(max_range, p.norm());
    const double res = map.resolution_m, dyaw = res / max_range;
    const int na = static_cast<int>(std::ceil(r.window(2) / dyaw));
    const int wx = static_cast<int>(std::ceil(r.window(0) / res)),
              wy = static_cast<int>(std::ceil(r.window(1) / res));
    long evaluations = 0;
    // Cell indices of the rotated points (translation offset 0) per yaw.
    std::vector<std::vector<std::pair<int, int>>> cells(2 * na + 1);
    for (int a = -na; a <= na; ++a) {
      const double yaw = r.prior.yaw() + a * dyaw, c = std::cos(yaw),
                   s = std::sin(yaw);
      auto& v = cells[a + na];
      v.reserve(pts.size());
      for (const auto& p : pts) {
        const double x = r.prior.x() + c * p.x() - s * p.y(),
                     y = r.prior.y() + s * p.x() + c * p.y();
        v.emplace_back(static_cast<int>(std::floor((x - map.x0_m) / res)),
                       static_cast<int>(std::floor((y - map.y0_m) / res)));
      }
    }
    auto score = [&](int a, int dx, int dy, int h) {
      ++evaluations;
      const auto& grid = levels[h];
      int sum = 0;
      for (const auto& [ci, cj] : cells[a + na]) {
        const int i = ci + dx, j = cj + dy;
        if (i >= 0 && j >= 0 && i < map.nx && j < map.ny)
          sum += grid[static_cast<size_t>(j) * map.nx + i];
      }
      return sum;
    };
    struct Candidate {
      int a, dx, dy, h, score;
    };
    std::vector<Candidate> stack;
    const int top = 1 << H;
    for (int a = -na; a <= na; ++a)
      for (int dx = -wx; dx <= wx; dx += top)
        for (int dy = -wy; dy <= wy; dy += top)
          stack.push_back({a, dx, dy, H, score(a, dx, dy, H)});
    std::sort(stack.begin(), stack.end(),
              [](const Candidate& p, const Candidate& q) {
                return p.score < q.score;
              });
    Candidate best{0, 0, 0, 0, -1};
    while (!stack.empty()) {  // depth first, best child last (popped first)
      const Candidate c = stack.back();
      stack.pop_back();
      if (c.score <= best.score) continue;
      if (c.h == 0) {
        if (c.dx >= -wx && c.dx <= wx && c.dy >= -wy && c.dy <= wy) best = c;
        continue;
      }
      const int half = 1 << (c.h - 1);
      std::vector<Candidate> kids;
      for (int ox : {0, half})
        for (int oy : {0, half}) {
          const int dx = c.dx + ox, dy = c.dy + oy;
          if (dx > wx || dy > wy) continue;
          kids.push_back({c.a, dx, dy, c.h - 1, score(c.a, dx, dy, c.h - 1)});
        }
      std::sort(kids.begin(), kids.end(),
                [](const Candidate& p, const Candidate& q) {
                  return p.score < q.score;
                });
      for (const auto& k : kids)
        if (k.score > best.score) stack.push_back(k);
    }
    ScanMatchResult out;
    const Pose3 bp(r.prior.x() + best.dx * res, r.prior.y() + best.dy * res,
                   r.prior.yaw() + best.a * dyaw);
    out.pose = SE2(bp(0), bp(1), bp(2));
    out.score = pts.empty()
                    ? 0
                    : static_cast<double>(std::max(best.score, 0)) / pts.size();
    Evaluator ev{map, pts};
    out.covariance =
        NeighbourhoodCovariance(bp, 1 - out.score, res, dyaw, res, &ev);
    out.success = out.score >= o_.min_score;
    out.summary.iterations = 1;
    out.summary.evaluations = evaluations + ev.evaluations;
    out.summary.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    return out;
  }

 private:
  ScanMatcherOptions o_;
};

// Wraps a matcher with the Ceres refinement.
class RefinedMatcher : public ScanMatcher {
 public:
  explicit RefinedMatcher(std::unique_ptr<ScanMatcher> inner)
      : inner_(std::move(inner)) {}
  ScanMatchResult Match(const BinaryGrid& map,
                        const ScanMatchRequest& r) const override {
    ScanMatchResult res = inner_->Match(map, r);
    const auto t0 = std::chrono::steady_clock::now();
    const SE2 refined = RefinePose(map, *r.points_body, res.pose);
    const double s = MatchScore(map, *r.points_body, refined);
    if (s >= res.score) {
      res.pose = refined;
      res.score = s;
    }
    res.summary.time_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    return res;
  }

 private:
  std::unique_ptr<ScanMatcher> inner_;
};

}  // namespace

std::unique_ptr<ScanMatcher> ScanMatcher::Create(const ScanMatcherOptions& o) {
  if (o.refine) {
    ScanMatcherOptions inner = o;
    inner.refine = false;
    return std::make_unique<RefinedMatcher>(Create(inner));
  }
  if (o.method == "bnb") return std::make_unique<BranchAndBoundMatcher>(o);
  if (o.method == "exhaustive") return std::make_unique<ExhaustiveMatcher>(o);
  if (o.method == "ga") return std::make_unique<GeneticMatcher>(o, false);
  if (o.method == "pso-ga") return std::make_unique<GeneticMatcher>(o, true);
  return nullptr;
}

}  // namespace auvslam
