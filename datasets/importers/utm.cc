#include "datasets/importers/utm.h"

#include <cmath>

namespace auvslam {

int UtmZone(double lon_deg) {
  const int z = static_cast<int>(std::floor((lon_deg + 180) / 6)) + 1;
  return z < 1 ? 1 : (z > 60 ? 60 : z);
}

void LatLonToUtm(double lat_deg, double lon_deg, int zone, double* easting,
                 double* northing) {
  constexpr double kDeg = M_PI / 180.0;
  const double a = 6378137.0, f = 1 / 298.257223563, k0 = 0.9996;
  const double n = f / (2 - f),
               A = a / (1 + n) * (1 + n * n / 4 + n * n * n * n / 64);
  const double alpha[3] = {n / 2 - 2 * n * n / 3 + 5 * n * n * n / 16,
                           13 * n * n / 48 - 3 * n * n * n / 5,
                           61 * n * n * n / 240};
  const double lat = lat_deg * kDeg, lon = lon_deg * kDeg,
               lon0 = (zone * 6 - 183) * kDeg;
  const double e2n = 2 * std::sqrt(n) / (1 + n);
  const double t = std::sinh(std::atanh(std::sin(lat)) -
                             e2n * std::atanh(e2n * std::sin(lat)));
  const double xi = std::atan2(t, std::cos(lon - lon0)),
               eta = std::atanh(std::sin(lon - lon0) / std::sqrt(1 + t * t));
  double E = eta, N = xi;
  for (int j = 1; j <= 3; ++j) {
    E += alpha[j - 1] * std::cos(2 * j * xi) * std::sinh(2 * j * eta);
    N += alpha[j - 1] * std::sin(2 * j * xi) * std::cosh(2 * j * eta);
  }
  *easting = 500000 + k0 * A * E;
  *northing = (lat_deg < 0 ? 10000000.0 : 0.0) + k0 * A * N;
}

UtmLocalFrame UtmLocalFrame::At(double lat_deg, double lon_deg) {
  UtmLocalFrame f;
  f.zone = UtmZone(lon_deg);
  f.origin_lat_deg = lat_deg;
  f.origin_lon_deg = lon_deg;
  LatLonToUtm(lat_deg, lon_deg, f.zone, &f.origin_easting_m,
              &f.origin_northing_m);
  return f;
}

Eigen::Vector2d UtmLocalFrame::ToLocal(double lat_deg, double lon_deg) const {
  double e, n;
  LatLonToUtm(lat_deg, lon_deg, zone, &e, &n);
  // One false northing for the whole frame: the origin's hemisphere.
  if ((lat_deg < 0) != (origin_lat_deg < 0))
    n += origin_lat_deg < 0 ? 10000000.0 : -10000000.0;
  return Eigen::Vector2d(n - origin_northing_m, e - origin_easting_m);
}

}  // namespace auvslam
