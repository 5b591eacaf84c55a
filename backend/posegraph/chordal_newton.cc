#include "backend/posegraph/chordal_newton.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "backend/posegraph/initialization.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

using NewtonSparse = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// The solver for SO(D) x R^D poses: kR rotation and D translation tangent
// coordinates per free pose, [v, w], pose p >= 1 at (p - 1) kP.
template <int D>
class ChordalNewton {
 public:
  static constexpr int kR = D == 3 ? 3 : 1, kP = D + kR, kE = 2 * kP;
  using Mat = Eigen::Matrix<double, D, D>;
  using Vec = Eigen::Matrix<double, D, 1>;

  explicit ChordalNewton(const PoseGraph& g) : n_(g.num_poses()) {
    for (int k = 0; k < kR; ++k) gen_[k] = Generator(k);
    R_.resize(n_);
    t_.resize(n_);
    for (int p = 0; p < n_; ++p) {
      R_[p] = RotationOf(g.poses[p], D);
      t_[p] = TranslationOf(g.poses[p], D);
    }
    edges_.reserve(g.edges.size());
    for (const PoseGraphEdge& e : g.edges) {
      Edge x;
      x.i = e.i;
      x.j = e.j;
      x.Rm = RotationOf(e.measurement, D);
      x.tm = TranslationOf(e.measurement, D);
      EdgeWeights(e, D, &x.kappa, &x.tau);
      edges_.push_back(x);
    }
    BuildPattern();
  }

  void Solve(const ChordalNewtonOptions& o, ChordalNewtonSummary* s) {
    const int N = size();
    s->initial_cost = s->final_cost = Cost(R_, t_);
    s->termination = "CONVERGENCE";
    if (N == 0) {
      s->message = "no free pose";
      return;
    }
    Eigen::CholmodDecomposition<NewtonSparse, Eigen::Lower> chol;
    // Supernodal (BLAS on dense blocks), CHOLMOD's default ordering (AMD;
    // NESDIS and METIS give 3-5 % less fill on torus3D, within the noise of
    // the wall time).
    chol.setMode(Eigen::CholmodSupernodalLLt);
    chol.cholmod().print = 0;  // a failed factorisation raises the damping
    chol.analyzePattern(H_);
    Eigen::VectorXd g(N), step(N);
    std::vector<double> base, gn_diag;
    double f = s->initial_cost;
    Assemble(&g, &gn_diag);
    base.assign(H_.valuePtr(), H_.valuePtr() + H_.nonZeros());
    // Levenberg-Marquardt damping lambda D, D the Gauss-Newton diagonal,
    // with Nielsen's update (Madsen et al. 2004 §3.2) but down
    // to lambda / 10 per accepted step rather than / 3: from the chordal
    // start the undamped Newton step is nearly always right (torus3D: 5
    // iterations, 8 with / 3 and lambda_0 = 1e-4).
    double lambda = 1e-6, nu = 2;
    std::vector<Mat> R_new(n_);
    std::vector<Vec> t_new(n_);
    s->termination = "NO_CONVERGENCE";
    s->message = "maximum iterations reached";
    for (int it = 0; it < o.max_iterations; ++it) {
      if (g.lpNorm<Eigen::Infinity>() <= o.gradient_tolerance) {
        s->termination = "CONVERGENCE";
        s->message = "gradient below gradient_tolerance";
        break;
      }
      ++s->iterations;
      std::copy(base.begin(), base.end(), H_.valuePtr());
      for (int k = 0; k < N; ++k)
        H_.valuePtr()[diag_[k]] += lambda * gn_diag[k];
      chol.factorize(H_);
      ++s->factorizations;
      if (chol.info() != Eigen::Success) {
        lambda *= nu;
        nu *= 2;
        continue;
      }
      step = chol.solve(-g);
      std::copy(base.begin(), base.end(), H_.valuePtr());
      const double predicted =
          -g.dot(step) - 0.5 * step.dot(H_.selfadjointView<Eigen::Lower>() *
                                        step);
      if (step.norm() <=
          o.parameter_tolerance * (Norm() + o.parameter_tolerance)) {
        s->termination = "CONVERGENCE";
        s->message = "step below parameter_tolerance";
        break;
      }
      Retract(step, &R_new, &t_new);
      const double f_new = Cost(R_new, t_new);
      if (predicted > 0 && f_new < f) {
        const double rho = (f - f_new) / predicted, decrease = f - f_new;
        R_.swap(R_new);
        t_.swap(t_new);
        f = f_new;
        Assemble(&g, &gn_diag);
        base.assign(H_.valuePtr(), H_.valuePtr() + H_.nonZeros());
        lambda *= std::max(0.1, 1 - std::pow(2 * rho - 1, 3));
        nu = 2;
        if (decrease <= o.function_tolerance * f) {
          s->termination = "CONVERGENCE";
          s->message = "cost change below function_tolerance";
          break;
        }
      } else {
        if (predicted > 0 && predicted <= o.function_tolerance * f) {
          // The model has nothing left to gain that rounding would show.
          s->termination = "CONVERGENCE";
          s->message = "predicted cost change below function_tolerance";
          break;
        }
        lambda *= nu;
        nu *= 2;
      }
    }
    s->final_cost = f;
  }

