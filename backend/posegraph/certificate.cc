// The global-optimality certificate of SE-Sync (pose_graph_solver.h):
// the data matrix M of the SE-Sync objective, the multipliers Lambda of a
// given estimate, and the regularised Cholesky test of S = M - Lambda.
#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "backend/posegraph/initialization.h"
#include "backend/posegraph/pose_graph_solver.h"

namespace auvslam {
namespace {

using CertSparse = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using CertTriplet = Eigen::Triplet<double, int>;

// Column indices of X = [t_0 .. t_{n-1} | R_0 .. R_{n-1}] (d x (n + d n)).
struct CertLayout {
  int n = 0, d = 2;
  int t(int i) const { return i; }
  int r(int i, int c) const { return n + d * i + c; }
  int size() const { return n + d * n; }
};

// M = sum_e kappa A A^T + tau b b^T with A = E_j - E_i R~ (the rotation
// residual R_j - R_i R~ = X A) and b = e_tj - e_ti - E_i t~ (the
// translation residual t_j - t_i - R_i t~ = X b), Rosen et al. 2019 eq. 13.
void CertDataMatrixTriplets(const PoseGraph& g, const CertLayout& L,
                        std::vector<CertTriplet>* out) {
  const int d = L.d;
  for (const PoseGraphEdge& e : g.edges) {
    double kappa, tau;
    EdgeWeights(e, d, &kappa, &tau);
    const Eigen::MatrixXd Rm = RotationOf(e.measurement, d);
    const Eigen::VectorXd tm = TranslationOf(e.measurement, d);
    const int i = e.i, j = e.j;
    for (int a = 0; a < d; ++a) {
      out->emplace_back(L.r(i, a), L.r(i, a), kappa);
      out->emplace_back(L.r(j, a), L.r(j, a), kappa);
      for (int b = 0; b < d; ++b) {
        // (R_i, R_j) block -kappa R~, (R_j, R_i) block -kappa R~^T.
        out->emplace_back(L.r(i, a), L.r(j, b), -kappa * Rm(a, b));
        out->emplace_back(L.r(j, b), L.r(i, a), -kappa * Rm(a, b));
        // (R_i, R_i) block tau t~ t~^T.
        out->emplace_back(L.r(i, a), L.r(i, b), tau * tm(a) * tm(b));
      }
      // (t_i, R_i) tau t~^T, (t_j, R_i) -tau t~^T and their transposes.
      out->emplace_back(L.t(i), L.r(i, a), tau * tm(a));
      out->emplace_back(L.r(i, a), L.t(i), tau * tm(a));
      out->emplace_back(L.t(j), L.r(i, a), -tau * tm(a));
      out->emplace_back(L.r(i, a), L.t(j), -tau * tm(a));
    }
    out->emplace_back(L.t(i), L.t(i), tau);
    out->emplace_back(L.t(j), L.t(j), tau);
    out->emplace_back(L.t(i), L.t(j), -tau);
    out->emplace_back(L.t(j), L.t(i), -tau);
  }
}

// f(X) = tr(X M X^T) and the multipliers Lambda_i = sym(R_i^T (X M)_{R_i})
// (Rosen et al. 2019 eq. 15), with tr(Lambda).
void CertMultipliers(const PoseGraph& g, const CertLayout& L,
                     const CertSparse& M, std::vector<Eigen::MatrixXd>* lambda,
                     double* f, double* trace) {
  const int N = L.size(), d = L.d, n = L.n;
  // X^T (N x d) and Y = M X^T: (X M)_{:, k} = Y.row(k)^T.
  Eigen::MatrixXd Xt(N, d);
  for (int i = 0; i < n; ++i) {
    Xt.row(L.t(i)) = TranslationOf(g.poses[i], d).transpose();
    Xt.block(L.r(i, 0), 0, d, d) = RotationOf(g.poses[i], d).transpose();
  }
  const Eigen::MatrixXd Y = M * Xt;
  *f = (Xt.array() * Y.array()).sum();
  lambda->resize(n);
  *trace = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::MatrixXd A = RotationOf(g.poses[i], d).transpose() *
                              Y.block(L.r(i, 0), 0, d, d).transpose();
    (*lambda)[i] = 0.5 * (A + A.transpose());
    *trace += (*lambda)[i].trace();
  }
}

// S + eta I_R (S = M - blkdiag(0, Lambda) without translation 0, the gauge:
// the objective does not change when every t moves alike, so its Schur
// complement onto the rotations is the same), factorised for any eta.
class RegularisedCertificate {
 public:
  RegularisedCertificate(const std::vector<CertTriplet>& m,
                         const std::vector<Eigen::MatrixXd>& lambda,
                         const CertLayout& L)
      : S_(L.size() - 1, L.size() - 1) {
    std::vector<CertTriplet> s;
    s.reserve(m.size() + lambda.size() * L.d * L.d);
    for (const CertTriplet& t : m)
      if (t.row() != 0 && t.col() != 0)
        s.emplace_back(t.row() - 1, t.col() - 1, t.value());
    for (int i = 0; i < L.n; ++i)
      for (int a = 0; a < L.d; ++a)
        for (int b = 0; b < L.d; ++b)
          s.emplace_back(L.r(i, a) - 1, L.r(i, b) - 1, -lambda[i](a, b));
    S_.setFromTriplets(s.begin(), s.end());
    S_.makeCompressed();
    // The rotation diagonal (all present: kappa I), where eta goes.
    for (int k = L.n - 1; k < L.size() - 1; ++k) {
      diag_.push_back(&S_.coeffRef(k, k));
      base_.push_back(*diag_.back());
      scale_ = std::max(scale_, std::abs(base_.back()));
    }
    chol_.cholmod().print = 0;  // a failed factorisation is the answer
    chol_.analyzePattern(S_);
  }
  bool PositiveDefinite(double eta) {
    for (size_t k = 0; k < diag_.size(); ++k) *diag_[k] = base_[k] + eta;
    chol_.factorize(S_);
    ++factorizations_;
    return chol_.info() == Eigen::Success;
  }
  double scale() const { return scale_; }
  int factorizations() const { return factorizations_; }

