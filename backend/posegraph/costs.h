// Ceres pieces of the pose-graph smoother, all in one translation unit
// (costs.cc) to keep Ceres compile time down:
//  - SO(d) as a manifold over the d x d rotation matrix (row-major), Plus(R,
//    delta) = R Exp(delta);
//  - the chordal (SE-Sync) residuals sqrt(kappa) vec(R_j - R_i R~_ij) and
//    sqrt(tau) (t_j - t_i - R_i t~_ij), linear in the matrix entries, with
//    analytic Jacobians;
//  - the geodesic 2D residual U e with g2o's error e = [R~^T (R_i^T (t_j -
//    t_i) - t~); wrap(th_j - th_i - th~)] and Omega = U^T U (U upper
//    Cholesky factor), analytic Jacobians;
//  - the geodesic 3D residual U e, e = [t(E); vec(q(E)) with w >= 0],
//    E = Z^-1 X_i^-1 X_j as in g2o's EDGE_SE3:QUAT (automatic derivatives);
//  - the DCS kernel (Agarwal et al. 2013) as a Ceres loss, and the one
//    factory of robust kernels;
//  - the navigation-error factors (odometry and heading readings through
//    the shared error block, its prior, Gauss-Markov factors; automatic
//    derivatives for the first two);
//  - FactorGraph, the factor list PoseGraphSolver solves.
// Engine-internal: outside backend/posegraph, use pose_graph_solver.h.
#ifndef AUVSLAM_BACKEND_POSEGRAPH_COSTS_H_
#define AUVSLAM_BACKEND_POSEGRAPH_COSTS_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "datasets/se3.h"

