#include "datasets/raster.h"

#include <gdal.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>

#include "datasets/dataset.h"
#include "datasets/number_format.h"

namespace auvslam {
namespace {

// GDAL's drivers registered once; its messages kept off stderr (they come
// back in the Status) and no .aux.xml sidecar written beside any file, for
// the life of the object, on this thread.
class GdalScope {
 public:
  GdalScope() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLSetThreadLocalConfigOption("GDAL_PAM_ENABLED", "NO");
    CPLErrorReset();
  }
  ~GdalScope() {
    CPLSetThreadLocalConfigOption("GDAL_PAM_ENABLED", nullptr);
    CPLPopErrorHandler();
  }
  GdalScope(const GdalScope&) = delete;
  GdalScope& operator=(const GdalScope&) = delete;
  // GDAL's last error message, as " (message)", or empty.
  static std::string LastError() {
    const std::string m = CPLGetLastErrorMsg();
    return m.empty() ? std::string() : " (" + m + ")";
  }
};

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

// The data section of an ESRI ASCII grid of nx x ny heights: after the
// header's "key value" lines, exactly nx * ny finite numbers.
Status CheckEsriGridData(const std::string& path, int nx, int ny) {
  std::ifstream in(path);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::string line;
  long ln = 0;
  long long count = 0;
  const long long expected = static_cast<long long>(nx) * ny;
  bool header = true;
  while (std::getline(in, line)) {
    ++ln;
    std::istringstream ss(line);
    std::string tok;
    if (header) {
      std::istringstream peek(line);
      std::string first;
      peek >> first;
      double v;
      if (first.empty() || !ParseDouble(first, &v)) continue;  // a header key
      header = false;
    }
    int col = 0;
    while (ss >> tok) {
      ++col;
      double v;
      if (!ParseDouble(tok, &v) || !std::isfinite(v))
        return Status::InvalidInput(Where(path, ln) + "column " +
                                    std::to_string(col) +
                                    ": not a finite number: '" + tok + "'");
      if (++count > expected) break;
    }
    if (count > expected) break;
  }
  if (count != expected)
    return Status::InvalidInput(
        path + ": expected " + std::to_string(expected) +
        " values (ncols x nrows), got " +
        (count > expected ? "more" : std::to_string(count)));
  return Status::Ok();
}

// Opens `path` as a raster; ESRI ASCII grids again with their heights as
// Float64 (GDAL's AAIGrid driver would read them as Float32 or Int32).
Status OpenRaster(const std::string& path, DatasetPtr* ds) {
  ds->reset(static_cast<GDALDataset*>(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr,
                 nullptr, nullptr)));
  std::error_code ec;  // GDAL names like NETCDF:"file.nc":var are no files
  if (!*ds && !std::filesystem::exists(path, ec))
    return Status::InvalidInput(path + ": cannot open file");
  if (!*ds)
    return Status::InvalidInput(path + ": not a raster GDAL can read" +
                                GdalScope::LastError());
  if (std::string((*ds)->GetDriver()->GetDescription()) != "AAIGrid")
    return Status::Ok();
  ds->reset();
  const char* const drivers[] = {"AAIGrid", nullptr};
  const char* const options[] = {"DATATYPE=Float64", nullptr};
  ds->reset(static_cast<GDALDataset*>(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, drivers,
                 options, nullptr)));
  if (!*ds)
    return Status::InvalidInput(path + ": not a raster GDAL can read" +
                                GdalScope::LastError());
  return CheckEsriGridData(path, (*ds)->GetRasterXSize(),
                           (*ds)->GetRasterYSize());
}

