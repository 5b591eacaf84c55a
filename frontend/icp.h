// Point-to-plane ICP between two multibeam sounding submaps (issue
// "frontend": submap-to-submap alignment of soundings). Four degrees of
// freedom — x, y, z and yaw — because roll, pitch and depth are observed by
// the navigation sensors; normals from the k nearest target points (PCA).
#ifndef AUVSLAM_FRONTEND_ICP_H_
#define AUVSLAM_FRONTEND_ICP_H_

#include <Eigen/Core>
#include <vector>

#include "datasets/planar_pose.h"

namespace auvslam {

struct IcpOptions {
  int max_iterations = 50;
  // Target normals from the k nearest soundings (PCA). 32, not 8: with
  // sounding noise near the relief seen in a submap (butts-survey: 1.5 % of
  // a 20-40 m range against 4 m of relief) an 8-point plane follows the
  // noise, whose horizontal components give the Hessian information the
  // terrain does not hold (ICP slid metres and stated centimetres;
  // docs/BENCHMARKS.md "Multibeam ICP on butts-survey").
  int normal_neighbours = 32;
  double max_correspondence_m = 1.5;  // pairs farther apart are ignored
  double huber_m = 0.3;  // point-to-plane residuals beyond are down-weighted
  double convergence_m = 2e-3;  // stop when the update is smaller
  double min_overlap = 0.3;     // fraction of source points with a pair
};

struct IcpResult {
  bool converged = false;
  PlanarPose delta;  // T: x, y, z, yaw applied to the source
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
  double rmse_m = 0;   // point-to-plane residual
  double overlap = 0;  // fraction of source points paired
  int iterations = 0;
};

// Finds T (x, y, z, yaw) minimising sum (n_q . (T p - q))^2 starting from
// `initial`; T maps source points into the target frame.
IcpResult PointToPlaneIcp(const std::vector<Eigen::Vector3d>& source,
                          const std::vector<Eigen::Vector3d>& target,
                          const PlanarPose& initial, const IcpOptions& options);

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_ICP_H_
