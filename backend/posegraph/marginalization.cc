#include "backend/posegraph/marginalization.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <set>
#include <unordered_map>

namespace auvslam {

// r = S (x [-] x0) + e over the prior's blocks; the Jacobian on block i is
// S_i MinusJacobian(x_i) (ambient columns; Ceres applies PlusJacobian, and
// MinusJacobian(x) PlusJacobian(x) = I). Exact for Euclidean and subset
// manifolds (Minus is linear there), first order on others.
class MarginalizationPriorCost : public ceres::CostFunction {
 public:
  explicit MarginalizationPriorCost(const MarginalizationPrior& p) : p_(p) {
    set_num_residuals(static_cast<int>(p_.s_.rows()));
    for (const Eigen::VectorXd& x0 : p_.x0_)
      mutable_parameter_block_sizes()->push_back(static_cast<int>(x0.size()));
  }
  bool Evaluate(double const* const* x, double* residuals,
                double** jacobians) const override {
    const int n = static_cast<int>(p_.s_.cols());
    Eigen::VectorXd dx(n);
    for (size_t i = 0; i < p_.blocks_.size(); ++i) {
      const int a = static_cast<int>(p_.x0_[i].size());
      const int off = p_.tangent_offset_[i];
      if (const ceres::Manifold* m = p_.manifolds_[i]) {
        if (!m->Minus(x[i], p_.x0_[i].data(), dx.data() + off)) return false;
      } else {
        dx.segment(off, a) = Eigen::Map<const Eigen::VectorXd>(x[i], a) -
                             p_.x0_[i];
      }
    }
    Eigen::Map<Eigen::VectorXd>(residuals, p_.s_.rows()) = p_.s_ * dx + p_.e_;
    if (!jacobians) return true;
    for (size_t i = 0; i < p_.blocks_.size(); ++i) {
      if (!jacobians[i]) continue;
      const int a = static_cast<int>(p_.x0_[i].size());
      const int off = p_.tangent_offset_[i];
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                               Eigen::RowMajor>>
          jac(jacobians[i], p_.s_.rows(), a);
      if (const ceres::Manifold* m = p_.manifolds_[i]) {
        const int t = m->TangentSize();
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>
            mj(t, a);
        if (!m->MinusJacobian(x[i], mj.data())) return false;
        jac = p_.s_.middleCols(off, t) * mj;
      } else {
        jac = p_.s_.middleCols(off, a);
      }
    }
    return true;
  }

