// Geodetic latitude/longitude (WGS84) to UTM/UPS through GeographicLib
// (Karney 2011, transverse Mercator to a few nanometres), and the
// importers' local metric frame: x north, y east (m) of the grid, relative
// to an origin fix.
#ifndef AUVSLAM_DATASETS_IMPORTERS_UTM_H_
#define AUVSLAM_DATASETS_IMPORTERS_UTM_H_

#include <Eigen/Core>
#include <map>
#include <string>

#include "datasets/status.h"

namespace auvslam {

// The standard UTM/UPS zone of a point: 1..60 (with the Norway and Svalbard
// exceptions), 0 for UPS (north of 84 deg N, south of 80 deg S).
int UtmZone(double lat_deg, double lon_deg);

// Easting and northing (m) of a point in `zone` (forced; 0 is UPS) with the
// false northing of hemisphere `north`. False (outputs NaN) when the point
// cannot be expressed there (a latitude beyond +-90 deg, a longitude too far
// from the zone's central meridian).
bool LatLonToUtm(double lat_deg, double lon_deg, int zone, bool north,
                 double* easting, double* northing);

// The local frame of an import: the grid zone and hemisphere of the origin
// fix, x = northing - origin northing, y = easting - origin easting; the
// manifest records the origin (latitude, longitude, datum WGS84) and grid.
struct UtmLocalFrame {
  int zone = 0;
  bool north = true;
  double origin_easting_m = 0, origin_northing_m = 0;
  double origin_lat_deg = 0, origin_lon_deg = 0;

  // False when the origin is not a geodetic position.
  static bool At(double lat_deg, double lon_deg, UtmLocalFrame* frame);
  // (x north, y east) in metres; NaN where LatLonToUtm is false.
  Eigen::Vector2d ToLocal(double lat_deg, double lon_deg) const;
  // The frame in a manifest's metadata: utm_zone, utm_hemisphere,
  // utm_origin_easting_m, utm_origin_northing_m, origin_lat_deg,
  // origin_lon_deg and datum.
  void Describe(std::map<std::string, std::string>* metadata) const;
  // The frame Describe wrote, read back from `metadata` (utm_zone,
  // utm_hemisphere, utm_origin_easting_m, utm_origin_northing_m, datum
  // WGS84): *present false when there is no utm_zone; a field missing or
  // malformed is an error naming `file` and the field.
  static Status FromMetadata(const std::map<std::string, std::string>& metadata,
                             const std::string& file, bool* present,
                             UtmLocalFrame* frame);
  // The EPSG code of the grid: WGS 84 / UTM zone N north (326NN) or south
  // (327NN), UPS north (32661) or south (32761) for zone 0.
  int Epsg() const;
};

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_UTM_H_
