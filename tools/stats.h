// Descriptive and paired statistics of comparison runs: mean, median,
// sample standard deviation, quantiles, the percentile-bootstrap confidence
// interval of the mean (Efron & Tibshirani 1993 ch. 13) and the Wilcoxon
// signed-rank test (Wilcoxon 1945) with the win fraction and the median of
// paired differences. Plain functions on value vectors; the comparison
// summary (tools/report.h) decides what is paired with what.
#ifndef AUVSLAM_TOOLS_STATS_H_
#define AUVSLAM_TOOLS_STATS_H_

#include <cstdint>
#include <vector>

namespace auvslam {

// Arithmetic mean; NaN for an empty sample.
double Mean(const std::vector<double>& x);
// Middle order statistic (mean of the two middle ones for even n); NaN for
// an empty sample.
double Median(std::vector<double> x);
// Sample standard deviation sqrt(sum (x - mean)^2 / (n - 1)); 0 for n < 2.
double SampleStd(const std::vector<double>& x);
// Quantile q in [0, 1] by linear interpolation between the order statistics
// x(1) <= ... <= x(n) at position 1 + q (n - 1) (Hyndman & Fan 1996 type 7,
// the default of R and NumPy); NaN for an empty sample.
double Quantile(std::vector<double> x, double q);

struct Interval {
  double lo = 0;
  double hi = 0;
};

// Resamples of the bootstrap confidence interval.
inline constexpr int kBootstrapResamples = 2000;

// Percentile-bootstrap 95 % confidence interval of the mean: `resamples`
// samples of size n drawn with replacement from x by an Rng seeded with
// `seed`, the interval between the 2.5 % and 97.5 % quantiles (Quantile) of
// their means. The same x, seed and resamples give the same interval.
// n = 1 gives [x0, x0]; an empty sample gives [NaN, NaN]. The percentile
// interval is known to be somewhat narrow for small n (coverage ~93 % at
// n = 20 for normal data).
Interval BootstrapMeanCi95(const std::vector<double>& x, uint64_t seed,
                           int resamples = kBootstrapResamples);

// Magnitudes within this relative tolerance of each other count as equal:
// paired values as a tie (zero difference), |differences| as tied ranks.
// It absorbs the rounding noise of averaging (e.g. 6.8e-17 instead of 0).
inline constexpr double kTieRelativeTolerance = 1e-9;

struct SignedRankResult {
  int n = 0;           // nonzero differences (the test's sample size)
  double w_plus = 0;   // sum of the ranks of the positive differences
  double w_minus = 0;  // sum of the ranks of the negative differences
  double p = 1;        // two-sided p-value of H0: median difference 0
  bool exact = true;   // exact null distribution (else normal approximation)
};

// Wilcoxon signed-rank test (Wilcoxon 1945) of the paired differences d.
// Zero differences (|d| <= kTieRelativeTolerance max|d|, or exactly 0) are
// dropped before ranking (Wilcoxon's convention), |d| are ranked with tied
// magnitudes getting their mean rank. For n <= 25 nonzero differences
// without ties the p-value comes from the exact null distribution of W+
// (SignedRankExactP); otherwise from the normal approximation with tie and
// continuity correction (SignedRankNormalP). n = 0 gives p = 1.
SignedRankResult WilcoxonSignedRank(const std::vector<double>& d);

// Exact two-sided p of W+ = w_plus for n untied nonzero differences:
// under H0 every one of the 2^n sign assignments of the ranks 1..n is
// equally likely; the number of them with W+ = w is the number of subsets
// of {1..n} summing to w (counted by dynamic programming over the ranks).
// p = min(1, 2 P(W+ <= min(w_plus, n(n+1)/2 - w_plus))). 0 <= n <= 50.
double SignedRankExactP(int n, int w_plus);

// Normal approximation of the two-sided p of W+ = w_plus (Hollander, Wolfe
// & Chicken 2014 §3.1): mean n(n+1)/4, variance n(n+1)(2n+1)/24 -
// tie_term/48 with tie_term = sum over groups of tied |d| of t^3 - t,
// continuity correction 0.5: z = max(0, |W+ - mean| - 0.5) / sd,
// p = erfc(z / sqrt 2). A zero variance gives p = 1.
double SignedRankNormalP(int n, double w_plus, double tie_term);

// Paired a[i] - b[i] with differences within kTieRelativeTolerance of
// max(|a[i]|, |b[i]|) set to exactly 0 (equal up to rounding).
// a and b have the same size.
std::vector<double> PairedDifferences(const std::vector<double>& a,
                                      const std::vector<double>& b);

// Fraction of pairs in which a is better than b for a lower-is-better
// quantity: a[i] < b[i] counts 1, a tie (PairedDifferences zero) counts
// 1/2; NaN for no pairs.
double WinFraction(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_STATS_H_
