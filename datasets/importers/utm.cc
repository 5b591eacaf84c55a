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

Status UtmLocalFrame::FromMetadata(
    const std::map<std::string, std::string>& metadata, const std::string& file,
    bool* present, UtmLocalFrame* f) {
  *present = metadata.count("utm_zone") > 0;
  if (!*present) return Status::Ok();
  auto field = [&](const std::string& key, std::string* value) {
    const auto it = metadata.find(key);
    if (it == metadata.end())
      return Status::InvalidInput(file + ": metadata '" + key +
                                  "': missing (the dataset has a utm_zone)");
    *value = it->second;
    return Status::Ok();
  };
  auto bad = [&](const std::string& key, const std::string& value,
                 const std::string& expected) {
    return Status::InvalidInput(file + ": metadata '" + key + "': expected " +
                                expected + ", got '" + value + "'");
  };
  std::string zone, hemisphere, easting, northing, datum;
  for (auto [key, value] : {std::pair{"utm_zone", &zone},
                            {"utm_hemisphere", &hemisphere},
                            {"utm_origin_easting_m", &easting},
                            {"utm_origin_northing_m", &northing},
                            {"datum", &datum}})
    if (Status s = field(key, value); !s.ok()) return s;
  double v;
  if (!ParseDouble(zone, &v) || !DoubleToInt(v, &f->zone) || f->zone < 0 ||
      f->zone > 60)
    return bad("utm_zone", zone, "an integer 0 (UPS) to 60");
  if (hemisphere != "north" && hemisphere != "south")
    return bad("utm_hemisphere", hemisphere, "north or south");
  f->north = hemisphere == "north";
  if (!ParseDouble(easting, &f->origin_easting_m) ||
      !std::isfinite(f->origin_easting_m))
    return bad("utm_origin_easting_m", easting, "a finite number");
  if (!ParseDouble(northing, &f->origin_northing_m) ||
      !std::isfinite(f->origin_northing_m))
    return bad("utm_origin_northing_m", northing, "a finite number");
  if (datum != "WGS84") return bad("datum", datum, "WGS84");
  const auto lat = metadata.find("origin_lat_deg"),
             lon = metadata.find("origin_lon_deg");
  f->origin_lat_deg = f->origin_lon_deg =
      std::numeric_limits<double>::quiet_NaN();
  if (lat != metadata.end()) ParseDouble(lat->second, &f->origin_lat_deg);
  if (lon != metadata.end()) ParseDouble(lon->second, &f->origin_lon_deg);
  return Status::Ok();
}

int UtmLocalFrame::Epsg() const {
  if (zone == 0) return north ? 32661 : 32761;
  return (north ? 32600 : 32700) + zone;
}

}  // namespace auvslam
