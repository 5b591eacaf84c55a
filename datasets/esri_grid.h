// ESRI ASCII grids (.asc): the header lines `ncols`, `nrows`, `xllcorner`,
// `yllcorner`, `cellsize`, `NODATA_value`, then nrows rows of ncols heights,
// the northernmost row first: the format of a run's map.asc (CONTRACTS.md).
// Reading them (and every other raster format) is datasets/raster.h's.
#ifndef AUVSLAM_DATASETS_ESRI_GRID_H_
#define AUVSLAM_DATASETS_ESRI_GRID_H_

#include <string>
#include <vector>

#include "datasets/status.h"

namespace auvslam {

// A digital elevation model as a file holds it: a grid of heights in metres
// (the sign convention of the file: terrain heights positive up, a run's
// bathymetric map depths positive down), spacing in file units. The result
// of ReadRaster (datasets/raster.h) and of datasets/sim/heightfield.h's CSV
// and XYZ loaders.
struct Dem {
  int nx = 0, ny = 0;     // columns, rows; row 0 is the first row of the file
  std::vector<double> z;  // row-major, NaN for NODATA
  // Rasters with a geotransform (ESRI grids: xllcorner/yllcorner or
  // xllcenter/yllcenter, and cellsize): the lower-left corner of the grid
  // and the cell size, so that file row r, column c is centred at
  // (x_ll + (c + 0.5) cell, y_ll + (ny - 1 - r + 0.5) cell).
  bool georeferenced = false;
  double x_ll = 0, y_ll = 0, cell = 1;
  // ReadRaster only: whether the raster names a coordinate reference
  // system, its EPSG code where GDAL identifies one (0: none or not
  // identified), and band 1's description (a BAG's is "elevation").
  bool has_crs = false;
  int epsg = 0;
  std::string band_description;
};

// The grid as ESRI ASCII text with the lower-left corner and cell size of
// `dem` (xllcorner, yllcorner, cellsize); NaN and infinite cells are written
// as NODATA (-9999), finite values in the shortest form that reads back to
// the same bits.
std::string FormatEsriGrid(const Dem& dem);
// FormatEsriGrid(dem) written to `path` atomically.
Status WriteEsriGrid(const std::string& path, const Dem& dem);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_ESRI_GRID_H_
