#include "datasets/sim/heightfield.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "datasets/number_format.h"
#include "datasets/random.h"
#include "datasets/raster.h"

namespace auvslam {

HeightField::HeightField(double x0, double y0, double cell, int nx, int ny,
                         std::vector<double> values)
    : x0_(x0),
      y0_(y0),
      cell_(cell),
      nx_(nx),
      ny_(ny),
      values_(std::move(values)) {}

bool HeightField::Contains(double x, double y) const {
  return nx_ >= 2 && ny_ >= 2 && x >= x0_ && y >= y0_ && x <= x1() && y <= y1();
}

double HeightField::MinValue() const {
  return *std::min_element(values_.begin(), values_.end());
}
double HeightField::MaxValue() const {
  return *std::max_element(values_.begin(), values_.end());
}

bool HeightField::Height(double x, double y, double* h) const {
  Eigen::Vector2d g;
  return HeightAndGradient(x, y, h, &g);
}

bool HeightField::HeightAndGradient(double x, double y, double* h,
                                    Eigen::Vector2d* grad) const {
  if (!Contains(x, y)) return false;
  const double fx = (x - x0_) / cell_, fy = (y - y0_) / cell_;
  const int i = std::min(static_cast<int>(fx), nx_ - 2);
  const int j = std::min(static_cast<int>(fy), ny_ - 2);
  const double u = fx - i, v = fy - j;
  const double h00 = node(i, j), h10 = node(i + 1, j), h01 = node(i, j + 1),
               h11 = node(i + 1, j + 1);
  *h = h00 * (1 - u) * (1 - v) + h10 * u * (1 - v) + h01 * (1 - u) * v +
       h11 * u * v;
  (*grad)(0) = ((h10 - h00) * (1 - v) + (h11 - h01) * v) / cell_;
  (*grad)(1) = ((h01 - h00) * (1 - u) + (h11 - h10) * u) / cell_;
  return true;
}

namespace {
// Smallest root of a + b s + c s^2 in [lo, hi], if any.
bool SmallestRoot(double a, double b, double c, double lo, double hi,
                  double* s) {
  const double scale = std::abs(a) + std::abs(b) * hi + std::abs(c) * hi * hi;
  if (std::abs(c) <= 1e-14 * std::max(scale, 1e-300)) {
    if (b == 0) return false;
    const double r = -a / b;
    if (r >= lo && r <= hi) {
      *s = r;
      return true;
    }
    return false;
  }
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return false;
  const double sq = std::sqrt(disc);
  // Numerically stable pair of roots.
  const double q = -0.5 * (b + (b >= 0 ? sq : -sq));
  double r1 = q / c, r2 = q != 0 ? a / q : r1;
  if (r1 > r2) std::swap(r1, r2);
  if (r1 >= lo && r1 <= hi) {
    *s = r1;
    return true;
  }
  if (r2 >= lo && r2 <= hi) {
    *s = r2;
    return true;
  }
  return false;
}
}  // namespace

bool HeightField::RayCast(const Eigen::Vector3d& origin,
                          const Eigen::Vector3d& dir_in, double max_range,
                          double* range) const {
  const double n = dir_in.norm();
  if (n == 0 || nx_ < 2 || ny_ < 2) return false;
  const Eigen::Vector3d d = dir_in / n;
  // Clip the ray's parameter range to the grid's bounding box in x, y.
  double s_lo = 0, s_hi = max_range;
  const double lo[2] = {x0_, y0_}, hi[2] = {x1(), y1()};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d(k)) < 1e-15) {
      if (origin(k) < lo[k] || origin(k) > hi[k]) return false;
    } else {
      double a = (lo[k] - origin(k)) / d(k), b = (hi[k] - origin(k)) / d(k);
      if (a > b) std::swap(a, b);
      s_lo = std::max(s_lo, a);
      s_hi = std::min(s_hi, b);
    }
  }
  if (s_lo > s_hi) return false;
  // Which side of the surface the ray starts on.
  const Eigen::Vector3d p_start = origin + s_lo * d;
  double h_start;
  if (!Height(p_start.x(), p_start.y(), &h_start)) return false;
  if (p_start.z() == h_start) {
    *range = s_lo;
    return true;
  }
  // Cell walk (Amanatides & Woo) over the horizontal projection.
  const double fx = (p_start.x() - x0_) / cell_,
               fy = (p_start.y() - y0_) / cell_;
  int i = std::clamp(static_cast<int>(std::floor(fx)), 0, nx_ - 2);
  int j = std::clamp(static_cast<int>(std::floor(fy)), 0, ny_ - 2);
  const int step_i = d.x() > 0 ? 1 : -1, step_j = d.y() > 0 ? 1 : -1;
  auto next_boundary = [&](int idx, int step, double o, double dk,
                           double base) {
    if (std::abs(dk) < 1e-15) return std::numeric_limits<double>::infinity();
    const double edge = base + cell_ * (step > 0 ? idx + 1 : idx);
    return (edge - o) / dk;
  };
  double t_x = next_boundary(i, step_i, origin.x(), d.x(), x0_);
  double t_y = next_boundary(j, step_j, origin.y(), d.y(), y0_);
  const double dt_x = std::abs(d.x()) < 1e-15
                          ? std::numeric_limits<double>::infinity()
                          : cell_ / std::abs(d.x());
  const double dt_y = std::abs(d.y()) < 1e-15
                          ? std::numeric_limits<double>::infinity()
                          : cell_ / std::abs(d.y());
  double s_in = s_lo;
  while (s_in <= s_hi) {
    const double s_out = std::min({t_x, t_y, s_hi});
    // g(s) = z(s) - h(u(s), v(s)) on this cell's bilinear patch, in s.
    const double h00 = node(i, j), h10 = node(i + 1, j), h01 = node(i, j + 1),
                 h11 = node(i + 1, j + 1);
    const double A = h00, B = h10 - h00, C = h01 - h00,
                 D = h00 - h10 - h01 + h11;
    const double u0 = (origin.x() - (x0_ + i * cell_)) / cell_,
                 du = d.x() / cell_;
    const double v0 = (origin.y() - (y0_ + j * cell_)) / cell_,
                 dv = d.y() / cell_;
    const double c0 = origin.z() - (A + B * u0 + C * v0 + D * u0 * v0);
    const double c1 = d.z() - (B * du + C * dv + D * (u0 * dv + v0 * du));
    const double c2 = -D * du * dv;
    double s;
    if (SmallestRoot(c0, c1, c2, s_in, s_out, &s)) {
      *range = s;
      return true;
    }
    if (s_out >= s_hi) break;
    if (t_x < t_y) {
      i += step_i;
      t_x += dt_x;
    } else {
      j += step_j;
      t_y += dt_y;
    }
    if (i < 0 || j < 0 || i > nx_ - 2 || j > ny_ - 2) break;
    s_in = s_out;
  }
  return false;
}

