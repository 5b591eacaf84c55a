// The ESRI ASCII grid writer (map.asc): the header with the lower-left
// corner, NODATA as -9999 and heights in shortest round-trip form. Reading
// grids back is raster_test.cc's (GDAL).
#include "datasets/esri_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace auvslam {
namespace {

TEST(EsriGrid, FormatWritesTheHeaderAndRowsNorthFirst) {
  Dem dem;
  dem.nx = 3;
  dem.ny = 2;
  dem.georeferenced = true;
  dem.x_ll = -12.25;
  dem.y_ll = 1.0 / 3;
  dem.cell = 0.7;
  dem.z = {30,
           std::sqrt(2.0),
           std::numeric_limits<double>::quiet_NaN(),
           -1e-300,
           std::numeric_limits<double>::infinity(),
           4};
  EXPECT_EQ(FormatEsriGrid(dem),
            "ncols 3\nnrows 2\nxllcorner -12.25\nyllcorner "
            "0.3333333333333333\ncellsize 0.7\nNODATA_value -9999\n"
            "30 1.4142135623730951 -9999\n-1e-300 -9999 4\n");
}

}  // namespace
}  // namespace auvslam
