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
  const int N = L.size(), d = L.d, n = L.n;
  std::vector<CertTriplet> trip;
  trip.reserve(g.edges.size() * (6 * d * d + 8 * d + 4));
  CertDataMatrixTriplets(g, L, &trip);
  CertSparse M(N, N);
  M.setFromTriplets(trip.begin(), trip.end());

  // X^T (N x d) and Y = M X^T: (X M)_{:, k} = Y.row(k)^T.
  Eigen::MatrixXd Xt(N, d);
  for (int i = 0; i < n; ++i) {
    Xt.row(L.t(i)) = TranslationOf(g.poses[i], d).transpose();
    Xt.block(L.r(i, 0), 0, d, d) = RotationOf(g.poses[i], d).transpose();
  }
  const Eigen::MatrixXd Y = M * Xt;
  const double f = (Xt.array() * Y.array()).sum();  // tr(X M X^T)
  // Lambda_i = sym(R_i^T (X M)_{R_i}), Rosen et al. 2019 eq. 15.
  std::vector<Eigen::MatrixXd> lambda(n);
  double trace = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::MatrixXd Ri = RotationOf(g.poses[i], d);
    const Eigen::MatrixXd XMi = Y.block(L.r(i, 0), 0, d, d).transpose();
    const Eigen::MatrixXd A = Ri.transpose() * XMi;
    lambda[i] = 0.5 * (A + A.transpose());
    trace += lambda[i].trace();
  }
  c->objective = f;
  c->stationarity_gap = f - trace;

  // S = M - blkdiag(0, Lambda) without translation 0 (the gauge: the
  // objective does not change when every t moves alike, so its Schur
  // complement onto the rotations is the same), index k -> k - 1.
  std::vector<CertTriplet> s;
  s.reserve(trip.size() + static_cast<size_t>(n) * d * d);
  for (const CertTriplet& t : trip)
    if (t.row() != 0 && t.col() != 0)
      s.emplace_back(t.row() - 1, t.col() - 1, t.value());
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < d; ++a)
      for (int b = 0; b < d; ++b)
        s.emplace_back(L.r(i, a) - 1, L.r(i, b) - 1, -lambda[i](a, b));
  CertSparse S(N - 1, N - 1);
  S.setFromTriplets(s.begin(), s.end());
  S.makeCompressed();
  // The rotation diagonal's entries (all present: kappa I), where eta goes.
  std::vector<double*> diag;
  std::vector<double> base;
  for (int k = n - 1; k < N - 1; ++k) {
    double* v = &S.coeffRef(k, k);
    diag.push_back(v);
    base.push_back(*v);
  }
  Eigen::CholmodSupernodalLLT<CertSparse, Eigen::Lower> chol;
  chol.cholmod().print = 0;  // a failed factorisation is the answer, not news
  chol.analyzePattern(S);
  auto positive_definite = [&](double eta) {
    for (size_t k = 0; k < diag.size(); ++k) *diag[k] = base[k] + eta;
    chol.factorize(S);
    ++c->factorizations;
    return chol.info() == Eigen::Success;
  };
  double eta = o.eta;
  bool pass = positive_definite(eta);
  c->certified = pass && c->stationarity_gap <= o.eta * d * n;
  if (pass && o.bisections > 0) {
    // The tightest bound: the smallest eta down to 1e-6 eta that passes.
    double lo = 1e-6 * eta, hi = eta;
    if (positive_definite(lo)) {
      hi = lo;
    } else {
      for (int k = 0; k < o.bisections / 2; ++k) {
        const double mid = std::sqrt(lo * hi);
        (positive_definite(mid) ? hi : lo) = mid;
      }
    }
    eta = hi;
  } else if (!pass && o.bisections > 0) {
    // Bracket: raise eta by 10x until it passes (up to the largest diagonal
    // entry of S times 1e3), then bisect log10(eta).
    double scale = 0;
    for (double b : base) scale = std::max(scale, std::abs(b));
    double lo = eta, hi = eta;
    bool found = false;
    while (hi < 1e3 * std::max(scale, 1.0)) {
      lo = hi;
      hi *= 10;
      if (positive_definite(hi)) {
        found = true;
        break;
      }
    }
    if (found) {
      for (int k = 0; k < o.bisections; ++k) {
        const double mid = std::sqrt(lo * hi);
        (positive_definite(mid) ? hi : lo) = mid;
      }
      eta = hi;
      pass = true;
    }
  }
  c->eta_used = pass ? eta : std::numeric_limits<double>::infinity();
  c->suboptimality_bound =
      pass ? std::max(0.0, c->stationarity_gap) + c->eta_used * d * n
           : std::numeric_limits<double>::infinity();
  c->seconds = std::chrono::duration<double>(
                   std::chrono::steady_clock::now() - t0)
                   .count();
  return Status::Ok();
}

}  // namespace auvslam