namespace auvslam {

// SO(d), d = 2 or 3, over a row-major d x d matrix.
class RotationMatrixManifold : public ceres::Manifold {
 public:
  explicit RotationMatrixManifold(int d) : d_(d) {}
  int AmbientSize() const override { return d_ * d_; }
  int TangentSize() const override { return d_ == 2 ? 1 : 3; }
  bool Plus(const double* x, const double* delta,
            double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x,
             double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  int d_;
};

// sqrt(kappa) vec(R_j - R_i Rm); parameters R_i, R_j (d*d each).
ceres::CostFunction* NewChordalRotationCost(int d, const Eigen::MatrixXd& Rm,
                                            double kappa);
// sqrt(tau) (t_j - t_i - R_i tm); parameters t_i, t_j (d each), R_i (d*d).
ceres::CostFunction* NewChordalTranslationCost(int d, const Eigen::VectorXd& tm,
                                               double tau);
// g2o SE(2) error whitened by U; parameters pose_i, pose_j = [x, y, theta].
ceres::CostFunction* NewGeodesic2dCost(const Eigen::Vector3d& measurement,
                                       const Eigen::Matrix3d& information);
// g2o SE(3) error whitened by U; parameters t_i (3), q_i (4, Eigen xyzw),
// t_j, q_j.
ceres::CostFunction* NewGeodesic3dCost(
    const SE3& measurement, const Eigen::Matrix<double, 6, 6>& information);

// Absolute position prior on a 2D pose [x, y, theta]: U (p_xy - z).
ceres::CostFunction* NewPositionPrior2dCost(const Eigen::Vector2d& z,
                                            const Eigen::Matrix2d& information);
// An absolute prior on a 2D pose [x, y, theta], g2o's EDGE_PRIOR_SE2: S e
// with e = [R(theta_m)^T (t - t_m); wrap(theta - theta_m)] (g2o's
// EdgeSE2Prior error, Z^-1 X) and S^T S = Omega, S = D^(1/2) V^T from the
// eigendecomposition, so that Omega may be positive semi-definite (a
// position-only or a heading-only prior has zero rows).
ceres::CostFunction* NewPosePrior2dCost(const Eigen::Vector3d& measurement,
                                        const Eigen::Matrix3d& information);
// The unwhitened error e of NewPosePrior2dCost, for chi^2 = e^T Omega e.
Eigen::Vector3d PosePrior2dError(const Eigen::Vector3d& p,
                                 const Eigen::Vector3d& m);
// An absolute prior on a 3D pose (blocks t, q as NewGeodesic3dCost's), g2o's
// EDGE_SE3_PRIOR with an identity offset: S e with e = Z^-1 X as
// [R_Z^T (t - t_Z); vec(q_Z^-1 q), w >= 0] (Geodesic3dError from the
// identity) and S^T S = Omega, S = D^(1/2) V^T, so that Omega may be
// positive semi-definite (a depth-only or a roll-and-pitch-only prior).
ceres::CostFunction* NewPosePrior3dCost(
    const SE3& measurement, const Eigen::Matrix<double, 6, 6>& information);
// The unwhitened error e of NewPosePrior3dCost, for chi^2 = e^T Omega e.
Eigen::Matrix<double, 6, 1> PosePrior3dError(const SE3& p, const SE3& m);
// Range to a beacon from a 2D pose [x, y, theta] at known depth dz below
// (or above) the beacon, with the shared range model [s, c]:
// (s sqrt(|p_xy - b_xy|^2 + dz^2) + c - r) / sigma. Parameters: pose, model.
ceres::CostFunction* NewRange2dCost(const Eigen::Vector2d& beacon_xy, double dz,
                                    double range, double sigma);
// A landmark observed from a 2D pose: U (R(theta)^T (l - t) - z), with
// Omega = U^T U. Parameters: pose [x, y, theta], landmark [x, y].
ceres::CostFunction* NewLandmark2dCost(const Eigen::Vector2d& z,
                                       const Eigen::Matrix2d& information);
// Prior on the range model: [(s - 1) / sigma_s, c / sigma_c].
// Absolute heading of a [x, y, yaw] pose (attitude sensors observe it).
ceres::CostFunction* NewHeadingPrior2dCost(double yaw_rad, double sigma_rad);
ceres::CostFunction* NewRangeModelPrior(double sigma_scale, double sigma_bias);
// The same range with the beacon's own errors: the beacon stands at
// beacon_xy + d (d its survey error) and the range reads s h + c + e (e its
// slowly varying range error at this range's time); parameters pose [x, y,
// theta], range model [s, c], d (2), e (1).
// v / sigma on a 2-vector v: the prior N(0, sigma^2 I).
ceres::CostFunction* NewZeroMeanPrior2Cost(double sigma);
ceres::CostFunction* NewRangeWithBeaconErrors2dCost(
    const Eigen::Vector2d& beacon_xy, double dz, double range, double sigma);

// The navigation errors of frontend/navigation_errors.h in a graph whose
// nodes carry the true heading: the shared block e = [A, B, C, D, E, s]
// (heading bias, compass-deviation coefficients, rad; DVL scale factor)
// and optionally one slow heading error g per node. A heading reading is
// psi = yaw + b(psi), b(psi) = h(psi) [A..E] + g with h(psi) = [1, sin psi,
// cos psi, sin 2psi, cos 2psi] (Bowditch 2002); a DVL increment measured
// in the sensor-heading frame at the edge start is (1 + s) x the true
// displacement in the vehicle frame.
//
// A DR increment delta = [dx, dy, dyaw] from node i (sensor heading psi_i,
// basis h_i) to node j: the residual of NewGeodesic2dCost with the
// measurement [dx / (1 + s), dy / (1 + s), dyaw - (b(psi_j) - b(psi_i))].
// Parameters pose_i, pose_j, e, and with `slow` g_i, g_j. With
// `velocity_dt_s` >= 0 the DVL's slow velocity error v_i (body frame, m/s)
// at node i is one more block (last), and the displacement is [dx, dy] -
// dt v_i before the scale (PlanarPoseEkf::AddDvlVelocityError's model).
ceres::CostFunction* NewNavigationOdometry2dCost(
    const Eigen::Vector3d& delta, const Eigen::Matrix3d& information,
    const std::array<double, 5>& basis_i, const std::array<double, 5>& basis_j,
    bool slow, double velocity_dt_s = -1);
// The first-order Gauss-Markov step of a 2-vector, per axis:
// (v_j - phi v_i) / (sigma sqrt(1 - phi^2)); parameters v_i, v_j (2 each).
ceres::CostFunction* NewGaussMarkov2Cost(double phi, double sigma);
// A heading reading psi of a [x, y, yaw] node: wrap(yaw + b(psi) - psi) /
// sigma. Parameters pose, e, and with `slow` g.
ceres::CostFunction* NewNavigationHeading2dCost(
    double psi, double sigma, const std::array<double, 5>& basis, bool slow);
// The Gaussian prior on e: e_i / sigma_i (sigma_i = 0: a zero residual;
// hold that entry constant).
ceres::CostFunction* NewNavigationErrorPrior(
    const std::array<double, 6>& sigma);
// A first-order Gauss-Markov process between consecutive values:
// (g_{k+1} - phi g_k) / (sigma sqrt(1 - phi^2)), phi = exp(-dt / tau),
// sigma the stationary std (the exact discretisation). Parameters g_k,
// g_{k+1}.
ceres::CostFunction* NewGaussMarkovCost(double phi, double sigma);
// A zero-mean prior on one value: x / sigma.
ceres::CostFunction* NewScalarPrior(double sigma);

// g2o's SE(2) / SE(3) error of one edge (unwhitened), for chi^2 = e^T Omega e.
Eigen::Vector3d Geodesic2dError(const Eigen::Vector3d& pi,
                                const Eigen::Vector3d& pj,
                                const Eigen::Vector3d& m);
Eigen::Matrix<double, 6, 1> Geodesic3dError(const SE3& pi, const SE3& pj,
                                            const SE3& m);

// Dynamic covariance scaling as a robust kernel of s = chi^2:
// rho(s) = s for s <= phi, phi (3 s - phi) / (s + phi) beyond.
class DcsLoss : public ceres::LossFunction {
 public:
  explicit DcsLoss(double phi) : phi_(phi) {}
  void Evaluate(double s, double rho[3]) const override;

