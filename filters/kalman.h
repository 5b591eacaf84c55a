// Kalman filter building blocks shared by every filter in auvslam (the
// navigation EKF, EKF-SLAM, the delayed-state EKF): the prediction of a
// covariance through a Jacobian and the measurement update in Joseph form,
// which keeps P symmetric positive semidefinite under rounding.
#ifndef AUVSLAM_FILTERS_KALMAN_H_
#define AUVSLAM_FILTERS_KALMAN_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

namespace auvslam {

// Result of one measurement update.
struct KalmanUpdateResult {
  bool applied = false;  // false: gated out or singular innovation covariance
  double nis = 0;        // normalised innovation squared, y^T S^-1 y
  int dof = 0;           // measurement dimension
  // log N(y; 0, S): the innovation's predictive log-density (the
  // prediction-error likelihood by which adaptive filters weigh models),
  // set whenever S has a factor, gated or not.
  double log_likelihood = 0;
};

// x <- x + K y, P <- (I - K H) P (I - K H)^T + K R K^T with K = P H^T S^-1,
// S = H P H^T + R. `gate_nis` > 0 rejects the update when NIS exceeds it.
// `correction` (optional) receives K y instead of adding it to x, for states
// on a manifold (angles) that the caller composes itself.
template <typename State, typename Cov, typename Innov, typename Jac,
          typename MeasCov>
KalmanUpdateResult KalmanUpdate(const Innov& y, const Jac& H, const MeasCov& R,
                                State* x, Cov* P, double gate_nis = 0.0) {
  KalmanUpdateResult r;
  r.dof = static_cast<int>(y.size());
  const Eigen::MatrixXd PHt = (*P) * H.transpose();
  const Eigen::MatrixXd S = H * PHt + R;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return r;
  const Eigen::VectorXd Siy = ldlt.solve(Eigen::VectorXd(y));
  r.nis = Eigen::VectorXd(y).dot(Siy);
  r.log_likelihood =
      -0.5 * (r.nis + static_cast<double>(r.dof) * std::log(2 * M_PI) +
              ldlt.vectorD().array().log().sum());
  if (gate_nis > 0 && r.nis > gate_nis) return r;
  const Eigen::MatrixXd K = ldlt.solve(PHt.transpose()).transpose();
  *x += K * Eigen::VectorXd(y);
  // The Joseph form expanded: (I - K H) P (I - K H)^T + K R K^T
  // = P - K (P H^T)^T - (P H^T) K^T + K S K^T, O(n^2 m) instead of O(n^3).
  // In place (no n x n temporaries: large landmark states).
  const Eigen::MatrixXd KS = K * S;
  P->noalias() -= K * PHt.transpose();
  P->noalias() -= PHt * K.transpose();
  P->noalias() += KS * K.transpose();
  for (Eigen::Index j = 0; j < P->cols(); ++j)
    for (Eigen::Index i = j + 1; i < P->rows(); ++i)
      (*P)(i, j) = (*P)(j, i) = 0.5 * ((*P)(i, j) + (*P)(j, i));
  r.applied = true;
  return r;
}

// Chi-square quantile: the x with P(dof / 2, x / 2) = p, any dof >= 1 and
// p in (0, 1) (measurement gating and consistency bounds), to 1e-12
// relative.
double ChiSquareQuantile(int dof, double p);
// A gate from an option's probability: its quantile, or 0 (no gate, the
// convention of KalmanUpdate and the Huber thresholds) when p <= 0.
inline double ChiSquareGate(int dof, double p) {
  return p > 0 ? ChiSquareQuantile(dof, p) : 0.0;
}
// Two-sided 95 % bounds of the mean of N chi-square(dof) samples (NEES/NIS
// averaged over N runs or steps): [lo, hi] of chi2(N*dof)/N.
void ChiSquareMeanBounds95(int dof, long n, double* lo, double* hi);

}  // namespace auvslam

#endif  // AUVSLAM_FILTERS_KALMAN_H_
