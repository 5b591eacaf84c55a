#include "frontend/navigation_errors.h"

#include <cmath>

namespace auvslam {
namespace {
constexpr double kDeg = M_PI / 180;
}

void NavigationErrorOptions::AddTo(PlanarPoseEkf* filter) const {
  filter->AddNavigationErrors(heading_bias_std_deg * kDeg,
                              compass_deviation_std_deg * kDeg, dvl_scale_std,
                              heading_gm_std_deg * kDeg, heading_gm_tau_s);
  filter->AddDvlVelocityError(dvl_gm_std_mps, dvl_gm_tau_s);
}

std::array<double, 5> NavigationErrorDraw::Basis(double psi) {
  return {1.0, std::sin(psi), std::cos(psi), std::sin(2 * psi),
          std::cos(2 * psi)};
}

NavigationErrorDraw NavigationErrorModel::Draw(Rng& rng) const {
  NavigationErrorDraw e;
  // Only the modelled errors draw: a model without some error uses the
  // same random numbers for the others.
  if (o_.heading_bias_std_deg > 0)
    e.heading[0] = rng.Gaussian(0, o_.heading_bias_std_deg * kDeg);
  if (o_.compass_deviation_std_deg > 0)
    for (int k = 1; k < 5; ++k)
      e.heading[k] = rng.Gaussian(0, o_.compass_deviation_std_deg * kDeg);
  if (o_.heading_gm_std_deg > 0)
    e.slow = rng.Gaussian(0, o_.heading_gm_std_deg * kDeg);
  if (o_.dvl_scale_std > 0) e.scale = rng.Gaussian(0, o_.dvl_scale_std);
  return e;
}

void NavigationErrorModel::Propagate(double dt_s, Rng& rng,
                                     NavigationErrorDraw* e) const {
  if (!(o_.heading_gm_std_deg > 0) || !(dt_s > 0)) return;
  const double phi = std::exp(-dt_s / o_.heading_gm_tau_s);
  e->slow = phi * e->slow + o_.heading_gm_std_deg * kDeg *
                                std::sqrt(1 - phi * phi) * rng.Gaussian();
}

}  // namespace auvslam
