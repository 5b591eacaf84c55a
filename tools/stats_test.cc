#include "tools/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "datasets/random.h"

namespace auvslam {
namespace {

TEST(Stats, MeanMedianStdQuantileByHand) {
  const std::vector<double> x = {4, 1, 3, 2, 10};
  EXPECT_DOUBLE_EQ(Mean(x), 4.0);
  EXPECT_DOUBLE_EQ(Median(x), 3.0);
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
  // Squares of deviations 0 + 9 + 1 + 4 + 36 = 50, / (n - 1) = 12.5.
  EXPECT_DOUBLE_EQ(SampleStd(x), std::sqrt(12.5));
  EXPECT_EQ(SampleStd({7}), 0.0);
  // Sorted 1 2 3 4 10: position 1 + 0.25 * 4 = 2 -> 2; 0.9 -> 4.6 -> 4 + 0.6
  // * 6.
  EXPECT_DOUBLE_EQ(Quantile(x, 0.25), 2.0);
  EXPECT_DOUBLE_EQ(Quantile(x, 0.9), 7.6);
  EXPECT_DOUBLE_EQ(Quantile(x, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile(x, 1.0), 10.0);
  EXPECT_TRUE(std::isnan(Mean({})));
  EXPECT_TRUE(std::isnan(Median({})));
}

// Number of the 2^n sign assignments of the ranks 1..n whose W+ is at most
// w, by brute force.
double BruteForceCountAtMost(int n, int w) {
  double count = 0;
  for (uint32_t signs = 0; signs < (1u << n); ++signs) {
    int wp = 0;
    for (int r = 1; r <= n; ++r)
      if (signs & (1u << (r - 1))) wp += r;
    if (wp <= w) ++count;
  }
  return count;
}

TEST(Stats, ExactSignedRankMatchesBruteForceEnumeration) {
  for (int n : {1, 2, 3, 5, 8, 12, 16}) {
    const int total = n * (n + 1) / 2;
    for (int w = 0; w <= total; ++w) {
      const double tail = BruteForceCountAtMost(n, std::min(w, total - w));
      const double expected = std::min(1.0, 2 * tail / std::ldexp(1.0, n));
      EXPECT_DOUBLE_EQ(SignedRankExactP(n, w), expected) << n << " " << w;
    }
  }
}

TEST(Stats, ExactSignedRankTableValueN10W8) {
  // The two-sided 5 % critical value of the tables for n = 10 is W = 8:
  // 25 of the 1024 sign assignments have W+ <= 8, p = 50 / 1024.
  const double count = BruteForceCountAtMost(10, 8);
  EXPECT_EQ(count, 25);
  EXPECT_DOUBLE_EQ(SignedRankExactP(10, 8), 2 * count / 1024);
  EXPECT_NEAR(SignedRankExactP(10, 8), 0.04883, 1e-5);
  EXPECT_GT(SignedRankExactP(10, 9), 0.05);  // 9 is not significant
  // Ten differences, ranks 1, 3 and 4 negative: W+ = 55 - 8 = 47, W- = 8.
  std::vector<double> d = {-0.1, 0.2, -0.3, -0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  const SignedRankResult r = WilcoxonSignedRank(d);
  EXPECT_EQ(r.n, 10);
  EXPECT_DOUBLE_EQ(r.w_plus, 47);
  EXPECT_DOUBLE_EQ(r.w_minus, 8);
  EXPECT_TRUE(r.exact);
  EXPECT_DOUBLE_EQ(r.p, 50.0 / 1024);
}

TEST(Stats, WilcoxonTextbookDepressionScores) {
  // Hamilton depression scale factor before (x) and after (y) a
  // tranquilliser, 9 patients (Hollander, Wolfe & Chicken 2014 §3.1; the
  // example of R's wilcox.test). Differences x - y: 0.952 -0.147 1.022 0.43
  // 0.62 0.59 0.49 -0.08 0.01; the negative ones have ranks 2 and 3, so
  // W+ = 45 - 5 = 40. Subsets of 1..9 with sum <= 5: 1 + 1 + 1 + 2 + 2 + 3
  // = 10, so P(W+ >= 40) = 10 / 512 = 0.01953 and two-sided p = 20 / 512.
  const std::vector<double> x = {1.83, 0.50, 1.62, 2.48, 1.68,
                                 1.88, 1.55, 3.06, 1.30};
  const std::vector<double> y = {0.878, 0.647, 0.598, 2.05, 1.06,
                                 1.29,  1.06,  3.14,  1.29};
  const SignedRankResult r = WilcoxonSignedRank(PairedDifferences(x, y));
  EXPECT_EQ(r.n, 9);
  EXPECT_DOUBLE_EQ(r.w_plus, 40);
  EXPECT_DOUBLE_EQ(r.w_minus, 5);
  EXPECT_TRUE(r.exact);
  EXPECT_DOUBLE_EQ(r.p, 20.0 / 512);
  // y is lower (better) in 7 of the 9 pairs.
  EXPECT_DOUBLE_EQ(WinFraction(y, x), 7.0 / 9);
  EXPECT_DOUBLE_EQ(WinFraction(x, y), 2.0 / 9);
}

TEST(Stats, WilcoxonTiesAndZerosByHand) {
  // |d| = 1 1 2 2 3 3 3 4 plus two zeros (dropped): n = 8, ranks 1.5 1.5
  // 3.5 3.5 6 6 6 8, only the first -1 negative: W- = 1.5, W+ = 34.5.
  // Mean 8 * 9 / 4 = 18, variance 8 * 9 * 17 / 24 - (6 + 6 + 24) / 48 =
  // 51 - 0.75 = 50.25, z = (34.5 - 18 - 0.5) / sqrt(50.25).
  const std::vector<double> d = {-1, 1, 2, 0, 2, 3, 3, 3, 4, 0};
  const SignedRankResult r = WilcoxonSignedRank(d);
  EXPECT_EQ(r.n, 8);
  EXPECT_DOUBLE_EQ(r.w_plus, 34.5);
  EXPECT_DOUBLE_EQ(r.w_minus, 1.5);
  EXPECT_FALSE(r.exact);
  EXPECT_NEAR(r.p, std::erfc(16 / std::sqrt(50.25) / std::sqrt(2.0)), 1e-14);
  EXPECT_NEAR(r.p, 0.0240, 5e-4);
  // Differences that are rounding noise are zeros; nothing is left.
  const SignedRankResult none =
      WilcoxonSignedRank(PairedDifferences({0.3, 0.1 + 0.2}, {0.1 + 0.2, 0.3}));
  EXPECT_EQ(none.n, 0);
  EXPECT_EQ(none.p, 1.0);
  // Magnitudes equal up to rounding are tied: normal approximation.
  EXPECT_FALSE(WilcoxonSignedRank({0.3, -(0.1 + 0.2), 0.5}).exact);
}

TEST(Stats, NormalApproximationCloseToExactForN25To30) {
  for (int n = 25; n <= 30; ++n) {
    const int total = n * (n + 1) / 2;
    for (int w = 0; w <= total; w += 7) {
      const double exact = SignedRankExactP(n, w);
      const double normal = SignedRankNormalP(n, w, 0);
      // Within 0.008 everywhere (without the continuity correction the
      // largest gap is 0.015).
      EXPECT_NEAR(normal, exact, 0.008) << n << " " << w;
    }
  }
  // 26 untied differences take the normal path.
  std::vector<double> d;
  for (int k = 1; k <= 26; ++k) d.push_back(k % 3 == 0 ? -k : k);
  const SignedRankResult r = WilcoxonSignedRank(d);
  EXPECT_FALSE(r.exact);
  EXPECT_DOUBLE_EQ(r.p, SignedRankNormalP(26, r.w_plus, 0));
}

TEST(Stats, WinFractionCountsTiesHalf) {
  EXPECT_DOUBLE_EQ(WinFraction({1, 2, 3, 4}, {2, 2, 1, 5}), (2 + 0.5) / 4);
  // Equal up to rounding is a tie.
  EXPECT_DOUBLE_EQ(WinFraction({0.1 + 0.2}, {0.3}), 0.5);
  EXPECT_TRUE(std::isnan(WinFraction({}, {})));
}

TEST(Stats, BootstrapReproducibleFromItsSeed) {
  const std::vector<double> x = {0.31, 0.29, 0.35, 0.40, 0.27, 0.33, 0.30};
  const Interval a = BootstrapMeanCi95(x, 42), b = BootstrapMeanCi95(x, 42);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  const Interval c = BootstrapMeanCi95(x, 43);
  EXPECT_TRUE(c.lo != a.lo || c.hi != a.hi);
  EXPECT_LT(a.lo, Mean(x));
  EXPECT_GT(a.hi, Mean(x));
  // Inside the sample's range.
  EXPECT_GE(a.lo, 0.27);
  EXPECT_LE(a.hi, 0.40);
  const Interval one = BootstrapMeanCi95({2.5}, 1);
  EXPECT_EQ(one.lo, 2.5);
  EXPECT_EQ(one.hi, 2.5);
}

TEST(Stats, BootstrapCoversTheTrueMeanAbout95Percent) {
  // 400 samples of 20 from N(5, 2^2): the interval should cover 5 in about
  // 93-95 % of them (percentile intervals run a little narrow at n = 20;
  // binomial sd of the fraction 1.1 %), and its width should be about that
  // of the t interval 2 * 2.09 * 2 / sqrt(20) = 1.87. A 68 % or a 99.9 %
  // interval, or one built from the sample sd instead of the standard error,
  // fails these bounds.
  int covered = 0;
  double width = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    Rng rng = Rng::Substream(2026, t);
    std::vector<double> x(20);
    for (double& v : x) v = rng.Gaussian(5.0, 2.0);
    const Interval ci = BootstrapMeanCi95(x, 1000 + t);
    covered += ci.lo <= 5.0 && 5.0 <= ci.hi;
    width += (ci.hi - ci.lo) / trials;
  }
  const double coverage = covered / static_cast<double>(trials);
  EXPECT_GE(coverage, 0.895);
  EXPECT_LE(coverage, 0.98);
  EXPECT_GT(width, 1.45);
  EXPECT_LT(width, 1.95);
}

}  // namespace
}  // namespace auvslam