// ------------------------------------------------------------ DEM loading

namespace {

bool EndsWith(const std::string& s, const std::string& suf) {
  if (s.size() < suf.size()) return false;
  std::string tail = s.substr(s.size() - suf.size());
  std::transform(tail.begin(), tail.end(), tail.begin(), ::tolower);
  return tail == suf;
}

Status LoadCsvMatrix(const std::string& path, Dem* dem) {
  std::ifstream in(path);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::string line;
  long ln = 0;
  dem->z.clear();
  dem->nx = -1;
  dem->ny = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string tok;
    int n = 0;
    while (std::getline(ss, tok, ',')) {
      double v;
      if (!ParseDouble(tok, &v) || !std::isfinite(v))
        return Status::InvalidInput(Where(path, ln) + "column " +
                                    std::to_string(n + 1) +
                                    ": not a finite number: '" + tok + "'");
      dem->z.push_back(v);
      ++n;
    }
    if (dem->nx < 0) dem->nx = n;
    if (n != dem->nx)
      return Status::InvalidInput(Where(path, ln) + "expected " +
                                  std::to_string(dem->nx) + " columns, got " +
                                  std::to_string(n));
    ++dem->ny;
  }
  if (dem->nx < 2 || dem->ny < 2)
    return Status::InvalidInput(path + ": need at least a 2 x 2 matrix");
  return Status::Ok();
}

