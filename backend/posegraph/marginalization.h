// Marginalisation of the parameter blocks leaving a sliding window into a
// linear prior on the kept blocks they share factors with (their Markov
// blanket), as sliding-window estimators do (Sibley et al. 2010 §3, the
// sliding window filter; Leutenegger et al. 2015 §IV.B, OKVIS).
// Engine-internal (backend/posegraph); used by the `posegraph` backend's
// window mode.
//
// At the current values x0 the factors F of a ceres::Problem that touch a
// leaving block are linearised in the manifolds' tangent spaces (robust
// losses applied as Ceres applies them, Triggs' correction): r(x0 [+] dx)
// ~ r0 + J dx over [m (leaving); k (kept)], with H = J^T J, g = J^T r0. The
// leaving tangent coordinates are minimised out (the Schur complement):
//   H* = H_kk - H_km H_mm^+ H_mk,   g* = g_k - H_km H_mm^+ g_m,
// H_mm^+ the pseudo-inverse (eigenvalues below `eigenvalue_tolerance` x the
// largest dropped: a rank-deficient H_mm, e.g. a gauge freedom, is
// marginalised over its observed directions only). With the
// eigen-decomposition H* = V L V^T over the eigenvalues above the same
// tolerance, S = L^(1/2) V^T and e = L^(-1/2) V^T g*, the prior
//   r_prior(x) = S (x [-] x0) + e,      S^T S = H*,
// has 1/2 |r_prior|^2 = 1/2 dx^T H* dx + g*^T dx + const: the quadratic the
// factors F leave on the kept blocks once the leaving ones are minimised
// out. For linear factors this is exact (the window's optimum of the kept
// blocks is the batch optimum's); otherwise the prior keeps its
// linearisation point x0 (first-estimate Jacobians for the prior, Dong-Si &
// Mourikis 2011 §III), while the other factors are relinearised.
#ifndef AUVSLAM_BACKEND_POSEGRAPH_MARGINALIZATION_H_
#define AUVSLAM_BACKEND_POSEGRAPH_MARGINALIZATION_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <set>
#include <utility>
#include <vector>

#include "datasets/status.h"

namespace auvslam {

struct MarginalizationOptions {
  // Relative eigenvalue threshold (of the largest eigenvalue of H_mm, and
  // of H*) below which a direction counts as unobserved.
  double eigenvalue_tolerance = 1e-10;
};

struct MarginalizationSummary {
  int leaving_size = 0;   // tangent coordinates marginalised out
  int kept_size = 0;      // tangent coordinates of the prior's blocks
  int rank = 0;           // rank of H* (rows of S)
  int leaving_rank = 0;   // rank of H_mm
  int factors = 0;        // factors F linearised (and consumed)
};

// The linear prior r = S (x [-] x0) + e over the kept blocks. Its blocks
// are the caller's memory and the manifolds the problem had on them: both
// must outlive the prior and every cost made from it. An empty prior (no
// kept blocks) has no cost.
class MarginalizationPrior {
 public:
  bool empty() const { return blocks_.empty() || s_.rows() == 0; }
  const std::vector<double*>& blocks() const { return blocks_; }
  // A new cost over blocks() (the caller, e.g. a FactorGraph, owns it).
  ceres::CostFunction* NewCost() const;
  const Eigen::MatrixXd& S() const { return s_; }
  const Eigen::VectorXd& e() const { return e_; }

 private:
  friend Status Marginalize(ceres::Problem*, const std::vector<double*>&,
                            const MarginalizationOptions&,
                            MarginalizationPrior*,
                            std::vector<ceres::ResidualBlockId>*,
                            MarginalizationSummary*);
  friend class MarginalizationPriorCost;
  std::vector<double*> blocks_;
  std::vector<const ceres::Manifold*> manifolds_;  // nullptr: Euclidean
  std::vector<Eigen::VectorXd> x0_;                // ambient, per block
  std::vector<int> tangent_offset_;                // column of block i in S
  Eigen::MatrixXd s_;                              // rank x kept tangent
  Eigen::VectorXd e_;
};

// Linearises the factors of `problem` that touch a block of `leaving`
// (non-constant blocks of the problem) at the current values and
// marginalises the leaving blocks out into *prior, over the non-constant,
// non-leaving blocks those factors touch (in the order first met). An
// earlier prior in the problem that touches a leaving block is one of these
// factors, so the information it carries passes on. *consumed (may be
// null) gets the residual blocks linearised: the caller must not add them
// again. Fails (prior unchanged) when a factor cannot be evaluated.
Status Marginalize(ceres::Problem* problem, const std::vector<double*>& leaving,
                   const MarginalizationOptions& options,
                   MarginalizationPrior* prior,
                   std::vector<ceres::ResidualBlockId>* consumed,
                   MarginalizationSummary* summary);

// After Marginalize: the entries of `open` whose residual block (`ids`
// maps each added block to its entry) was consumed into the prior are
// removed, in order; the others stay open for the next window.
template <class Index>
void RemoveConsumed(
    const std::vector<ceres::ResidualBlockId>& consumed,
    const std::vector<std::pair<ceres::ResidualBlockId, Index>>& ids,
    std::vector<Index>* open) {
  const std::set<ceres::ResidualBlockId> gone(consumed.begin(), consumed.end());
  std::set<Index> closed;
  for (const auto& [id, k] : ids)
    if (gone.count(id)) closed.insert(k);
  std::vector<Index> keep;
  for (Index k : *open)
    if (!closed.count(k)) keep.push_back(k);
  *open = std::move(keep);
}

// A factor between a block held at its estimate (index `held` of `blocks`,
// Euclidean, with covariance `held_cov`) and the others: the inner cost's
// residual r whitened by its covariance under that block's uncertainty,
// r' = L^-1 r with L L^T = I + J_h C_h J_h^T (J_h = dr/dx_held at the
// current values). For a loop closure that reaches a node already
// marginalised: the node's marginal from the time it left the window
// stands in for its correlations with the window, which are dropped.
// Returns the whitening L^-1 (num_residuals square), or an empty matrix
// when the inner cost fails to evaluate.
Eigen::MatrixXd HeldBlockWhitening(const ceres::CostFunction& cost,
                                   const std::vector<double*>& blocks,
                                   int held, const Eigen::MatrixXd& held_cov);
// inner's residual and Jacobians premultiplied by w (owns inner).
ceres::CostFunction* NewWhitenedCost(ceres::CostFunction* inner,
                                     const Eigen::MatrixXd& w);

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_POSEGRAPH_MARGINALIZATION_H_
