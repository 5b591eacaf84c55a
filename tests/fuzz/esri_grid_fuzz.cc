// Fuzz target: ESRI ASCII grids through ReadRaster (datasets/raster.h:
// terrains, prior maps, a run's map.asc read back). GDAL's AAIGrid driver
// is not instrumented, so coverage comes from the wrapper's checks (the
// data section's count and numbers, the size limit, the geotransform); the
// corpus keeps the header cases that once crashed or allocated without
// bound. An accepted grid has nx * ny heights, and written and read again
// it keeps its size, heights and cell, and its corner to GDAL's rounding.
#include <cmath>

#include "datasets/esri_grid.h"
#include "datasets/raster.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  Dem dem;
  std::string dir;
  if (!fuzz::ReadInput(
          "esri", "map.asc", data, size,
          [&](const std::string& p) { return ReadRaster(p, &dem); }, &dir))
    return 0;
  fuzz::Require(dem.nx > 1 && dem.ny > 1 &&
                    dem.z.size() == static_cast<size_t>(dem.nx) * dem.ny,
                "the grid's size does not match its heights");
  const std::string again =
      fuzz::WriteText(dir, "again.asc", FormatEsriGrid(dem));
  Dem dem2;
  const Status s2 = ReadRaster(again, &dem2);
  fuzz::Require(s2.ok(), "the written grid is refused: " + s2.message());
  bool same = dem2.nx == dem.nx && dem2.ny == dem.ny && dem2.cell == dem.cell &&
              dem2.x_ll == dem.x_ll &&
              std::fabs(dem2.y_ll - dem.y_ll) <=
                  1e-12 * (1 + std::fabs(dem.y_ll) + dem.ny * dem.cell);
  // A height of -9999 in a grid without that NODATA_value is written as
  // map.asc's NODATA, and reads back as NaN.
  for (size_t k = 0; same && k < dem.z.size(); ++k)
    same = std::isnan(dem.z[k]) || dem.z[k] == -9999 ? std::isnan(dem2.z[k])
                                                     : dem2.z[k] == dem.z[k];
  fuzz::Require(same, "the grid changes when written and read again");
  return 0;
}