Status LoadXyz(const std::string& path, Dem* dem) {
  std::ifstream in(path);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::string line;
  long ln = 0;
  std::vector<Eigen::Vector3d> pts;
  while (std::getline(in, line)) {
    ++ln;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string a, b, c, extra;
    ss >> a >> b >> c;
    double v[3];
    const char* names[3] = {"x", "y", "z"};
    const std::string* toks[3] = {&a, &b, &c};
    for (int k = 0; k < 3; ++k) {
      if (!ParseDouble(*toks[k], &v[k]) || !std::isfinite(v[k]))
        return Status::InvalidInput(Where(path, ln, names[k]) +
                                    "not a finite number: '" + *toks[k] + "'");
    }
    if (ss >> extra)
      return Status::InvalidInput(Where(path, ln) +
                                  "expected 3 fields 'x y z'");
    pts.emplace_back(v[0], v[1], v[2]);
  }
  // The lattice: distinct x and y values (rounded to 1e-9 relative).
  std::map<double, int> xs, ys;
  auto key = [](double v) { return std::round(v * 1e6) / 1e6; };
  for (const auto& p : pts) {
    xs[key(p.x())] = 0;
    ys[key(p.y())] = 0;
  }
  int k = 0;
  for (auto& [x, idx] : xs) idx = k++;
  k = 0;
  for (auto& [y, idx] : ys) idx = k++;
  dem->nx = static_cast<int>(xs.size());
  dem->ny = static_cast<int>(ys.size());
  if (dem->nx < 2 || dem->ny < 2 ||
      pts.size() != static_cast<size_t>(dem->nx) * dem->ny) {
    return Status::InvalidInput(
        path + ": points do not form a full regular lattice (" +
        std::to_string(dem->nx) + " x values, " + std::to_string(dem->ny) +
        " y values, " + std::to_string(pts.size()) + " points)");
  }
  dem->z.assign(pts.size(), std::numeric_limits<double>::quiet_NaN());
  for (const auto& p : pts) {
    // Row 0 = largest y (north up, as in ESRI grids).
    const int col = xs[key(p.x())], row = dem->ny - 1 - ys[key(p.y())];
    dem->z[static_cast<size_t>(row) * dem->nx + col] = p.z();
  }
  return Status::Ok();
}

}  // namespace

Status LoadDem(const std::string& path, Dem* dem) {
  if (EndsWith(path, ".csv")) return LoadCsvMatrix(path, dem);
  if (EndsWith(path, ".xyz")) return LoadXyz(path, dem);
  return ReadRaster(path, dem);  // any GDAL raster
}

HeightField ResampleDem(const Dem& dem, double width, double height,
                        double cell, double value_at_min, double value_at_max) {
  // Fill NODATA with the mean of valid values.
  double sum = 0, zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  int count = 0;
  for (double z : dem.z) {
    if (std::isnan(z)) continue;
    sum += z;
    ++count;
    zmin = std::min(zmin, z);
    zmax = std::max(zmax, z);
  }
  const double mean = count ? sum / count : 0.0;
  auto at = [&](int c, int r) {
    c = std::clamp(c, 0, dem.nx - 1);
    r = std::clamp(r, 0, dem.ny - 1);
    const double z = dem.z[static_cast<size_t>(r) * dem.nx + c];
    return std::isnan(z) ? mean : z;
  };
  auto cubic = [](double p0, double p1, double p2, double p3, double t) {
    return p1 + 0.5 * t *
                    (p2 - p0 +
                     t * (2 * p0 - 5 * p1 + 4 * p2 - p3 +
                          t * (3 * (p1 - p2) + p3 - p0)));
  };
  const int nx = static_cast<int>(std::floor(width / cell)) + 1;
  const int ny = static_cast<int>(std::floor(height / cell)) + 1;
  std::vector<double> v(static_cast<size_t>(nx) * ny);
  const double span = zmax > zmin ? zmax - zmin : 1.0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double fc =
          (nx > 1 ? static_cast<double>(i) / (nx - 1) : 0) * (dem.nx - 1);
      const double fr =
          (ny > 1 ? static_cast<double>(j) / (ny - 1) : 0) * (dem.ny - 1);
      const int c = std::min(static_cast<int>(fc), dem.nx - 2),
                r = std::min(static_cast<int>(fr), dem.ny - 2);
      const double tc = fc - c, tr = fr - r;
      double rows[4];
      for (int k = -1; k <= 2; ++k)
        rows[k + 1] = cubic(at(c - 1, r + k), at(c, r + k), at(c + 1, r + k),
                            at(c + 2, r + k), tc);
      const double z = cubic(rows[0], rows[1], rows[2], rows[3], tr);
      const double f = (z - zmin) / span;
      v[static_cast<size_t>(j) * nx + i] =
          value_at_min + f * (value_at_max - value_at_min);
    }
  }
  return HeightField(0.0, 0.0, cell, nx, ny, std::move(v));
}

