// A dedicated solver of the chordal (SE-Sync) objective of a pose graph
// (engine-internal, see pose_graph_solver.h): Newton's method with the
// exact Hessian on SO(d)^n x R^(dn), Levenberg-Marquardt damped, one CHOLMOD
// factorisation per iteration of a fixed sparsity pattern (analysed once).
//
// Poses move as R_i <- R_i Exp(w_i), t_i <- t_i + v_i (pose 0 held). The
// objective f is quadratic in the matrix entries, so the pullback of f
// through that retraction has the Hessian 2 J^T J (Gauss-Newton, J the
// tangent Jacobian of the whitened residuals) plus, on each rotation, the
// term of Exp's second order, w^T C_i w = <grad_R_i f, R_i hat(w)^2>:
// C_i = sym(M_i) - tr(M_i) I in 3D, -tr(M_i) in 2D, M_i = R_i^T grad_R_i f
// (Absil et al. 2008 §6.2, Newton on the pullback). Gauss-Newton (Ceres'
// Levenberg-Marquardt) leaves C out, and C does not vanish at the optimum
// of a graph whose residuals do not (C_i = -Lambda_i - tr(...) with the
// certificate's multipliers), hence its linear convergence.
#ifndef AUVSLAM_BACKEND_POSEGRAPH_CHORDAL_NEWTON_H_
#define AUVSLAM_BACKEND_POSEGRAPH_CHORDAL_NEWTON_H_

#include <string>

#include "backend/posegraph/pose_graph_solver.h"

namespace auvslam {

struct ChordalNewtonOptions {
  int max_iterations = 200;
  // Stop when an accepted step lowers f by less than this fraction of f,
  // when the max-norm of the gradient is below gradient_tolerance, or when
  // the step is below parameter_tolerance x (|x| + parameter_tolerance).
  double function_tolerance = 1e-9;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
};

struct ChordalNewtonSummary {
  double initial_cost = 0, final_cost = 0;  // f, the SE-Sync objective
  int iterations = 0;                       // accepted and rejected steps
  int factorizations = 0;                   // including failed ones
  std::string termination = "FAILURE";      // as PoseGraphSolver::Summary
  std::string message;
};

// Minimises the SE-Sync objective of graph->edges over graph->poses (the
// start), pose 0 held; poses are updated in place. The graph's edges must
// have kappa, tau > 0 and the graph no priors (the caller checks).
void SolveChordalNewton(const ChordalNewtonOptions& options, PoseGraph* graph,
                        ChordalNewtonSummary* summary);

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_POSEGRAPH_CHORDAL_NEWTON_H_
