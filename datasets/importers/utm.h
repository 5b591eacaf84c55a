// Geodetic latitude/longitude (WGS84) to UTM and the importers' local metric
// frame: x north, y east (m) of the UTM grid, relative to an origin fix.
#ifndef AUVSLAM_DATASETS_IMPORTERS_UTM_H_
#define AUVSLAM_DATASETS_IMPORTERS_UTM_H_

#include <Eigen/Core>

namespace auvslam {

// The UTM zone (1..60) of a longitude in degrees.
int UtmZone(double lon_deg);

// Transverse Mercator (UTM, WGS84), Krueger series to n^3: easting,
// northing in metres in `zone`.
void LatLonToUtm(double lat_deg, double lon_deg, int zone, double* easting,
                 double* northing);

// The local frame of an import: UTM (zone of the origin's longitude), x =
// northing - origin northing, y = easting - origin easting.
struct UtmLocalFrame {
  int zone = 0;
  double origin_easting_m = 0, origin_northing_m = 0;
  double origin_lat_deg = 0, origin_lon_deg = 0;

  static UtmLocalFrame At(double lat_deg, double lon_deg);
  // (x north, y east) in metres.
  Eigen::Vector2d ToLocal(double lat_deg, double lon_deg) const;
};

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_UTM_H_