void AddFractalDetail(uint64_t seed, double amplitude, double wavelength,
                      int octaves, HeightField* field) {
  if (amplitude == 0 || octaves <= 0) return;
  for (int o = 0; o < octaves; ++o) {
    const double wl = wavelength / std::pow(2.0, o),
                 amp = amplitude / std::pow(2.0, o);
    const int lx =
        static_cast<int>(std::ceil((field->x1() - field->x0()) / wl)) + 2;
    const int ly =
        static_cast<int>(std::ceil((field->y1() - field->y0()) / wl)) + 2;
    Rng rng = Rng::Substream(seed, static_cast<uint64_t>(o));
    std::vector<double> lattice(static_cast<size_t>(lx) * ly);
    for (double& l : lattice) l = rng.Uniform(-1.0, 1.0);
    auto lat = [&](int a, int b) {
      return lattice[static_cast<size_t>(b) * lx + a];
    };
    for (int j = 0; j < field->ny(); ++j) {
      for (int i = 0; i < field->nx(); ++i) {
        const double fx = i * field->cell() / wl, fy = j * field->cell() / wl;
        const int a = static_cast<int>(fx), b = static_cast<int>(fy);
        double u = fx - a, w = fy - b;
        u = u * u * (3 - 2 * u);  // smoothstep
        w = w * w * (3 - 2 * w);
        const double n =
            lat(a, b) * (1 - u) * (1 - w) + lat(a + 1, b) * u * (1 - w) +
            lat(a, b + 1) * (1 - u) * w + lat(a + 1, b + 1) * u * w;
        field->node(i, j) += amp * n;
      }
    }
  }
}

void AddPockmarks(uint64_t seed, int count, double diameter_m, double depth_m,
                  HeightField* field) {
  if (count <= 0 || diameter_m <= 0 || depth_m == 0) return;
  Rng rng(seed);
  const double radius = diameter_m / 2;
  for (int k = 0; k < count; ++k) {
    const double cx = rng.Uniform(field->x0(), field->x1());
    const double cy = rng.Uniform(field->y0(), field->y1());
    // The node index range [lo, hi] within `radius` of c along one axis.
    auto span = [&](double c, double origin, int n, int* lo, int* hi) {
      *lo = std::max(0, static_cast<int>(
                            std::floor((c - radius - origin) / field->cell())));
      *hi = std::min(n - 1, static_cast<int>(std::ceil((c + radius - origin) /
                                                       field->cell())));
    };
    int i0, i1, j0, j1;
    span(cx, field->x0(), field->nx(), &i0, &i1);
    span(cy, field->y0(), field->ny(), &j0, &j1);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const double r = std::hypot(field->x0() + i * field->cell() - cx,
                                    field->y0() + j * field->cell() - cy);
        if (r < radius)
          field->node(i, j) +=
              depth_m * 0.5 * (1 + std::cos(M_PI * r / radius));
      }
    }
  }
}

}  // namespace auvslam
