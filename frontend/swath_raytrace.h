// Raytracing uncertainty from correlated observations (Barkby et al. 2012
// §3.7): a multibeam swath with uncertainty in range becomes depth
// observations with uncertainty in depth only.
//
// The swath is modelled as a GP in the polar sensor domain: inputs are the
// beams' (across-track alpha, along-track beta) angles, outputs their ranges
// with variance (lambda r)^2 (eq. 4). For each observation, the vertical
// line through its horizontal position is sampled at depths z_j; each
// sample maps into the sensor frame (eq. 8) and to polar (r_j, alpha_j,
// beta_j) (eq. 9: r = sqrt(b^2 + a^2 + d^2), alpha = atan(a/d),
// beta = atan(b/d)); the GP's predictive range at (alpha_j, beta_j) gives
// the probability that the seafloor lies between r_j and r_j + dl (eq. 7);
// conditioning on exactly one intersection along the line (eq. 10) gives a
// discrete distribution over z_j, and a Gaussian fitted to it is the
// observation: its mean is the corrected depth, its variance the depth
// uncertainty. Where the terrain is steep across track the line can meet
// the predicted surface over a wide range of depths, so the uncertainty
// grows there, as Fig. 4 shows.
//
// As for the map GP (§3.4), the regression for one observation uses the
// beams within train_window * l of its angles (the τ_train subset).
#ifndef AUVSLAM_FRONTEND_SWATH_RAYTRACE_H_
#define AUVSLAM_FRONTEND_SWATH_RAYTRACE_H_

#include <Eigen/Core>
#include <vector>

#include "datasets/sensors.h"

namespace auvslam {

struct SwathRaytraceOptions {
  // Support radius l of the polar GP's sparse kernel (eq. 3), rad. 0.1 rad
  // spans about 6 beams of a 128-beam 120-degree fan.
  double length_rad = 0.1;
  // Training beams for one observation: within this * l of its angles.
  double train_window = 2.0;
  // Samples along each depth line: at least this many, and at most 8 times
  // as many, spaced at a third of the projected depth noise.
  int samples = 17;
  // The depth line spans the depths the training beams project to, widened
  // by max(min_half_window_m, half_window_sigmas * range std), m.
  double half_window_sigmas = 5.0;
  double min_half_window_m = 0.5;
  template <class B>
  void Bind(B& b) {
    b.Field("length_rad", &length_rad);
    b.Field("train_window", &train_window);
    b.Field("samples", &samples);
    b.Field("half_window_sigmas", &half_window_sigmas);
    b.Field("min_half_window_m", &min_half_window_m);
  }
};

struct SwathBeam {
  double across_rad = 0;  // alpha: tan(alpha) = a / d in the sensor frame
  double along_rad = 0;   // beta: tan(beta) = b / d
  double range_m = 0;
  double range_std_m = 0;
};

struct DepthSounding {
  // Offset from the sensor in the local-level frame (x, y horizontal, z
  // down), m; z is the raytraced depth below the sensor.
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  double depth_var_m2 = 0;
  // false: the line did not meet the predicted seafloor inside its window
  // (or too few beams to train); the plain projection with its projected
  // range variance is returned instead.
  bool raytraced = false;
};

// `R` rotates sensor-frame vectors (x along track, y across, z down) into
// the local-level frame (attitude * mount). One output per input beam.
void RaytraceSwath(const std::vector<SwathBeam>& beams,
                   const Eigen::Matrix3d& R,
                   const SwathRaytraceOptions& options,
                   std::vector<DepthSounding>* out);

// The sensor-frame unit direction of a beam (x along track, y across, z down;
// datasets/sensors.h): (tan along, tan across, 1) normalised.
Eigen::Vector3d BeamDirection(double across_rad, double along_rad);

// The same direction for a logged beam, whose angles are floats: the
// tangents are taken in float, as the soundings of loop-closure submaps
// and the particle filters' ping geometry have always been computed. The
// double overload above (swath raytracing, whose SwathBeam angles are
// double) differs from it by float rounding, about 1e-9 in the ICP
// constraints, so the two are kept apart to keep results unchanged.
Eigen::Vector3d BeamDirection(const MultibeamBeam& beam);

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_SWATH_RAYTRACE_H_
