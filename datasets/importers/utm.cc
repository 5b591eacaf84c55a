#include "datasets/importers/utm.h"

#include <GeographicLib/UTMUPS.hpp>
#include <cmath>
#include <limits>

#include "datasets/number_format.h"

namespace auvslam {

using GeographicLib::UTMUPS;

int UtmZone(double lat_deg, double lon_deg) {
  try {
    return UTMUPS::StandardZone(lat_deg, lon_deg);
  } catch (const GeographicLib::GeographicErr&) {
    return -1;
  }
}

bool LatLonToUtm(double lat_deg, double lon_deg, int zone, bool north,
                 double* easting, double* northing) {
  *easting = *northing = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg)) return false;
  try {
    int z;
    bool np;
    double x, y;
    UTMUPS::Forward(lat_deg, lon_deg, z, np, x, y, zone);
    // The point's own hemisphere may differ from the frame's (a survey
    // across the equator): the same grid with the frame's false northing.
    if (np != north) UTMUPS::Transfer(z, np, x, y, zone, north, x, y, z);
    *easting = x;
    *northing = y;
    return true;
  } catch (const GeographicLib::GeographicErr&) {
    return false;
  }
}

bool UtmLocalFrame::At(double lat_deg, double lon_deg, UtmLocalFrame* f) {
  f->origin_lat_deg = lat_deg;
  f->origin_lon_deg = lon_deg;
  f->north = lat_deg >= 0;
  f->zone = UtmZone(lat_deg, lon_deg);
  return f->zone >= 0 &&
         LatLonToUtm(lat_deg, lon_deg, f->zone, f->north, &f->origin_easting_m,
                     &f->origin_northing_m);
}

Eigen::Vector2d UtmLocalFrame::ToLocal(double lat_deg, double lon_deg) const {
  double e, n;
  LatLonToUtm(lat_deg, lon_deg, zone, north, &e, &n);
  return Eigen::Vector2d(n - origin_northing_m, e - origin_easting_m);
}

void UtmLocalFrame::Describe(
    std::map<std::string, std::string>* metadata) const {
  auto& m = *metadata;
  m["utm_zone"] = std::to_string(zone);
  m["utm_hemisphere"] = north ? "north" : "south";
  m["utm_origin_easting_m"] = FormatDouble(origin_easting_m);
  m["utm_origin_northing_m"] = FormatDouble(origin_northing_m);
  m["origin_lat_deg"] = FormatDouble(origin_lat_deg);
  m["origin_lon_deg"] = FormatDouble(origin_lon_deg);
  m["datum"] = "WGS84";
}

}  // namespace auvslam
