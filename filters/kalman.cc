#include "filters/kalman.h"

#include <cmath>

namespace auvslam {

double ChiSquareQuantile(int dof, double p) {
  static const double k95[] = {3.841, 5.991, 7.815, 9.488, 11.070, 12.592};
  static const double k99[] = {6.635, 9.210, 11.345, 13.277, 15.086, 16.812};
  static const double k999[] = {10.828, 13.816, 16.266, 18.467, 20.515, 22.458};
  if (dof < 1) dof = 1;
  if (dof > 6) {
    // Wilson-Hilferty approximation.
    const double z = p >= 0.999 ? 3.090 : p >= 0.99 ? 2.326 : 1.645;
    const double a = 2.0 / (9.0 * dof);
    return dof * std::pow(1 - a + z * std::sqrt(a), 3);
  }
  if (p >= 0.999) return k999[dof - 1];
  if (p >= 0.99) return k99[dof - 1];
  return k95[dof - 1];
}

void ChiSquareMeanBounds95(int dof, long n, double* lo, double* hi) {
  // chi2(k)/n with k = n*dof, two-sided 95 %, Wilson-Hilferty.
  const double k = static_cast<double>(dof) * std::max(1L, n);
  const double a = 2.0 / (9.0 * k);
  const double z = 1.959964;
  *lo = k * std::pow(1 - a - z * std::sqrt(a), 3) / std::max(1L, n);
  *hi = k * std::pow(1 - a + z * std::sqrt(a), 3) / std::max(1L, n);
}

}  // namespace auvslam
