#include "frontend/icp.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "frontend/kdtree.h"

namespace auvslam {

IcpResult PointToPlaneIcp(const std::vector<Eigen::Vector3d>& src,
                          const std::vector<Eigen::Vector3d>& tgt,
                          const PlanarPose& initial, const IcpOptions& o) {
  IcpResult res;
  res.delta = initial;
  if (src.empty() || tgt.size() < static_cast<size_t>(o.normal_neighbours))
    return res;
  const KdTree<3> tree(tgt);
  // Target normals by PCA of the k nearest neighbours.
  std::vector<Eigen::Vector3d> normals(tgt.size());
  std::vector<size_t> idx;
  std::vector<double> d2;
  for (size_t k = 0; k < tgt.size(); ++k) {
    tree.Knn(tgt[k], o.normal_neighbours, &idx, &d2);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (size_t i : idx) mean += tgt[i];
    mean /= idx.size();
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (size_t i : idx) C += (tgt[i] - mean) * (tgt[i] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    normals[k] = es.eigenvectors().col(0);  // smallest eigenvalue
  }
  // T as [x, y, z, yaw] (PlanarState order), updated by Gauss-Newton steps.
  Eigen::Vector4d x = initial.ToVector();
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Identity();
  double sse = 0;
  int pairs = 0;
  for (res.iterations = 0; res.iterations < o.max_iterations;
       ++res.iterations) {
    const double c = std::cos(x(PlanarState::kYaw)),
                 s = std::sin(x(PlanarState::kYaw));
    AtA.setZero();
    Eigen::Vector4d Atb = Eigen::Vector4d::Zero();
    sse = 0;
    pairs = 0;
    for (const auto& p : src) {
      const Eigen::Vector3d tp(c * p.x() - s * p.y() + x(PlanarState::kX),
                               s * p.x() + c * p.y() + x(PlanarState::kY),
                               p.z() + x(PlanarState::kZ));
      tree.Knn(tp, 1, &idx, &d2);
      if (idx.empty() ||
          d2[0] > o.max_correspondence_m * o.max_correspondence_m)
        continue;
      const Eigen::Vector3d& q = tgt[idx[0]];
      const Eigen::Vector3d& n = normals[idx[0]];
      const double r = n.dot(tp - q);
      // d(T p)/d[x, y, z, yaw] = [I | (-s px - c py, c px - s py, 0)].
      const Eigen::Vector3d dyaw(-s * p.x() - c * p.y(), c * p.x() - s * p.y(),
                                 0);
      const Eigen::Vector4d J(n.x(), n.y(), n.z(), n.dot(dyaw));
      // Huber weights: soundings far off the plane (outliers) count less.
      const double w = std::abs(r) <= o.huber_m ? 1.0 : o.huber_m / std::abs(r);
      AtA += w * J * J.transpose();
      Atb -= w * J * r;
      sse += r * r;
      ++pairs;
    }
    if (pairs < 4) {
      res.delta = PlanarPose::FromVector(x);
      return res;
    }
    const Eigen::Vector4d step = AtA.ldlt().solve(Atb);
    x += step;
    if (step.head<3>().norm() < o.convergence_m &&
        std::abs(step(PlanarState::kYaw)) < o.convergence_m / 10) {
      res.converged = true;
      ++res.iterations;
      break;
    }
  }
  res.delta = PlanarPose::FromVector(x);
  res.overlap = static_cast<double>(pairs) / src.size();
  res.rmse_m = pairs ? std::sqrt(sse / pairs) : 0;
  const double sigma2 = pairs > 4 ? sse / (pairs - 4) : 1.0;
  res.covariance = sigma2 * AtA.inverse();
  res.covariance = 0.5 * (res.covariance + res.covariance.transpose());
  if (res.overlap < o.min_overlap) res.converged = false;
  return res;
}

}  // namespace auvslam