// The geotransform of `ds` as Dem's corner and cell (if it has one).
Status ReadGeoreference(const std::string& path, GDALDataset& ds, Dem* dem) {
  double gt[6];
  dem->georeferenced = false;
  dem->x_ll = dem->y_ll = 0;
  dem->cell = 1;
  if (ds.GetGeoTransform(gt) != CE_None) return Status::Ok();
  CPLErrorReset();  // a missing geotransform is not an error
  // GDAL's default (0, 1, 0, 0, 0, 1) when a file has none: pixel units.
  if (gt[0] == 0 && gt[1] == 1 && gt[2] == 0 && gt[3] == 0 && gt[4] == 0 &&
      gt[5] == 1)
    return Status::Ok();
  if (gt[2] != 0 || gt[4] != 0)
    return Status::InvalidInput(path + ": rotated geotransform (row rotation " +
                                FormatDouble(gt[2]) + ", column rotation " +
                                FormatDouble(gt[4]) +
                                "): only north-up rasters are read");
  if (!(gt[1] > 0) || !std::isfinite(gt[1]) || !std::isfinite(gt[0]) ||
      !std::isfinite(gt[3]))
    return Status::InvalidInput(path + ": pixel width " + FormatDouble(gt[1]) +
                                ": needs a positive finite cell width");
  if (std::fabs(gt[5]) != gt[1])
    return Status::InvalidInput(
        path + ": non-square cells (" + FormatDouble(gt[1]) + " x " +
        FormatDouble(std::fabs(gt[5])) + "): needs one cell size");
  dem->georeferenced = true;
  dem->cell = gt[1];
  dem->x_ll = gt[0];
  // North-up: gt[3] is the top edge; south-up (gt[5] > 0) the bottom edge.
  dem->y_ll = gt[5] < 0 ? gt[3] + dem->ny * gt[5] : gt[3];
  return Status::Ok();
}

// The raster's CRS: present or not, and its EPSG code if GDAL knows it.
void ReadCrs(GDALDataset& ds, Dem* dem) {
  dem->has_crs = false;
  dem->epsg = 0;
  const OGRSpatialReference* srs = ds.GetSpatialRef();
  if (!srs || srs->IsEmpty()) return;
  dem->has_crs = true;
  OGRSpatialReference id(*srs);
  // A compound CRS (a BAG's: the UTM grid + a vertical datum): its
  // horizontal part places the cells.
  if (id.IsCompound()) id.StripVertical();
  if (!id.GetAuthorityCode(nullptr)) id.AutoIdentifyEPSG();
  const char* name = id.GetAuthorityName(nullptr);
  const char* code = id.GetAuthorityCode(nullptr);
  if (name && code && std::string(name) == "EPSG") dem->epsg = std::atoi(code);
  CPLErrorReset();  // an unidentified CRS is not an error here
}

}  // namespace