  void Store(PoseGraph* g) const {
    for (int p = 0; p < n_; ++p)
      g->poses[p] = FromMatrices(Eigen::MatrixXd(R_[p]),
                                 Eigen::VectorXd(t_[p]), D);
  }

 private:
  struct Edge {
    int i = 0, j = 0;
    Mat Rm;
    Vec tm;
    double kappa = 0, tau = 0;
    // Index in H's values of local entry (a, b) of the edge's [v_i, w_i,
    // v_j, w_j] block, lower triangle only; -1 elsewhere.
    std::array<int, kE * kE> pos{};
  };

  int size() const { return (n_ - 1) * kP; }
  // Tangent coordinate of pose p's local coordinate c, -1 for pose 0.
  int Var(int p, int c) const { return p == 0 ? -1 : (p - 1) * kP + c; }

  static Mat Generator(int k) {
    Mat G = Mat::Zero();
    if constexpr (D == 2) {
      G(0, 1) = -1;
      G(1, 0) = 1;
    } else {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e(k) = 1;
      G = Hat(e);
    }
    return G;
  }

  int Find(int row, int col) const {
    const int* begin = H_.innerIndexPtr() + H_.outerIndexPtr()[col];
    const int* end = H_.innerIndexPtr() + H_.outerIndexPtr()[col + 1];
    return static_cast<int>(std::lower_bound(begin, end, row) -
                            H_.innerIndexPtr());
  }

  void BuildPattern() {
    const int N = size();
    std::vector<Eigen::Triplet<double, int>> trip;
    for (int p = 1; p < n_; ++p)
      for (int a = 0; a < kP; ++a)
        for (int b = 0; b <= a; ++b)
          trip.emplace_back(Var(p, a), Var(p, b), 0.0);
    auto local = [&](const Edge& e, int a) {
      return a < kP ? Var(e.i, a) : Var(e.j, a - kP);
    };
    for (const Edge& e : edges_)
      for (int a = 0; a < kE; ++a)
        for (int b = 0; b < kE; ++b) {
          const int r = local(e, a), c = local(e, b);
          if (r >= 0 && c >= 0 && r >= c) trip.emplace_back(r, c, 0.0);
        }
    H_.resize(N, N);
    H_.setFromTriplets(trip.begin(), trip.end());
    H_.makeCompressed();
    for (Edge& e : edges_)
      for (int a = 0; a < kE; ++a)
        for (int b = 0; b < kE; ++b) {
          const int r = local(e, a), c = local(e, b);
          e.pos[a * kE + b] = r >= 0 && c >= 0 && r >= c ? Find(r, c) : -1;
        }
    diag_.resize(N);
    for (int k = 0; k < N; ++k) diag_[k] = Find(k, k);
    rot_pos_.resize(n_);
    for (int p = 1; p < n_; ++p)
      for (int a = 0; a < kR; ++a)
        for (int b = 0; b <= a; ++b)
          rot_pos_[p][a * kR + b] = Find(Var(p, D + a), Var(p, D + b));
  }

  double Cost(const std::vector<Mat>& R, const std::vector<Vec>& t) const {
    double f = 0;
    for (const Edge& e : edges_) {
      f += e.kappa * (R[e.j] - R[e.i] * e.Rm).squaredNorm() +
           e.tau * (t[e.j] - t[e.i] - R[e.i] * e.tm).squaredNorm();
    }
    return f;
  }

  double Norm() const {
    double s = 0;
    for (int p = 1; p < n_; ++p) s += R_[p].squaredNorm() + t_[p].squaredNorm();
    return std::sqrt(s);
  }

