#include "datasets/esri_grid.h"

#include <cmath>

#include "datasets/dataset.h"
#include "datasets/number_format.h"

namespace auvslam {

std::string FormatEsriGrid(const Dem& dem) {
  std::string text = "ncols " + std::to_string(dem.nx) + "\nnrows " +
                     std::to_string(dem.ny) + "\nxllcorner " +
                     FormatDouble(dem.x_ll) + "\nyllcorner " +
                     FormatDouble(dem.y_ll) + "\ncellsize " +
                     FormatDouble(dem.cell) + "\nNODATA_value -9999\n";
  for (int r = 0; r < dem.ny; ++r) {
    for (int c = 0; c < dem.nx; ++c) {
      const double v = dem.z[static_cast<size_t>(r) * dem.nx + c];
      if (c) text += ' ';
      text += std::isfinite(v) ? FormatDouble(v) : std::string("-9999");
    }
    text += '\n';
  }
  return text;
}

Status WriteEsriGrid(const std::string& path, const Dem& dem) {
  return WriteFileAtomically(path, FormatEsriGrid(dem));
}

}  // namespace auvslam
