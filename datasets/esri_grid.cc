#include "datasets/esri_grid.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "datasets/dataset.h"
#include "datasets/number_format.h"

namespace auvslam {

Status ReadEsriGrid(const std::string& path, Dem* dem) {
  std::ifstream in(path);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::string line;
  long ln = 0;
  int ncols = -1, nrows = -1;
  double nodata = std::numeric_limits<double>::quiet_NaN();
  bool has_nodata = false;
  double xll = 0, yll = 0, cellsize = 1;
  bool xcenter = false, ycenter = false;
  int georef = 0;
  // Header lines "key value".
  std::streampos data_start;
  while (true) {
    data_start = in.tellg();
    if (!std::getline(in, line)) break;
    ++ln;
    std::istringstream ss(line);
    std::string key, val;
    ss >> key >> val;
    if (key.empty()) continue;
    std::string k = key;
    std::transform(k.begin(), k.end(), k.begin(), ::tolower);
    const bool is_header = k == "ncols" || k == "nrows" || k == "xllcorner" ||
                           k == "yllcorner" || k == "xllcenter" ||
                           k == "yllcenter" || k == "cellsize" ||
                           k == "nodata_value" || k == "dx" || k == "dy";
    if (!is_header) {
      --ln;
      in.seekg(data_start);
      break;
    }
    double v;
    if (!ParseDouble(val, &v))
      return Status::InvalidInput(Where(path, ln, key) + "not a number: '" +
                                  val + "'");
    if ((k == "ncols" && !DoubleToInt(v, &ncols)) ||
        (k == "nrows" && !DoubleToInt(v, &nrows)))
      return Status::InvalidInput(Where(path, ln, key) + "not an integer: '" +
                                  val + "'");
    if (k == "xllcorner" || k == "xllcenter")
      xll = v, xcenter = k == "xllcenter", ++georef;
    if (k == "yllcorner" || k == "yllcenter")
      yll = v, ycenter = k == "yllcenter", ++georef;
    if (k == "cellsize") cellsize = v, ++georef;
    if (k == "nodata_value") {
      nodata = v;
      has_nodata = true;
    }
  }
  if (ncols < 2 || nrows < 2)
    return Status::InvalidInput(path +
                                ": ESRI grid needs ncols and nrows >= 2");
  dem->nx = ncols;
  dem->ny = nrows;
  dem->georeferenced = georef == 3 && cellsize > 0;
  dem->cell = cellsize;
  dem->x_ll = xcenter ? xll - cellsize / 2 : xll;
  dem->y_ll = ycenter ? yll - cellsize / 2 : yll;
  dem->z.clear();
  // The header's size is only a claim until the heights are read: reserve
  // at most 2^22 of them (a header naming 10^10 cells must not allocate).
  dem->z.reserve(std::min(static_cast<size_t>(ncols) * nrows, size_t{1} << 22));
  while (std::getline(in, line)) {
    ++ln;
    std::istringstream ss(line);
    std::string tok;
    int col = 0;
    while (ss >> tok) {
      double v;
      if (!ParseDouble(tok, &v) || !std::isfinite(v))
        return Status::InvalidInput(Where(path, ln) + "column " +
                                    std::to_string(col + 1) +
                                    ": not a finite number: '" + tok + "'");
      if (has_nodata && v == nodata)
        v = std::numeric_limits<double>::quiet_NaN();
      dem->z.push_back(v);
      ++col;
    }
  }
  if (dem->z.size() != static_cast<size_t>(ncols) * nrows) {
    return Status::InvalidInput(
        path + ": expected " +
        std::to_string(static_cast<long long>(ncols) * nrows) +
        " values (ncols x nrows), got " + std::to_string(dem->z.size()));
  }
  return Status::Ok();
}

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