 private:
  CertSparse S_;
  std::vector<double*> diag_;
  std::vector<double> base_;
  double scale_ = 0;
  int factorizations_ = 0;
  Eigen::CholmodSupernodalLLT<CertSparse, Eigen::Lower> chol_;
};

// The smallest eta that passes: down to 1e-6 eta when eta passes (the
// tightest bound), else up by 10x to 1e3 x the largest diagonal entry and
// then bisected in log10; infinity when none passes.
double SmallestPassingEta(RegularisedCertificate* S, double eta, bool pass,
                          int bisections) {
  if (bisections == 0)
    return pass ? eta : std::numeric_limits<double>::infinity();
  double lo, hi;
  int steps = bisections;
  if (pass) {
    lo = 1e-6 * eta, hi = eta, steps = bisections / 2;
    if (S->PositiveDefinite(lo)) return lo;
  } else {
    lo = hi = eta;
    bool found = false;
    while (!found && hi < 1e3 * std::max(S->scale(), 1.0)) {
      lo = hi;
      hi *= 10;
      found = S->PositiveDefinite(hi);
    }
    if (!found) return std::numeric_limits<double>::infinity();
  }
  for (int k = 0; k < steps; ++k) {
    const double mid = std::sqrt(lo * hi);
    (S->PositiveDefinite(mid) ? hi : lo) = mid;
  }
  return hi;
}

}  // namespace

Status CertifyGlobalOptimum(const PoseGraph& g,
                            const OptimalityCertificateOptions& o,
                            OptimalityCertificate* c) {
  *c = OptimalityCertificate();
  if (!g.priors.empty())
    return Status::InvalidInput(
        "the certificate is of the SE-Sync objective, which has no priors; "
        "the graph has " +
        std::to_string(g.priors.size()));
  if (g.num_poses() < 2 || g.edges.empty())
    return Status::InvalidInput("the certificate needs two poses and an edge");
  if (!(o.eta > 0) || o.bisections < 0)
    return Status::InvalidInput("eta must be > 0 and bisections >= 0");
  const auto t0 = std::chrono::steady_clock::now();
  CertLayout L;
  L.n = g.num_poses();
  L.d = g.dimension;
  const int d = L.d, n = L.n;
  std::vector<CertTriplet> trip;
  trip.reserve(g.edges.size() * (6 * d * d + 8 * d + 4));
  CertDataMatrixTriplets(g, L, &trip);
  CertSparse M(L.size(), L.size());
  M.setFromTriplets(trip.begin(), trip.end());
  std::vector<Eigen::MatrixXd> lambda;
  double f, trace;
  CertMultipliers(g, L, M, &lambda, &f, &trace);
  c->objective = f;
  c->stationarity_gap = f - trace;
  RegularisedCertificate S(trip, lambda, L);
  const bool pass = S.PositiveDefinite(o.eta);
  c->certified = pass && c->stationarity_gap <= o.eta * d * n;
  c->eta_used = SmallestPassingEta(&S, o.eta, pass, o.bisections);
  c->factorizations = S.factorizations();
  c->suboptimality_bound =
      std::isfinite(c->eta_used)
          ? std::max(0.0, c->stationarity_gap) + c->eta_used * d * n
          : std::numeric_limits<double>::infinity();
  c->seconds = std::chrono::duration<double>(
                   std::chrono::steady_clock::now() - t0)
                   .count();
  return Status::Ok();
}

}  // namespace auvslam
