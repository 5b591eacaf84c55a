// A regular-grid height field z = h(x, y) with bilinear interpolation and
// exact ray casting against the bilinear surface: the seabed (z = depth,
// positive down) of bathy-survey and the ice keel (z = draft) of iceberg.
// Also the terrain loaders (CSV matrix, XYZ, and GDAL rasters through
// datasets/raster.h) and fractal detail.
#ifndef AUVSLAM_DATASETS_SIM_HEIGHTFIELD_H_
#define AUVSLAM_DATASETS_SIM_HEIGHTFIELD_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/esri_grid.h"
#include "datasets/status.h"

namespace auvslam {

class HeightField {
 public:
  HeightField() = default;
  // nx * ny nodes; node (i, j) at (x0 + i*cell, y0 + j*cell); values
  // row-major by j (values[j * nx + i]).
  HeightField(double x0_m, double y0_m, double cell_m, int nx, int ny,
              std::vector<double> values);

  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double cell() const { return cell_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double x1() const { return x0_ + cell_ * (nx_ - 1); }
  double y1() const { return y0_ + cell_ * (ny_ - 1); }
  double node(int i, int j) const {
    return values_[static_cast<size_t>(j) * nx_ + i];
  }
  double& node(int i, int j) {
    return values_[static_cast<size_t>(j) * nx_ + i];
  }
  const std::vector<double>& values() const { return values_; }
  bool Contains(double x, double y) const;
  double MinValue() const;
  double MaxValue() const;

  // Bilinear height; false outside the grid.
  bool Height(double x, double y, double* h) const;
  // Height and gradient (dh/dx, dh/dy) of the bilinear patch.
  bool HeightAndGradient(double x, double y, double* h,
                         Eigen::Vector2d* grad) const;

  // First intersection of the ray origin + s*dir (dir need not be unit;
  // s >= 0) with the bilinear surface, by walking the cells the ray's
  // horizontal projection crosses and solving the per-cell quadratic exactly.
  // Returns the distance along the unit direction, or false if the ray
  // leaves the grid or passes max_range_m without crossing the surface.
  bool RayCast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
               double max_range_m, double* range_m) const;

 private:
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<double> values_;
};

// Reads a CSV matrix of heights (.csv), an XYZ point list on a regular
// lattice (.xyz: "x y z" lines, '#' comments) or, any other name, a raster
// through GDAL (ReadRaster: GeoTIFF, BAG, ESRI ASCII grid, NetCDF, ...).
Status LoadDem(const std::string& path, Dem* dem);

// Resamples `dem` onto a grid covering [0, width] x [0, height] with
// `cell_m` spacing by bicubic (Catmull-Rom) interpolation, stretching the DEM
// extent onto the area (file column -> x, row -> y), and maps heights
// linearly so that the DEM's range becomes [value_at_min, value_at_max]
// (e.g. seabed depth: highest ground = shallowest). NODATA becomes the mean.
HeightField ResampleDem(const Dem& dem, double width_m, double height_m,
                        double cell_m, double value_at_min,
                        double value_at_max);

// Adds seeded fractal (fBm value-noise) detail: `octaves` octaves, the first
// with wavelength `wavelength_m` and amplitude `amplitude_m`, each next one
// half the wavelength and half the amplitude.
void AddFractalDetail(uint64_t seed, double amplitude_m, double wavelength_m,
                      int octaves, HeightField* field);

// Deepens the field by `count` seeded bowl-shaped pockmarks: at distance r
// from a centre drawn uniformly over the field, the depth grows by
// depth_m * (1 + cos(pi r / R)) / 2 for r < R = diameter_m / 2 (a smooth
// bowl, deepest at the centre, flush with the seabed at its rim). Values are
// depths (positive down), so a pockmark adds.
void AddPockmarks(uint64_t seed, int count, double diameter_m, double depth_m,
                  HeightField* field);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_SIM_HEIGHTFIELD_H_
