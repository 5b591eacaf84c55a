#include "filters/gp.h"

#include <Eigen/Cholesky>
#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <vector>

namespace auvslam {

double SparseKernel(double d, double l, double s0) {
  if (d >= l) return 0.0;
  const double u = d / l, c = std::cos(2 * M_PI * u),
               s = std::sin(2 * M_PI * u);
  return s0 * ((2 + c) / 3 * (1 - u) + s / (2 * M_PI));  // eq. (3)
}

const std::vector<double>& SparseKernelTable() {
  static const std::vector<double> table = [] {
    constexpr int kN = 4096;
    std::vector<double> t(kN + 2);
    for (int k = 0; k <= kN + 1; ++k)
      t[k] = SparseKernel(static_cast<double>(k) / kN, 1.0, 1.0);
    return t;
  }();
  return table;
}

double SparseKernelDl(double d, double l, double s0) {
  if (d >= l) return 0.0;
  const double u = d / l, c = std::cos(2 * M_PI * u),
               s = std::sin(2 * M_PI * u);
  const double dfdu = -2 * M_PI * s / 3 * (1 - u) - (2 + c) / 3 + c;
  return s0 * dfdu * (-d / (l * l));
}

struct GaussianProcess2d::Impl {
  Solver solver = Solver::kDense;
  Eigen::MatrixXd K;  // K + W (dense)
  Eigen::LLT<Eigen::MatrixXd> dense;
  Eigen::SparseMatrix<double> Ks;
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> sparse;
  Eigen::VectorXd y;  // centred values
  double logdet = 0;
  Eigen::VectorXd Solve(const Eigen::VectorXd& b) const {
    if (solver == Solver::kDense) return dense.solve(b);
    return sparse.solve(b);
  }
  // v^T v with v = L \ b, i.e. b^T (K + W)^-1 b.
  double Quad(const Eigen::VectorXd& b) const { return b.dot(Solve(b)); }
};

GaussianProcess2d::GaussianProcess2d() : impl_(std::make_unique<Impl>()) {}
GaussianProcess2d::~GaussianProcess2d() = default;

Status GaussianProcess2d::Fit(const std::vector<Eigen::Vector2d>& X,
                              const Eigen::VectorXd& z,
                              const Eigen::VectorXd& var,
                              const GpHyperparameters& h, Solver solver) {
  const int n = static_cast<int>(X.size());
  if (n == 0 || z.size() != n || (var.size() != 0 && var.size() != n))
    return Status::InvalidInput("GP: training sizes disagree");
  if (!(h.length_m > 0 && h.sigma0 > 0 && h.noise_std_m >= 0))
    return Status::InvalidInput("GP: bad hyperparameters");
  X_ = X;
  h_ = h;
  var_ = var.size() ? var : Eigen::VectorXd::Zero(n);
  mean_ = z.mean();  // m(X) = training mean (§3.4)
  impl_->y = z.array() - mean_;
  impl_->solver = solver;
  const double noise = h.noise_std_m * h.noise_std_m;
  const double cut2 = CutoffSquared();
  // Each pair once, (i, j) with j >= i; pairs beyond the support are zero.
  auto entry = [&](int i, int j) {
    const double d2 = (X[i] - X[j]).squaredNorm();
    if (i != j && d2 >= cut2) return 0.0;
    return K(std::sqrt(d2)) + (i == j ? noise + var_(i) : 0.0);
  };
  if (solver == Solver::kDense) {
    // Filled in place (no triplet list): the same entries.
    impl_->K = Eigen::MatrixXd::Zero(n, n);
    size_t nonzeros = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        const double k = entry(i, j);
        if (k == 0.0) continue;
        impl_->K(i, j) = impl_->K(j, i) = k;
        nonzeros += i == j ? 1 : 2;
      }
    nonzeros_ = nonzeros;
    impl_->dense.compute(impl_->K);
    if (impl_->dense.info() != Eigen::Success)
      return Status::InvalidInput("GP: K + W is not positive definite");
    impl_->logdet = 2 * impl_->dense.matrixLLT().diagonal().array().log().sum();
  } else {
    std::vector<Eigen::Triplet<double>> trip;
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        const double k = entry(i, j);
        if (k == 0.0) continue;
        trip.emplace_back(i, j, k);
        if (i != j) trip.emplace_back(j, i, k);
      }
    nonzeros_ = trip.size();
    impl_->Ks.resize(n, n);
    impl_->Ks.setFromTriplets(trip.begin(), trip.end());
    impl_->sparse.compute(impl_->Ks);
    if (impl_->sparse.info() != Eigen::Success)
      return Status::InvalidInput("GP: K + W is not positive definite");
    impl_->logdet = impl_->sparse.logDeterminant();
  }
  alpha_ = impl_->Solve(impl_->y);  // Algorithm 2 line 2
  return Status::Ok();
}

void GaussianProcess2d::Predict(const Eigen::Vector2d& x, double* mean,
                                double* variance) const {
  const int n = static_cast<int>(X_.size());
  Eigen::VectorXd ks(n);
  for (int i = 0; i < n; ++i) ks(i) = K((X_[i] - x).norm());
  *mean = mean_ + ks.dot(alpha_);  // line 3
  *variance =
      SparseKernel(0, h_.length_m, h_.sigma0) - impl_->Quad(ks);  // lines 4-5
}

