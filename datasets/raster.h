// Rasters through GDAL: terrain DEMs and prior maps from any raster GDAL
// reads (GeoTIFF, BAG, ESRI ASCII grid, NetCDF, ...), and a run's maps
// written as GeoTIFF (CONTRACTS.md: map.tif). The only file that includes
// GDAL's headers.
#ifndef AUVSLAM_DATASETS_RASTER_H_
#define AUVSLAM_DATASETS_RASTER_H_

#include <string>
#include <vector>

#include "datasets/esri_grid.h"
#include "datasets/status.h"

namespace auvslam {

// Reads band 1 of any GDAL raster into `dem`: row 0 the northernmost row
// (a south-up raster is flipped), NODATA and NaN cells as NaN, and, when the
// raster has a geotransform (GDAL's default (0, 1, 0, 0, 0, 1) counts as
// none), the lower-left corner and cell size (georeferenced; to the
// rounding of GDAL's geotransform, which holds the upper-left corner). Refused,
// naming the file: a file GDAL cannot open as a raster, no band, a complex
// band, fewer than 2 x 2 or more than kMaxRasterCells cells, a rotated
// geotransform, non-square or mirrored cells, an infinite height, a read error.
// ESRI ASCII grids are read as Float64, and their data section is checked first
// (GDAL's AAIGrid driver reads a short or non-numeric data section as zeros):
// the count of heights and each height, naming the line and column.
Status ReadRaster(const std::string& path, Dem* dem);
// 2^26 cells (512 MB of heights): a header's size is only a claim.
inline constexpr long long kMaxRasterCells = 1LL << 26;

// A north-up raster to write: nx columns (east) by ny rows (north down),
// the upper-left corner at (west_m, north_m) of the CRS (or of a local
// east/north frame when `epsg` is 0), square cells of cell_m.
struct GeoRaster {
  struct Band {
    std::string description;     // GDAL band description, e.g. "depth_m"
    std::string unit;            // GDAL unit type ("m"; empty: none)
    std::vector<double> values;  // row-major from the north row; NaN: nodata
  };
  int nx = 0, ny = 0;
  double west_m = 0, north_m = 0, cell_m = 1;
  int epsg = 0;  // 0: no CRS
  std::vector<Band> bands;
};
// The NODATA value of written GeoTIFFs, as in map.asc.
inline constexpr double kGeoTiffNodata = -9999;

// Writes `raster` as a Float64 GeoTIFF (DEFLATE, band descriptions and units
// in the file, NODATA kGeoTiffNodata, no sidecar files), atomically: a
// temporary file in the same folder, then renamed.
Status WriteGeoTiff(const std::string& path, const GeoRaster& raster);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_RASTER_H_
