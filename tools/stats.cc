#include "tools/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/check.h"
#include "datasets/random.h"

namespace auvslam {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The exact distribution is used up to this many untied differences.
constexpr int kMaxExactN = 25;

}  // namespace

double Mean(const std::vector<double>& x) {
  if (x.empty()) return kNaN;
  double s = 0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

double Median(std::vector<double> x) { return Quantile(std::move(x), 0.5); }

double SampleStd(const std::vector<double>& x) {
  if (x.size() < 2) return 0.0;
  const double m = Mean(x);
  double ss = 0;
  for (double v : x) ss += (v - m) * (v - m);
  return std::sqrt(ss / static_cast<double>(x.size() - 1));
}

double Quantile(std::vector<double> x, double q) {
  if (x.empty()) return kNaN;
  std::sort(x.begin(), x.end());
  const double h = std::clamp(q, 0.0, 1.0) * static_cast<double>(x.size() - 1);
  const size_t k = static_cast<size_t>(std::floor(h));
  if (k + 1 >= x.size()) return x.back();
  return x[k] + (h - static_cast<double>(k)) * (x[k + 1] - x[k]);
}

Interval BootstrapMeanCi95(const std::vector<double>& x, uint64_t seed,
                           int resamples) {
  AUVSLAM_CHECK(resamples > 0);
  if (x.empty()) return {kNaN, kNaN};
  if (x.size() == 1) return {x[0], x[0]};
  Rng rng(seed);
  std::vector<double> means(static_cast<size_t>(resamples));
  for (double& m : means) {
    double s = 0;
    for (size_t i = 0; i < x.size(); ++i) s += x[rng.UniformInt(x.size())];
    m = s / static_cast<double>(x.size());
  }
  std::sort(means.begin(), means.end());
  return {Quantile(means, 0.025), Quantile(means, 0.975)};
}

double SignedRankExactP(int n, int w_plus) {
  AUVSLAM_CHECK(n >= 0 && n <= 50);
  const int total = n * (n + 1) / 2;
  AUVSLAM_CHECK(w_plus >= 0 && w_plus <= total);
  // count[w] = number of subsets of {1..k} with sum w, k = 1..n. Exact in
  // doubles: at most 2^50 < 2^53.
  std::vector<double> count(static_cast<size_t>(total) + 1, 0.0);
  count[0] = 1;
  for (int k = 1; k <= n; ++k)
    for (int w = k * (k + 1) / 2; w >= k; --w) count[w] += count[w - k];
  const int tail = std::min(w_plus, total - w_plus);
  double below = 0;
  for (int w = 0; w <= tail; ++w) below += count[w];
  return std::min(1.0, 2.0 * below / std::ldexp(1.0, n));
}

double SignedRankNormalP(int n, double w_plus, double tie_term) {
  const double nn = n;
  const double mean = nn * (nn + 1) / 4;
  const double var = nn * (nn + 1) * (2 * nn + 1) / 24 - tie_term / 48;
  if (!(var > 0)) return 1.0;
  const double z =
      std::max(0.0, std::fabs(w_plus - mean) - 0.5) / std::sqrt(var);
  return std::min(1.0, std::erfc(z / std::sqrt(2.0)));
}

SignedRankResult WilcoxonSignedRank(const std::vector<double>& d) {
  double scale = 0;
  for (double v : d) scale = std::max(scale, std::fabs(v));
  std::vector<std::pair<double, bool>> nz;  // |d|, positive
  for (double v : d)
    if (v != 0 && std::fabs(v) > kTieRelativeTolerance * scale)
      nz.emplace_back(std::fabs(v), v > 0);
  std::sort(nz.begin(), nz.end());
  SignedRankResult r;
  r.n = static_cast<int>(nz.size());
  if (r.n == 0) return r;
  // Mean ranks over groups of tied magnitudes.
  double tie_term = 0;
  for (size_t i = 0; i < nz.size();) {
    size_t j = i + 1;
    while (j < nz.size() &&
           nz[j].first - nz[i].first <= kTieRelativeTolerance * nz[j].first)
      ++j;
    const double t = static_cast<double>(j - i);
    const double rank = 0.5 * (static_cast<double>(i + 1 + j));
    for (size_t k = i; k < j; ++k)
      (nz[k].second ? r.w_plus : r.w_minus) += rank;
    tie_term += t * t * t - t;
    i = j;
  }
  r.exact = r.n <= kMaxExactN && tie_term == 0;
  r.p = r.exact ? SignedRankExactP(r.n, static_cast<int>(std::lround(r.w_plus)))
                : SignedRankNormalP(r.n, r.w_plus, tie_term);
  return r;
}

std::vector<double> PairedDifferences(const std::vector<double>& a,
                                      const std::vector<double>& b) {
  AUVSLAM_CHECK(a.size() == b.size());
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    d[i] = a[i] - b[i];
    const double scale = std::max(std::fabs(a[i]), std::fabs(b[i]));
    if (std::fabs(d[i]) <= kTieRelativeTolerance * scale) d[i] = 0;
  }
  return d;
}

double WinFraction(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> d = PairedDifferences(a, b);
  if (d.empty()) return kNaN;
  double wins = 0;
  for (double v : d) wins += v < 0 ? 1.0 : v == 0 ? 0.5 : 0.0;
  return wins / static_cast<double>(d.size());
}

}  // namespace auvslam
