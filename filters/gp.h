// Gaussian-process regression with the sparse covariance of Melkumyan &
// Ramos (2009), as BPSLAM's trajectory maps use it (Barkby et al. 2012 §3.4):
//
//   k(d; l, s0) = s0 [ (2 + cos(2 pi d / l)) / 3 (1 - d / l) + sin(2 pi d / l)
//   / (2 pi) ]  for d < l, k = 0 for d >= l (eq. 3)
//
// so K is exactly sparse. Mean function = training mean. Algorithm 2:
// L = chol(K + W), alpha = L^T \ (L \ y), mean = k*^T alpha, var = k** - v^T v
// with v = L \ k*, and log p(y | X) = -1/2 y^T alpha - sum log L_ii - n/2 log 2
// pi. Dense (Eigen LLT) or sparse (CHOLMOD) factorisation; the same numbers.
#ifndef AUVSLAM_FILTERS_GP_H_
#define AUVSLAM_FILTERS_GP_H_

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "datasets/status.h"

namespace auvslam {

struct GpHyperparameters {
  double length_m = 10.0;    // l: support radius of the kernel
  double sigma0 = 1.0;       // s0: signal variance scale, m^2
  double noise_std_m = 0.1;  // added to each point's own variance
};

// eq. (3) and its derivatives with respect to l and s0.
double SparseKernel(double d, double l, double sigma0);
// eq. (3) from a table of 4096 intervals in d / l, linear between nodes:
// within 3e-7 * sigma0 of SparseKernel, for the hot loops of regression.
const std::vector<double>& SparseKernelTable();
inline double SparseKernelTabulated(double d, double l, double sigma0) {
  static const std::vector<double>& table = SparseKernelTable();
  const double u = d / l * 4096;
  if (u >= 4096) return 0.0;
  const int k = static_cast<int>(u);
  return sigma0 * (table[k] + (u - k) * (table[k + 1] - table[k]));
}
double SparseKernelDl(double d, double l, double sigma0);

class GaussianProcess2d {
 public:
  enum class Solver { kDense, kSparseCholmod };
  GaussianProcess2d();
  ~GaussianProcess2d();
  // Use SparseKernelTabulated instead of the formula (set before Fit; for
  // hot loops where 3e-7 relative kernel error is immaterial).
  void set_tabulated_kernel(bool on) { tabulated_ = on; }
  // Trains on points X (x, y), values z with per-point variances `var`
  // (may be empty: noise only). Error if the system is not positive definite.
  Status Fit(const std::vector<Eigen::Vector2d>& X, const Eigen::VectorXd& z,
             const Eigen::VectorXd& var, const GpHyperparameters& h,
             Solver solver);
  // Predictive mean and variance of g at x (Algorithm 2 lines 3-5).
  void Predict(const Eigen::Vector2d& x, double* mean, double* variance) const;
  // The same at many points at once (line 4 as one triangular solve with
  // many right-hand sides); `mean` may be null.
  void PredictMany(const std::vector<Eigen::Vector2d>& x, Eigen::VectorXd* mean,
                   Eigen::VectorXd* variance) const;
  // log p(z | X) (Algorithm 2 line 6) and, optionally, its gradient with
  // respect to (l, s0, noise_std) (1/2 tr((alpha alpha^T - K^-1) dK/dtheta)).
  double LogMarginalLikelihood(Eigen::Vector3d* gradient = nullptr) const;
  size_t nonzeros() const { return nonzeros_; }
  // (K + W)^-1 (z - mean) and the mean function's value: the predictive
  // mean at x is training_mean() + sum_i k(|x - X_i|) alpha()(i).
  const Eigen::VectorXd& alpha() const { return alpha_; }
  double training_mean() const { return mean_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<Eigen::Vector2d> X_;
  Eigen::VectorXd alpha_, var_;
  double mean_ = 0;
  GpHyperparameters h_;
  size_t nonzeros_ = 0;
  bool tabulated_ = false;
  // A squared distance beyond which K(d) is exactly 0 (d >= l, and d / l
  // * 4096 >= 4096 for the table, with margin for rounding): pairs past it
  // skip the square root and the kernel.
  double CutoffSquared() const {
    return h_.length_m * h_.length_m * (1 + 1e-9);
  }
  double K(double d) const {
    return tabulated_ ? SparseKernelTabulated(d, h_.length_m, h_.sigma0)
                      : SparseKernel(d, h_.length_m, h_.sigma0);
  }
};

// Hyperparameter learning (Barkby et al. 2012 §3.4): maximises log p(z | X)
// over (l, s0, noise_std) by gradient ascent in log space with a backtracking
// line search, within the bounds below. Deterministic.
struct GpLearnOptions {
  int max_iterations = 40;
  double min_length_m = 0.5, max_length_m = 200.0;
  double min_noise_std_m = 1e-3;
  double tolerance = 1e-4;  // stop when the LML gains less than this per point
};
struct GpLearnResult {
  GpHyperparameters h;
  double log_marginal_likelihood = 0;
  int iterations = 0;
};
Status LearnGpHyperparameters(const std::vector<Eigen::Vector2d>& X,
                              const Eigen::VectorXd& z,
                              const Eigen::VectorXd& var,
                              const GpHyperparameters& initial,
                              const GpLearnOptions& options,
                              GpLearnResult* result);

}  // namespace auvslam

#endif  // AUVSLAM_FILTERS_GP_H_
