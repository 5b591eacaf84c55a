#include "frontend/swath_raytrace.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "filters/gp.h"

namespace auvslam {

Eigen::Vector3d BeamDirection(double across_rad, double along_rad) {
  return Eigen::Vector3d(std::tan(along_rad), std::tan(across_rad), 1.0)
      .normalized();
}

Eigen::Vector3d BeamDirection(const MultibeamBeam& beam) {
  return Eigen::Vector3d(std::tan(beam.along_rad), std::tan(beam.across_rad),
                         1.0)
      .normalized();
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

// One swath raytraced beam by beam (Barkby et al. 2012 §3.7): the polar GP
// over the beams around each one, the depth line through its projection
// sampled against the GP's predicted seafloor, and the Gaussian fitted to
// the single-intersection distribution.
class SwathRaytracer {
 public:
  SwathRaytracer(const std::vector<SwathBeam>& beams, const Eigen::Matrix3d& R,
                 const SwathRaytraceOptions& o)
      : beams_(beams), R_(R), o_(o), dz_(beams.size()) {
    // Vertical (local-level) component of each beam's direction: a flat
    // seafloor at depth D below the sensor is at range D / dz(alpha, beta).
    for (size_t i = 0; i < beams.size(); ++i)
      dz_[i] = (R * BeamDirection(beams[i].across_rad, beams[i].along_rad)).z();
    gp_.set_tabulated_kernel(true);
  }

  DepthSounding Raytrace(int b) {
    DepthSounding result = Projection(beams_[b], R_);
    const std::vector<int> idx = TrainingSubset(b);
    if (idx.size() < 3 || dz_[b] <= 0) return result;
    if (!FitPolarGp(idx)) return result;
    const Eigen::Vector3d pll = result.offset_m;
    const double sz = beams_[b].range_std_m * dz_[b];
    // Coarse pass over the depths the neighbouring beams project to, then
    // a fine pass around where the line meets the predicted seafloor.
    double lo = pll.z(), hi = pll.z();
    for (int i : idx)
      lo = std::min(lo, beams_[i].range_m * dz_[i]),
      hi = std::max(hi, beams_[i].range_m * dz_[i]);
    const double half = std::max(o_.min_half_window_m,
                                 o_.half_window_sigmas * beams_[b].range_std_m);
    lo -= half, hi += half;
    const int S0 = std::max(3, o_.samples);
    std::vector<double> resid;
    double step = Sample(pll, lo, hi, S0, &resid);
    int ja = -1, jb = -1;
    if (!FindCrossing(resid, half, &ja, &jb))
      return result;  // the line does not meet the predicted seafloor here
    const double flo = std::max(lo, z_[ja] - step - half),
                 fhi = std::min(hi, z_[std::min(jb, S0 - 1)] + step + half);
    const int S = std::clamp(
        static_cast<int>(std::ceil((fhi - flo) / std::max(0.005, sz / 3))) + 1,
        S0, 8 * S0);
    step = Sample(pll, flo, fhi, S, &resid);
    double m = 0, v = 0;
    if (!FitIntersection(step, &m, &v)) return result;
    result.offset_m.z() = m;
    result.depth_var_m2 = v;
    result.raytraced = true;
    return result;
  }

 private:
  // The tau_train subset of the swath around beam b (§3.4): the beams
  // within train_window * l of its angles, facing down.
  std::vector<int> TrainingSubset(int b) {
    const double window = o_.train_window * o_.length_rad;
    const Eigen::Vector2d ab(beams_[b].across_rad, beams_[b].along_rad);
    X_.clear();
    std::vector<int> idx;
    for (size_t i = 0; i < beams_.size(); ++i)
      if (dz_[i] > 0 &&
          (Eigen::Vector2d(beams_[i].across_rad, beams_[i].along_rad) - ab)
                  .norm() < window) {
        idx.push_back(static_cast<int>(i));
        X_.emplace_back(beams_[i].across_rad, beams_[i].along_rad);
      }
    return idx;
  }

  // The GP over the training beams' ranges in the polar domain (eq. 4:
  // variance (lambda r)^2 from the beams' range std). Mean function: a flat
  // seafloor at the window's mean depth D_ (the curved range profile
  // D / cos(alpha) is then no bias for the GP); the GP models the ranges'
  // departure from it.
  bool FitPolarGp(const std::vector<int>& idx) {
    double D = 0;
    for (int i : idx) D += beams_[i].range_m * dz_[i];
    D /= idx.size();
    D_ = D;
    Eigen::VectorXd y(idx.size()), var(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      y(k) = beams_[idx[k]].range_m - D / dz_[idx[k]];
      var(k) = beams_[idx[k]].range_std_m * beams_[idx[k]].range_std_m;
    }
    GpHyperparameters h;
    h.length_m = o_.length_rad;  // in radians here
    h.sigma0 =
        std::max(1e-4, (y.array() - y.mean()).square().mean() + var.mean());
    h.noise_std_m = 0;
    return gp_.Fit(X_, y, var, h, GaussianProcess2d::Solver::kDense).ok();
  }

  // S samples along the vertical line through the observation pll at
  // depths [lo, hi] (eq. 8: into the sensor frame; eq. 9: to polar): z_j,
  // their ranges r_j, the density p_j of eq. (7) and the signed residual
  // r_j - mu_j. Returns the depth step.
  double Sample(const Eigen::Vector3d& pll, double lo, double hi, int S,
                std::vector<double>* resid) {
    z_.resize(S), p_.assign(S, 0.0), r_.resize(S), polar_.clear(),
        flat_.clear();
    resid->assign(S, std::numeric_limits<double>::quiet_NaN());
    const double step = (hi - lo) / (S - 1);
    std::vector<int> valid;
    for (int j = 0; j < S; ++j) {
      z_[j] = lo + j * step;
      const Eigen::Vector3d s =
          R_.transpose() *
          Eigen::Vector3d(pll.x(), pll.y(), z_[j]);  // [b a d], eq. (8)
      r_[j] = s.norm();
      if (s.z() <= 0) continue;
      const double al = std::atan2(s.y(), s.z()),
                   be = std::atan2(s.x(), s.z());  // eq. (9)
      const double dzj = (R_ * BeamDirection(al, be)).z();
      if (dzj <= 0) continue;
      polar_.emplace_back(al, be);
      flat_.push_back(D_ / dzj);
      valid.push_back(j);
    }
    if (valid.empty()) return step;
    Eigen::VectorXd mu, v;
    gp_.PredictMany(polar_, &mu, &v);
    for (size_t k = 0; k < valid.size(); ++k) {
      const int j = valid[k];
      const double m = flat_[k] + mu(k), vk = std::max(v(k), 1e-8);
      (*resid)[j] = r_[j] - m;
      p_[j] = std::exp(-0.5 * (r_[j] - m) * (r_[j] - m) / vk) /
              std::sqrt(2 * M_PI * vk);  // density of eq. (7)
    }
    return step;
  }

  // Where the coarse samples meet the predicted seafloor: sign changes of
  // the residual, or a residual within `half`; the first and one past the
  // last such sample.
  static bool FindCrossing(const std::vector<double>& resid, double half,
                           int* ja, int* jb) {
    const int S0 = static_cast<int>(resid.size());
    for (int j = 0; j < S0; ++j) {
      const bool meets =
          (j + 1 < S0 && std::isfinite(resid[j]) &&
           std::isfinite(resid[j + 1]) &&
           (resid[j] <= 0) != (resid[j + 1] <= 0)) ||
          (std::isfinite(resid[j]) && std::fabs(resid[j]) < half);
      if (meets) {
        if (*ja < 0) *ja = j;
        *jb = j + 1;
      }
    }
    return *ja >= 0;
  }

  // The Gaussian of the fine samples' single-intersection distribution:
  // mean m and variance v (+ the sampling resolution). false when the
  // intersection probability is small or piled against the window's end.
  bool FitIntersection(double step, double* m_out, double* v_out) {
    const int S = static_cast<int>(z_.size());
    double psum = 0;
    // eq. (7): times dl, the range step between successive samples.
    for (int j = 0; j < S; ++j) {
      const double dl =
          0.5 * std::fabs(r_[std::min(j + 1, S - 1)] - r_[std::max(j - 1, 0)]) *
          (j == 0 || j == S - 1 ? 2.0 : 1.0);
      p_[j] = std::min(p_[j] * dl, 0.999);
      psum += p_[j];
    }
    if (psum < 0.2) return false;
    // eq. (10): conditioned on exactly one intersection along the line,
    // P_j = p_j prod_{k != j} (1 - p_k) / sum of the same, i.e. proportional
    // to p_j / (1 - p_j).
    double w = 0, m = 0;
    for (int j = 0; j < S; ++j) {
      const double q = p_[j] / (1 - p_[j]);
      w += q;
      m += q * z_[j];
    }
    m /= w;
    double v = 0;
    for (int j = 0; j < S; ++j)
      v += p_[j] / (1 - p_[j]) * (z_[j] - m) * (z_[j] - m);
    v = v / w + step * step / 12;  // + the sampling resolution
    // A distribution piled against the window's end is truncated: keep
    // the projection.
    if (m < z_[0] + 1.5 * step || m > z_[S - 1] - 1.5 * step) return false;
    *m_out = m;
    *v_out = v;
    return true;
  }

  const std::vector<SwathBeam>& beams_;
  const Eigen::Matrix3d& R_;
  const SwathRaytraceOptions& o_;
  std::vector<double> dz_;
  GaussianProcess2d gp_;
  double D_ = 0;  // the GP's flat-seafloor depth
  // Buffers reused from beam to beam.
  std::vector<Eigen::Vector2d> X_, polar_;
  std::vector<double> z_, p_, r_, flat_;
};

}  // namespace

void RaytraceSwath(const std::vector<SwathBeam>& beams,
                   const Eigen::Matrix3d& R, const SwathRaytraceOptions& o,
                   std::vector<DepthSounding>* out) {
  out->assign(beams.size(), DepthSounding());
  SwathRaytracer tracer(beams, R, o);
  for (size_t b = 0; b < beams.size(); ++b)
    (*out)[b] = tracer.Raytrace(static_cast<int>(b));
}

}  // namespace auvslam