  // The gradient g and the Hessian H (lower triangle, in H_'s values) of
  // the pullback at the current poses, and the Gauss-Newton diagonal.
  void Assemble(Eigen::VectorXd* g, std::vector<double>* gn_diag) {
    std::fill(H_.valuePtr(), H_.valuePtr() + H_.nonZeros(), 0.0);
    g->setZero();
    std::vector<Mat> grad_R(n_, Mat::Zero());  // Euclidean gradient in R_p
    double* h = H_.valuePtr();
    // Tangent Jacobian of the whitened residuals [vec(R_j - R_i Rm) (row
    // major); t_j - t_i - R_i tm] in [v_i, w_i, v_j, w_j].
    Eigen::Matrix<double, D * D + D, kE> J;
    for (const Edge& e : edges_) {
      const Mat& Ri = R_[e.i];
      const Mat& Rj = R_[e.j];
      const Mat Er = Rj - Ri * e.Rm;
      const Vec et = t_[e.j] - t_[e.i] - Ri * e.tm;
      grad_R[e.j] += 2 * e.kappa * Er;
      grad_R[e.i] -= 2 * e.kappa * Er * e.Rm.transpose() +
                     2 * e.tau * et * e.tm.transpose();
      for (int a = 0; a < D; ++a) {
        const int vi = Var(e.i, a), vj = Var(e.j, a);
        if (vi >= 0) (*g)(vi) -= 2 * e.tau * et(a);
        if (vj >= 0) (*g)(vj) += 2 * e.tau * et(a);
      }
      const double wk = std::sqrt(e.kappa), wt = std::sqrt(e.tau);
      J.setZero();
      for (int k = 0; k < kR; ++k) {
        const Mat Ai = -wk * Ri * gen_[k] * e.Rm, Aj = wk * Rj * gen_[k];
        for (int a = 0; a < D; ++a)
          for (int b = 0; b < D; ++b) {
            J(a * D + b, D + k) = Ai(a, b);
            J(a * D + b, kP + D + k) = Aj(a, b);
          }
        J.template block<D, 1>(D * D, D + k) = -wt * Ri * gen_[k] * e.tm;
      }
      J.template block<D, D>(D * D, 0) = -wt * Mat::Identity();
      J.template block<D, D>(D * D, kP) = wt * Mat::Identity();
      const Eigen::Matrix<double, kE, kE> JtJ = 2 * J.transpose() * J;
      for (int a = 0; a < kE; ++a)  // all (a, b): an edge may have i > j
        for (int b = 0; b < kE; ++b) {
          const int q = e.pos[a * kE + b];
          if (q >= 0) h[q] += JtJ(a, b);
        }
    }
    gn_diag->resize(size());
    for (int k = 0; k < size(); ++k)
      (*gn_diag)[k] = std::max(h[diag_[k]], 1e-12);
    // Rotation gradient <M, G_k> and the second-order term of Exp.
    for (int p = 1; p < n_; ++p) {
      const Mat M = R_[p].transpose() * grad_R[p];
      for (int k = 0; k < kR; ++k)
        (*g)(Var(p, D + k)) = (M.array() * gen_[k].array()).sum();
      Eigen::Matrix<double, kR, kR> C;
      if constexpr (D == 2) {
        C(0, 0) = -M.trace();
      } else {
        C = 0.5 * (M + M.transpose()) - M.trace() * Mat::Identity();
      }
      for (int a = 0; a < kR; ++a)
        for (int b = 0; b <= a; ++b) h[rot_pos_[p][a * kR + b]] += C(a, b);
    }
  }

  void Retract(const Eigen::VectorXd& step, std::vector<Mat>* R,
               std::vector<Vec>* t) const {
    (*R)[0] = R_[0];
    (*t)[0] = t_[0];
    for (int p = 1; p < n_; ++p) {
      const int o = Var(p, 0);
      (*t)[p] = t_[p] + step.template segment<D>(o);
      if constexpr (D == 2) {
        const double c = std::cos(step(o + D)), s = std::sin(step(o + D));
        Mat E;
        E << c, -s, s, c;
        (*R)[p] = R_[p] * E;
      } else {
        (*R)[p] = R_[p] * ExpSO3(step.template segment<3>(o + D));
      }
    }
  }

  int n_;
  std::array<Mat, kR> gen_;
  std::vector<Mat> R_;
  std::vector<Vec> t_;
  std::vector<Edge> edges_;
  NewtonSparse H_;
  std::vector<int> diag_;
  std::vector<std::array<int, kR * kR>> rot_pos_;
};

template <int D>
void Run(const ChordalNewtonOptions& o, PoseGraph* g, ChordalNewtonSummary* s) {
  ChordalNewton<D> solver(*g);
  solver.Solve(o, s);
  solver.Store(g);
}

}  // namespace

void SolveChordalNewton(const ChordalNewtonOptions& options, PoseGraph* graph,
                        ChordalNewtonSummary* summary) {
  *summary = ChordalNewtonSummary();
  if (graph->dimension == 2)
    Run<2>(options, graph, summary);
  else
    Run<3>(options, graph, summary);
}

}  // namespace auvslam
