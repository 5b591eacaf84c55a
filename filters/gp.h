// Gaussian-process regression with the sparse covariance of Melkumyan &
// Ramos (2009), as BPSLAM's trajectory maps use it (seed 001 §3.4):
//
//   k(d; l, s0) = s0 [ (2 + cos(2 pi d / l)) / 3 (1 - d / l) + sin(2 pi d / l) / (2 pi) ]  for d < l,
//   k = 0 for d >= l                                                           (eq. 3)
//
// so K is exactly sparse. Mean function = training mean. Algorithm 2:
// L = chol(K + W), alpha = L^T \ (L \ y), mean = k*^T alpha, var = k** - v^T v
// with v = L \ k*, and log p(y | X) = -1/2 y^T alpha - sum log L_ii - n/2 log 2 pi.
// Dense (Eigen LLT) or sparse (CHOLMOD) factorisation; the same numbers.
#ifndef AUVSLAM_FILTERS_GP_H_
#define AUVSLAM_FILTERS_GP_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "datasets/status.h"

namespace auvslam {

struct GpHyperparameters {
  double length_m = 10.0;  // l: support radius of the kernel
  double sigma0 = 1.0;     // s0: signal variance scale, m^2
  double noise_std_m = 0.1;  // added to each point's own variance
};

// eq. (3) and its derivatives with respect to l and s0.
double SparseKernel(double d, double l, double sigma0);
double SparseKernelDl(double d, double l, double sigma0);

class GaussianProcess2d {
 public:
  enum class Solver { kDense, kSparseCholmod };
  GaussianProcess2d();
  ~GaussianProcess2d();
  // Trains on points X (x, y), values z with per-point variances `var`
  // (may be empty: noise only). Error if the system is not positive definite.
  Status Fit(const std::vector<Eigen::Vector2d>& X, const Eigen::VectorXd& z, const Eigen::VectorXd& var,
             const GpHyperparameters& h, Solver solver);
  // Predictive mean and variance of g at x (Algorithm 2 lines 3-5).
  void Predict(const Eigen::Vector2d& x, double* mean, double* variance) const;
  // log p(z | X) (Algorithm 2 line 6) and, optionally, its gradient with
  // respect to (l, s0, noise_std) (1/2 tr((alpha alpha^T - K^-1) dK/dtheta)).
  double LogMarginalLikelihood(Eigen::Vector3d* gradient = nullptr) const;
  size_t nonzeros() const { return nonzeros_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<Eigen::Vector2d> X_;
  Eigen::VectorXd alpha_, var_;
  double mean_ = 0;
  GpHyperparameters h_;
  size_t nonzeros_ = 0;
};

// Hyperparameter learning (seed 001 §3.4): maximises log p(z | X) over
// (l, s0, noise_std) by gradient ascent in log space with a backtracking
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
Status LearnGpHyperparameters(const std::vector<Eigen::Vector2d>& X, const Eigen::VectorXd& z,
                              const Eigen::VectorXd& var, const GpHyperparameters& initial,
                              const GpLearnOptions& options, GpLearnResult* result);

}  // namespace auvslam

#endif  // AUVSLAM_FILTERS_GP_H_