 private:
  MarginalizationPrior p_;  // a copy: the cost outlives the caller's prior
};

ceres::CostFunction* MarginalizationPrior::NewCost() const {
  return new MarginalizationPriorCost(*this);
}

namespace {

// Pseudo-inverse of a symmetric positive semi-definite matrix, eigenvalues
// below tol x the largest dropped; *rank gets the rank kept.
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a, double tol,
                              int* rank) {
  *rank = 0;
  if (a.rows() == 0) return a;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(a);
  const Eigen::VectorXd& l = es.eigenvalues();
  const double cut = tol * std::max(l.maxCoeff(), 0.0);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(l.size());
  for (int i = 0; i < l.size(); ++i)
    if (l(i) > cut && l(i) > 0) {
      inv(i) = 1 / l(i);
      ++*rank;
    }
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

Status Marginalize(ceres::Problem* problem, const std::vector<double*>& leaving,
                   const MarginalizationOptions& options,
                   MarginalizationPrior* prior,
                   std::vector<ceres::ResidualBlockId>* consumed,
                   MarginalizationSummary* summary) {
  *summary = MarginalizationSummary();
  std::set<const double*> leave;
  std::vector<double*> order;  // leaving first, then kept as first met
  for (double* b : leaving)
    if (problem->HasParameterBlock(b) && !problem->IsParameterBlockConstant(b) &&
        leave.insert(b).second)
      order.push_back(b);
  const size_t num_leaving = order.size();
  // The factors F: every residual block touching a leaving block, in the
  // problem's order (one pass over the window's factors).
  std::vector<ceres::ResidualBlockId> all, factors;
  problem->GetResidualBlocks(&all);
  std::set<const double*> kept;
  std::vector<double*> kept_order;
  for (ceres::ResidualBlockId id : all) {
    std::vector<double*> blocks;
    problem->GetParameterBlocksForResidualBlock(id, &blocks);
    bool touches = false;
    for (double* b : blocks) touches |= leave.count(b) > 0;
    if (!touches) continue;
    factors.push_back(id);
    for (double* b : blocks)
      if (!leave.count(b) && !problem->IsParameterBlockConstant(b) &&
          kept.insert(b).second)
        kept_order.push_back(b);
  }
  order.insert(order.end(), kept_order.begin(), kept_order.end());
  if (consumed) consumed->clear();
  if (factors.empty() || num_leaving == 0) {
    *prior = MarginalizationPrior();
    return Status::Ok();
  }
  // J and r0 of F in the tangent spaces, columns in `order`.
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = order;
  eo.residual_blocks = factors;
  eo.apply_loss_function = true;
  std::vector<double> r0;
  ceres::CRSMatrix crs;
  double cost = 0;
  if (!problem->Evaluate(eo, &cost, &r0, nullptr, &crs))
    return Status::RunFailed("marginalisation: a factor failed to evaluate");
  std::vector<int> offset(order.size() + 1, 0);
  for (size_t i = 0; i < order.size(); ++i)
    offset[i + 1] = offset[i] + problem->ParameterBlockTangentSize(order[i]);
  const int n = offset.back(), nm = offset[num_leaving], nk = n - nm;
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, n);
  for (int row = 0; row < crs.num_rows; ++row)
    for (int p = crs.rows[row]; p < crs.rows[row + 1]; ++p)
      j(row, crs.cols[p]) = crs.values[p];
  const Eigen::VectorXd r = Eigen::Map<const Eigen::VectorXd>(
      r0.data(), static_cast<Eigen::Index>(r0.size()));
  const Eigen::MatrixXd h = j.transpose() * j;
  const Eigen::VectorXd g = j.transpose() * r;
  // The Schur complement onto the kept coordinates.
  int rank_m = 0;
  const Eigen::MatrixXd hmm_inv = PseudoInverse(
      h.topLeftCorner(nm, nm), options.eigenvalue_tolerance, &rank_m);
  const Eigen::MatrixXd hkm = h.bottomLeftCorner(nk, nm);
  Eigen::MatrixXd hs = h.bottomRightCorner(nk, nk) - hkm * hmm_inv * hkm.transpose();
  hs = 0.5 * (hs + hs.transpose());
  const Eigen::VectorXd gs = g.tail(nk) - hkm * hmm_inv * g.head(nm);
  // H* = V L V^T -> S = L^(1/2) V^T, e = L^(-1/2) V^T g*.
  MarginalizationPrior p;
  int rank = 0;
  if (nk > 0) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hs);
    const Eigen::VectorXd& l = es.eigenvalues();
    const double cut = options.eigenvalue_tolerance * std::max(l.maxCoeff(), 0.0);
    std::vector<int> keep;
    for (int i = 0; i < nk; ++i)
      if (l(i) > cut && l(i) > 0) keep.push_back(i);
    rank = static_cast<int>(keep.size());
    p.s_.resize(rank, nk);
    p.e_.resize(rank);
    for (int a = 0; a < rank; ++a) {
      const double lam = l(keep[a]);
      const Eigen::VectorXd v = es.eigenvectors().col(keep[a]);
      p.s_.row(a) = std::sqrt(lam) * v.transpose();
      p.e_(a) = v.dot(gs) / std::sqrt(lam);
    }
    for (size_t i = num_leaving; i < order.size(); ++i) {
      double* b = order[i];
      p.blocks_.push_back(b);
      p.manifolds_.push_back(problem->GetManifold(b));
      const int a = problem->ParameterBlockSize(b);
      p.x0_.push_back(Eigen::Map<const Eigen::VectorXd>(b, a));
      p.tangent_offset_.push_back(offset[i] - nm);
    }
  }
  *prior = std::move(p);
  if (consumed) *consumed = factors;
  summary->leaving_size = nm;
  summary->kept_size = nk;
  summary->rank = rank;
  summary->leaving_rank = rank_m;
  summary->factors = static_cast<int>(factors.size());
  return Status::Ok();
}

Eigen::MatrixXd HeldBlockWhitening(const ceres::CostFunction& cost,
                                   const std::vector<double*>& blocks,
                                   int held, const Eigen::MatrixXd& held_cov) {
  const int nr = cost.num_residuals();
  const int nh = cost.parameter_block_sizes()[held];
  std::vector<double> r(nr);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jh(
      nr, nh);
  std::vector<double*> jac(blocks.size(), nullptr);
  jac[held] = jh.data();
  if (!cost.Evaluate(blocks.data(), r.data(), jac.data()))
    return Eigen::MatrixXd();
  const Eigen::MatrixXd c =
      Eigen::MatrixXd::Identity(nr, nr) + jh * held_cov * jh.transpose();
  const Eigen::LLT<Eigen::MatrixXd> llt(c);
  if (llt.info() != Eigen::Success) return Eigen::MatrixXd();
  return llt.matrixL().solve(Eigen::MatrixXd::Identity(nr, nr));
}

namespace {

class WhitenedCost : public ceres::CostFunction {
 public:
  WhitenedCost(ceres::CostFunction* inner, const Eigen::MatrixXd& w)
      : inner_(inner), w_(w) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
  }
  bool Evaluate(double const* const* x, double* residuals,
                double** jacobians) const override {
    const int nr = num_residuals();
    if (!inner_->Evaluate(x, residuals, jacobians)) return false;
    Eigen::Map<Eigen::VectorXd> r(residuals, nr);
    r = (w_ * r).eval();
    if (!jacobians) return true;
    for (size_t i = 0; i < parameter_block_sizes().size(); ++i) {
      if (!jacobians[i]) continue;
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                               Eigen::RowMajor>>
          j(jacobians[i], nr, parameter_block_sizes()[i]);
      j = (w_ * j).eval();
    }
    return true;
  }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  Eigen::MatrixXd w_;
};

}  // namespace

ceres::CostFunction* NewWhitenedCost(ceres::CostFunction* inner,
                                     const Eigen::MatrixXd& w) {
  return new WhitenedCost(inner, w);
}

}  // namespace auvslam