 private:
  double phi_;
};

// The robust kernel `kernel` (a RobustKernelNames() entry) at `scale`, or
// for scale 0 its default on a residual of dimension `dof`: Huber and
// Cauchy sqrt(chi2_0.95(dof)), DCS phi = 1. nullptr for "none".
std::unique_ptr<ceres::LossFunction> NewRobustLoss(const std::string& kernel,
                                                   double scale, int dof);

// The factor list: Ceres cost functions over parameter blocks the caller
// owns (they must outlive it). The list owns the costs, the kernels and the
// manifolds; factors keep the order they were added in (Ceres' parameter
// and residual order, hence the floating-point results, follow it).
class FactorGraph {
 public:
  FactorGraph();
  FactorGraph(const FactorGraph&) = delete;
  FactorGraph& operator=(const FactorGraph&) = delete;

  // Adds the factor cost(blocks...), robustified by `loss` (nullptr: least
  // squares; from Kernel()). Returns Ceres' id of the factor.
  ceres::ResidualBlockId Add(ceres::CostFunction* cost, ceres::LossFunction* loss,
           const std::vector<double*>& blocks);
  // A kernel for the next factors, held by the list (see NewRobustLoss).
  ceres::LossFunction* Kernel(const std::string& kernel, double scale, int dof);
  // A manifold for any number of blocks, held by the list.
  ceres::Manifold* Own(std::unique_ptr<ceres::Manifold> manifold);
  void SetManifold(double* block, ceres::Manifold* manifold);
  void SetConstant(double* block);
  bool HasBlock(const double* block) const;
  int num_factors() const;
  ceres::Problem* problem() { return &problem_; }

 private:
  std::vector<std::unique_ptr<ceres::LossFunction>> losses_;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds_;
  ceres::Problem problem_;  // destroyed first: it refers to the above
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_POSEGRAPH_COSTS_H_