Status ReadRaster(const std::string& path, Dem* dem) {
  GdalScope gdal;
  DatasetPtr ds;
  if (Status s = OpenRaster(path, &ds); !s.ok()) return s;
  if (ds->GetRasterCount() < 1) {
    // A container (NetCDF, HDF5) of several rasters: name the first.
    const char* sub = ds->GetMetadataItem("SUBDATASET_1_NAME", "SUBDATASETS");
    return Status::InvalidInput(
        path + ": raster has no band" +
        (sub ? std::string(" (it holds subdatasets: give one, e.g. ") + sub +
                   ")"
             : std::string()));
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (GDALDataTypeIsComplex(band->GetRasterDataType()))
    return Status::InvalidInput(path + ": band 1 is complex (" +
                                GDALGetDataTypeName(band->GetRasterDataType()) +
                                "): needs real heights");
  const int nx = ds->GetRasterXSize(), ny = ds->GetRasterYSize();
  if (nx < 2 || ny < 2)
    return Status::InvalidInput(path + ": raster of " + std::to_string(nx) +
                                " x " + std::to_string(ny) +
                                " cells: needs at least 2 x 2");
  if (static_cast<long long>(nx) * ny > kMaxRasterCells)
    return Status::InvalidInput(path + ": raster of " + std::to_string(nx) +
                                " x " + std::to_string(ny) +
                                " cells: more than " +
                                std::to_string(kMaxRasterCells) + " cells");
  dem->nx = nx;
  dem->ny = ny;
  if (Status s = ReadGeoreference(path, *ds, dem); !s.ok()) return s;
  ReadCrs(*ds, dem);
  dem->band_description = band->GetDescription();
  std::vector<double> z(static_cast<size_t>(nx) * ny);
  if (band->RasterIO(GF_Read, 0, 0, nx, ny, z.data(), nx, ny, GDT_Float64, 0, 0,
                     nullptr) != CE_None)
    return Status::InvalidInput(path + ": cannot read band 1" +
                                GdalScope::LastError());
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  for (size_t k = 0; k < z.size(); ++k) {
    if (std::isinf(z[k]))
      return Status::InvalidInput(path + ": row " + std::to_string(k / nx + 1) +
                                  ", column " + std::to_string(k % nx + 1) +
                                  ": infinite height");
    if (has_nodata && z[k] == nodata)
      z[k] = std::numeric_limits<double>::quiet_NaN();
  }
  double gt[6];
  if (dem->georeferenced && ds->GetGeoTransform(gt) == CE_None && gt[5] > 0)
    for (int r = 0; r < ny / 2; ++r)  // south-up: row 0 must be the north
      std::swap_ranges(z.begin() + static_cast<size_t>(r) * nx,
                       z.begin() + static_cast<size_t>(r + 1) * nx,
                       z.begin() + static_cast<size_t>(ny - 1 - r) * nx);
  dem->z = std::move(z);
  return Status::Ok();
}

Status WriteGeoTiff(const std::string& path, const GeoRaster& r) {
  if (r.nx < 1 || r.ny < 1 || r.bands.empty())
    return Status::RunFailed(path + ": empty raster");
  for (const GeoRaster::Band& b : r.bands)
    if (b.values.size() != static_cast<size_t>(r.nx) * r.ny)
      return Status::RunFailed(path + ": band '" + b.description + "' has " +
                               std::to_string(b.values.size()) + " values");
  GdalScope gdal;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!driver) return Status::RunFailed(path + ": GDAL has no GTiff driver");
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + ".tif";
  const char* const options[] = {"COMPRESS=DEFLATE", "PREDICTOR=3", nullptr};
  auto fail = [&](const std::string& what) {
    std::remove(tmp.c_str());
    return Status::RunFailed(path + ": " + what + GdalScope::LastError());
  };
  {
    DatasetPtr ds(driver->Create(tmp.c_str(), r.nx, r.ny,
                                 static_cast<int>(r.bands.size()), GDT_Float64,
                                 const_cast<char**>(options)));
    if (!ds) return fail("cannot create file");
    double gt[6] = {r.west_m, r.cell_m, 0, r.north_m, 0, -r.cell_m};
    if (ds->SetGeoTransform(gt) != CE_None)
      return fail("cannot set the geotransform");
    if (r.epsg != 0) {
      OGRSpatialReference srs;
      if (srs.importFromEPSG(r.epsg) != OGRERR_NONE ||
          ds->SetSpatialRef(&srs) != CE_None)
        return fail("cannot set the CRS EPSG:" + std::to_string(r.epsg));
    }
    for (size_t b = 0; b < r.bands.size(); ++b) {
      GDALRasterBand* band = ds->GetRasterBand(static_cast<int>(b) + 1);
      std::vector<double> v = r.bands[b].values;
      for (double& x : v)
        if (!std::isfinite(x)) x = kGeoTiffNodata;
      band->SetDescription(r.bands[b].description.c_str());
      if (!r.bands[b].unit.empty()) band->SetUnitType(r.bands[b].unit.c_str());
      if (band->SetNoDataValue(kGeoTiffNodata) != CE_None ||
          band->RasterIO(GF_Write, 0, 0, r.nx, r.ny, v.data(), r.nx, r.ny,
                         GDT_Float64, 0, 0, nullptr) != CE_None)
        return fail("cannot write band " + std::to_string(b + 1));
    }
    CPLErrorReset();
    ds.reset();  // GDALClose flushes; its failures are only in the error state
    if (CPLGetLastErrorType() >= CE_Failure) return fail("write failed");
  }
  return RenameIntoPlace(tmp, path);
}

}  // namespace auvslam
