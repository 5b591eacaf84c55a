#include "frontend/swath_raytrace.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "filters/gp.h"

namespace auvslam {

Eigen::Vector3d BeamDirection(double across_rad, double along_rad) {
  return Eigen::Vector3d(std::tan(along_rad), std::tan(across_rad), 1.0).normalized();
}

namespace {

DepthSounding Projection(const SwathBeam& beam, const Eigen::Matrix3d& R) {
  DepthSounding s;
  const Eigen::Vector3d d = R * BeamDirection(beam.across_rad, beam.along_rad);
  s.offset_m = beam.range_m * d;
  const double sz = beam.range_std_m * std::fabs(d.z());
  s.depth_var_m2 = sz * sz;
  return s;
}

}  // namespace

void RaytraceSwath(const std::vector<SwathBeam>& beams, const Eigen::Matrix3d& R, const SwathRaytraceOptions& o,
                   std::vector<DepthSounding>* out) {
  const int n = static_cast<int>(beams.size());
  out->assign(n, DepthSounding());
  const double window = o.train_window * o.length_rad;
  const int S0 = std::max(3, o.samples);
  std::vector<Eigen::Vector2d> X;
  GaussianProcess2d gp;
  std::vector<double> z, p, r;
  for (int b = 0; b < n; ++b) {
    DepthSounding& result = (*out)[b];
    result = Projection(beams[b], R);
    const Eigen::Vector2d ab(beams[b].across_rad, beams[b].along_rad);
    // The tau_train subset of the swath around this beam.
    X.clear();
    std::vector<int> idx;
    for (int i = 0; i < n; ++i)
      if ((Eigen::Vector2d(beams[i].across_rad, beams[i].along_rad) - ab).norm() < window) {
        idx.push_back(i);
        X.emplace_back(beams[i].across_rad, beams[i].along_rad);
      }
    if (idx.size() < 3) continue;
    Eigen::VectorXd y(idx.size()), var(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      y(k) = beams[idx[k]].range_m;
      var(k) = beams[idx[k]].range_std_m * beams[idx[k]].range_std_m;
    }
    GpHyperparameters h;
    h.length_m = o.length_rad;  // in radians here
    h.sigma0 = std::max(1e-4, (y.array() - y.mean()).square().mean());
    h.noise_std_m = 0;
    if (!gp.Fit(X, y, var, h, GaussianProcess2d::Solver::kDense).ok()) continue;
    // Samples along the vertical line through the observation (eq. 8-9),
    // over the depths the neighbouring beams project to, +- the noise: the
    // line must reach every place the predicted seafloor can cross it.
    const Eigen::Vector3d pll = result.offset_m;
    double lo = pll.z(), hi = pll.z();
    for (int i : idx) {
      const double zi = beams[i].range_m * (R * BeamDirection(beams[i].across_rad, beams[i].along_rad)).z();
      lo = std::min(lo, zi), hi = std::max(hi, zi);
    }
    const double half = std::max(o.min_half_window_m, o.half_window_sigmas * beams[b].range_std_m);
    lo -= half, hi += half;
    const double sz = std::fabs(result.offset_m.z()) / std::max(1e-9, beams[b].range_m) * beams[b].range_std_m;
    const int S = std::clamp(static_cast<int>(std::ceil((hi - lo) / std::max(0.01, sz / 3))) + 1, S0, 8 * S0);
    z.resize(S), p.resize(S), r.resize(S);
    const double dz = (hi - lo) / (S - 1);
    double psum = 0;
    for (int j = 0; j < S; ++j) {
      z[j] = lo + j * dz;
      const Eigen::Vector3d s = R.transpose() * Eigen::Vector3d(pll.x(), pll.y(), z[j]);  // [b a d]
      p[j] = 0;
      r[j] = s.norm();
      if (s.z() <= 0) continue;
      double mu, v;
      gp.Predict(Eigen::Vector2d(std::atan2(s.y(), s.z()), std::atan2(s.x(), s.z())), &mu, &v);
      v = std::max(v, 1e-8);
      p[j] = (r[j] - mu) * (r[j] - mu) / v;  // exponent, finished below
      p[j] = std::exp(-0.5 * p[j]) / std::sqrt(2 * M_PI * v);  // density of eq. (7)
    }
    // eq. (7): times dl, the range step between successive samples.
    for (int j = 0; j < S; ++j) {
      const double dl = 0.5 * std::fabs(r[std::min(j + 1, S - 1)] - r[std::max(j - 1, 0)]) *
                        (j == 0 || j == S - 1 ? 2.0 : 1.0);
      p[j] = std::min(p[j] * dl, 0.999);
      psum += p[j];
    }
    if (psum < 0.2) continue;  // the line does not meet the predicted seafloor here
    // eq. (10): conditioned on exactly one intersection along the line,
    // P_j = p_j prod_{k != j} (1 - p_k) / sum of the same, i.e. proportional
    // to p_j / (1 - p_j).
    double w = 0, m = 0;
    for (int j = 0; j < S; ++j) {
      const double q = p[j] / (1 - p[j]);
      w += q;
      m += q * z[j];
    }
    m /= w;
    double v = 0;
    for (int j = 0; j < S; ++j) v += p[j] / (1 - p[j]) * (z[j] - m) * (z[j] - m);
    v = v / w + dz * dz / 12;  // + the sampling resolution
    // A distribution piled against the window's end is truncated: keep
    // the projection.
    if (m < z[0] + 1.5 * dz || m > z[S - 1] - 1.5 * dz) continue;
    result.offset_m.z() = m;
    result.depth_var_m2 = v;
    result.raytraced = true;
  }
}

}  // namespace auvslam