void GaussianProcess2d::PredictMany(const std::vector<Eigen::Vector2d>& x,
                                    Eigen::VectorXd* mean,
                                    Eigen::VectorXd* variance) const {
  const int n = static_cast<int>(X_.size()), m = static_cast<int>(x.size());
  Eigen::MatrixXd Ks(n, m);
  const double cut2 = CutoffSquared();
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const double d2 = (X_[i] - x[j]).squaredNorm();
      Ks(i, j) = d2 >= cut2 ? 0.0 : K(std::sqrt(d2));
    }
  if (mean) *mean = (Ks.transpose() * alpha_).array() + mean_;
  const double k0 = SparseKernel(0, h_.length_m, h_.sigma0);
  variance->resize(m);
  if (impl_->solver == Solver::kDense) {
    const Eigen::MatrixXd V = impl_->dense.matrixL().solve(Ks);  // v = L \ k*
    for (int j = 0; j < m; ++j) (*variance)(j) = k0 - V.col(j).squaredNorm();
  } else {
    for (int j = 0; j < m; ++j) (*variance)(j) = k0 - impl_->Quad(Ks.col(j));
  }
}

double GaussianProcess2d::LogMarginalLikelihood(
    Eigen::Vector3d* gradient) const {
  const int n = static_cast<int>(X_.size());
  const double lml = -0.5 * impl_->y.dot(alpha_) - 0.5 * impl_->logdet -
                     0.5 * n * std::log(2 * M_PI);  // line 6
  if (gradient) {
    // 1/2 tr((alpha alpha^T - K^-1) dK), with K^-1 formed densely (learning
    // runs on small recent patches).
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    Eigen::MatrixXd Kinv(n, n);
    if (impl_->solver == Solver::kDense)
      Kinv = impl_->dense.solve(I);
    else
      Kinv = impl_->sparse.solve(I);
    const Eigen::MatrixXd A = alpha_ * alpha_.transpose() - Kinv;
    double gl = 0, gs = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double d = (X_[i] - X_[j]).norm();
        if (d >= h_.length_m) continue;
        gl += A(i, j) * SparseKernelDl(d, h_.length_m, h_.sigma0);
        gs += A(i, j) * SparseKernel(d, h_.length_m, 1.0);
      }
    *gradient = Eigen::Vector3d(0.5 * gl, 0.5 * gs,
                                0.5 * A.trace() * 2 * h_.noise_std_m);
  }
  return lml;
}

Status LearnGpHyperparameters(const std::vector<Eigen::Vector2d>& X,
                              const Eigen::VectorXd& z,
                              const Eigen::VectorXd& var,
                              const GpHyperparameters& initial,
                              const GpLearnOptions& o, GpLearnResult* result) {
  // theta = log(l, s0, noise); d LML / d log t = t * d LML / d t.
  auto clamp = [&](Eigen::Vector3d t) {
    t(0) = std::clamp(t(0), std::log(o.min_length_m), std::log(o.max_length_m));
    t(2) = std::max(t(2), std::log(o.min_noise_std_m));
    t(1) = std::clamp(t(1), -20.0, 20.0);
    return t;
  };
  auto hyper = [](const Eigen::Vector3d& t) {
    GpHyperparameters h;
    h.length_m = std::exp(t(0)), h.sigma0 = std::exp(t(1)),
    h.noise_std_m = std::exp(t(2));
    return h;
  };
  auto evaluate = [&](const Eigen::Vector3d& t, double* lml,
                      Eigen::Vector3d* grad) {
    GaussianProcess2d gp;
    const GpHyperparameters h = hyper(t);
    if (!gp.Fit(X, z, var, h, GaussianProcess2d::Solver::kDense).ok())
      return false;
    Eigen::Vector3d g;
    *lml = gp.LogMarginalLikelihood(grad ? &g : nullptr);
    if (grad)
      *grad =
          g.cwiseProduct(Eigen::Vector3d(h.length_m, h.sigma0, h.noise_std_m));
    return std::isfinite(*lml);
  };
  Eigen::Vector3d t = clamp(Eigen::Vector3d(
      std::log(initial.length_m), std::log(initial.sigma0),
      std::log(std::max(initial.noise_std_m, o.min_noise_std_m))));
  double f;
  Eigen::Vector3d g;
  if (!evaluate(t, &f, &g))
    return Status::InvalidInput(
        "GP learning: the initial hyperparameters do not fit");
  const double n = static_cast<double>(X.size());
  double step =
      0.5 / std::max(1e-12, g.norm());  // first step: 0.5 in log space
  int it = 0;
  for (; it < o.max_iterations; ++it) {
    // Backtracking (Armijo) along the projected gradient.
    bool improved = false;
    for (int k = 0; k < 20 && !improved; ++k, step *= 0.5) {
      const Eigen::Vector3d tn = clamp(t + step * g);
      double fn;
      Eigen::Vector3d gn;
      if ((tn - t).norm() < 1e-9) break;
      if (evaluate(tn, &fn, &gn) && fn > f + 1e-4 * g.dot(tn - t)) {
        const double gain = fn - f;
        t = tn, f = fn, g = gn;
        improved = true;
        step *= 4;  // try longer next time
        if (gain < o.tolerance * n) it = o.max_iterations;
      }
    }
    if (!improved) break;
  }
  result->h = hyper(t);
  result->log_marginal_likelihood = f;
  result->iterations = std::min(it, o.max_iterations);
  return Status::Ok();
}

}  // namespace auvslam
