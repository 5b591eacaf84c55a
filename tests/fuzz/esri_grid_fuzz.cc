// Fuzz target: ESRI ASCII grids (ReadEsriGrid: terrains, prior maps, a
// run's map.asc). An accepted grid has nx * ny heights, and written and
// read again it is written to the same text.
#include "datasets/esri_grid.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  Dem dem;
  std::string dir;
  if (!fuzz::ReadInput(
          "esri", "map.asc", data, size,
          [&](const std::string& p) { return ReadEsriGrid(p, &dem); }, &dir))
    return 0;
  fuzz::Require(dem.nx > 0 && dem.ny > 0 &&
                    dem.z.size() == static_cast<size_t>(dem.nx) * dem.ny,
                "the grid's size does not match its heights");
  const std::string text = FormatEsriGrid(dem);
  const std::string again = fuzz::WriteText(dir, "again.asc", text);
  Dem dem2;
  const Status s2 = ReadEsriGrid(again, &dem2);
  fuzz::Require(s2.ok(), "the written grid is refused: " + s2.message());
  fuzz::Require(FormatEsriGrid(dem2) == text,
                "the grid changes when written and read again");
  return 0;
}
