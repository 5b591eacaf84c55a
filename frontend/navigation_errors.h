// The navigation errors of a DVL and an absolute heading sensor that the
// estimators model (the error sources of datasets/sim/simulator.h, with the
// stds of the navigation-grade presets datasets/sim/configs/nav-*.yaml):
// the heading error b(psi) = A + B sin psi + C cos psi + D sin 2psi +
// E cos 2psi + g (a bias A, the compass-deviation coefficients B..E,
// Bowditch 2002, and a slowly varying first-order Gauss-Markov error g) and
// the DVL scale factor s (measured displacement = (1 + s) x true). The
// Kalman filters carry them as states (PlanarPoseEkf::AddNavigationErrors);
// the particle filters draw them per particle (NavigationErrorDraw).
#ifndef AUVSLAM_FRONTEND_NAVIGATION_ERRORS_H_
#define AUVSLAM_FRONTEND_NAVIGATION_ERRORS_H_

#include <array>

#include "datasets/random.h"
#include "frontend/pose_filter.h"

namespace auvslam {

// The errors' prior stds (all 0: none modelled, the estimator unchanged).
// Config keys of every backend that models them.
struct NavigationErrorOptions {
  double heading_bias_std_deg = 0;       // prior std of the bias A, deg
  double compass_deviation_std_deg = 0;  // of each coefficient B..E, deg
  double dvl_scale_std = 0;              // of the scale factor (0.003: 0.3 %)
  double heading_gm_std_deg = 0;         // stationary std of g, deg
  double heading_gm_tau_s = 600;         // correlation time of g, s
  // The DVL's slowly varying velocity error (PlanarPoseEkf::
  // AddDvlVelocityError): stationary std per body axis, m/s, and
  // correlation time, s. Only the backends that call BindDvlVelocity take
  // these keys (dr, fused-dr, ekf, posegraph); elsewhere they are unknown
  // keys.
  double dvl_gm_std_mps = 0;
  double dvl_gm_tau_s = 300;
  template <class B>
  void BindDvlVelocity(B& b) {
    b.Field("dvl_gm_std_mps", &dvl_gm_std_mps);
    b.Field("dvl_gm_tau_s", &dvl_gm_tau_s);
    b.Check(dvl_gm_std_mps >= 0, "dvl_gm_std_mps", "must be >= 0");
    b.Check(dvl_gm_tau_s > 0, "dvl_gm_tau_s", "must be > 0");
  }
  template <class B>
  void Bind(B& b) {
    b.Field("heading_bias_std_deg", &heading_bias_std_deg);
    b.Field("compass_deviation_std_deg", &compass_deviation_std_deg);
    b.Field("dvl_scale_std", &dvl_scale_std);
    b.Field("heading_gm_std_deg", &heading_gm_std_deg);
    b.Field("heading_gm_tau_s", &heading_gm_tau_s);
    b.Check(heading_bias_std_deg >= 0, "heading_bias_std_deg", "must be >= 0");
    b.Check(compass_deviation_std_deg >= 0, "compass_deviation_std_deg",
            "must be >= 0");
    b.Check(dvl_scale_std >= 0 && dvl_scale_std < 0.5, "dvl_scale_std",
            "must be in [0, 0.5)");
    b.Check(heading_gm_std_deg >= 0, "heading_gm_std_deg", "must be >= 0");
    b.Check(heading_gm_tau_s > 0, "heading_gm_tau_s", "must be > 0");
  }
  bool any() const {
    return heading_bias_std_deg > 0 || compass_deviation_std_deg > 0 ||
           dvl_scale_std > 0 || heading_gm_std_deg > 0 || dvl_gm_std_mps > 0;
  }
  // Appends the errors as states of `filter` (after Initialize), the DVL
  // velocity error last.
  void AddTo(PlanarPoseEkf* filter) const;
};

// The LBL beacons' own errors, as states of fused-dr
// (PlanarPoseEkf::AddBeaconErrors) and variables of posegraph (0: not
// modelled): the prior std of each horizontal axis of a beacon's survey
// error, m, and the stationary std (m) and correlation time (s) of its
// slowly varying range error (multipath, sound-speed layers along that
// beacon's path). Config keys of both.
struct BeaconErrorOptions {
  double beacon_position_std_m = 0;
  double beacon_range_gm_std_m = 0;
  double beacon_range_gm_tau_s = 600;
  template <class B>
  void Bind(B& b) {
    b.Field("beacon_position_std_m", &beacon_position_std_m);
    b.Field("beacon_range_gm_std_m", &beacon_range_gm_std_m);
    b.Field("beacon_range_gm_tau_s", &beacon_range_gm_tau_s);
    b.Check(beacon_position_std_m >= 0, "beacon_position_std_m",
            "must be >= 0");
    b.Check(beacon_range_gm_std_m >= 0, "beacon_range_gm_std_m",
            "must be >= 0");
    b.Check(beacon_range_gm_tau_s > 0, "beacon_range_gm_tau_s", "must be > 0");
  }
  bool any() const {
    return beacon_position_std_m > 0 || beacon_range_gm_std_m > 0;
  }
};

// One particle's navigation errors: heading terms [A, B, C, D, E] and g in
// rad, the scale factor s.
struct NavigationErrorDraw {
  std::array<double, 5> heading{};
  double slow = 0;
  double scale = 0;
  // The basis [1, sin psi, cos psi, sin 2psi, cos 2psi] at a heading psi.
  static std::array<double, 5> Basis(double psi);
  // b(psi), rad, from the basis at psi.
  double HeadingError(const std::array<double, 5>& basis) const {
    double b = slow;
    for (int k = 0; k < 5; ++k) b += heading[k] * basis[k];
    return b;
  }
};

// The particle filters' motion model of the errors: each particle draws
// its errors from the prior once, g then evolves as its Gauss-Markov
// process (exact discretisation: g <- phi g + sigma sqrt(1 - phi^2) w,
// phi = exp(-dt / tau)).
class NavigationErrorModel {
 public:
  explicit NavigationErrorModel(const NavigationErrorOptions& o) : o_(o) {}
  bool enabled() const { return o_.any(); }
  NavigationErrorDraw Draw(Rng& rng) const;
  // Advances g over dt seconds (no draw when the model has no g).
  void Propagate(double dt_s, Rng& rng, NavigationErrorDraw* e) const;

 private:
  NavigationErrorOptions o_;
};

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_NAVIGATION_ERRORS_H_
