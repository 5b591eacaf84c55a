// Rasters through GDAL: ESRI grids as map.asc writes them read back exactly
// (heights, NODATA, corner), GeoTIFF, BAG and NetCDF terrains made with
// GDAL's own drivers read as the same heights, and bad rasters refused
// naming the file; WriteGeoTiff's file opens with its CRS, bands,
// descriptions, nodata and geotransform, and leaves nothing else behind.
#include "datasets/raster.h"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

namespace auvslam {
namespace {
namespace fs = std::filesystem;

fs::path TempDir() {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_raster_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string TempFile(const std::string& name) {
  return (TempDir() / name).string();
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A raster made by GDAL's `driver` from a MEM dataset (CreateCopy): band 1
// `values` (row-major, row 0 first), geotransform `gt`, NODATA `nodata`
// (NaN: none), CRS `epsg` (0: none). Float32 if `float32`.
bool MakeRaster(const std::string& driver, const std::string& path, int nx,
                int ny, const double gt[6], const std::vector<double>& values,
                double nodata, int epsg, bool float32 = false) {
  GDALAllRegister();
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* out = GetGDALDriverManager()->GetDriverByName(driver.c_str());
  if (!mem || !out) return false;
  GDALDataset* src =
      mem->Create("", nx, ny, 1, float32 ? GDT_Float32 : GDT_Float64, nullptr);
  double g[6];
  std::copy(gt, gt + 6, g);
  src->SetGeoTransform(g);
  if (epsg) {
    OGRSpatialReference srs;
    srs.importFromEPSG(epsg);
    src->SetSpatialRef(&srs);
  }
  GDALRasterBand* band = src->GetRasterBand(1);
  if (!std::isnan(nodata)) band->SetNoDataValue(nodata);
  std::vector<double> v = values;
  if (band->RasterIO(GF_Write, 0, 0, nx, ny, v.data(), nx, ny, GDT_Float64, 0,
                     0, nullptr) != CE_None)
    return false;
  GDALDataset* dst =
      out->CreateCopy(path.c_str(), src, FALSE, nullptr, nullptr, nullptr);
  GDALClose(src);
  if (!dst) return false;
  GDALClose(dst);
  return true;
}

// A 4 x 3 terrain with one NODATA cell, heights exact in Float32.
std::vector<double> Heights() {
  std::vector<double> z;
  for (int k = 0; k < 12; ++k) z.push_back(k == 5 ? -9999 : -20 + 0.25 * k);
  return z;
}

void ExpectHeights(const Dem& dem) {
  ASSERT_EQ(dem.nx, 4);
  ASSERT_EQ(dem.ny, 3);
  const std::vector<double> z = Heights();
  ASSERT_EQ(dem.z.size(), z.size());
  for (size_t k = 0; k < z.size(); ++k) {
    if (k == 5)
      EXPECT_TRUE(std::isnan(dem.z[k])) << k;
    else
      EXPECT_EQ(dem.z[k], z[k]) << k;
  }
}

TEST(Raster, EsriGridAsMapAscWritesItReadsBackExactly) {
  Dem dem;
  dem.nx = 5;
  dem.ny = 3;
  dem.georeferenced = true;
  dem.x_ll = -12.25;
  dem.y_ll = 1.0 / 3;
  dem.cell = 0.7;
  for (int k = 0; k < dem.nx * dem.ny; ++k)
    dem.z.push_back(k == 7 ? kNaN : 30 + std::sqrt(2.0) * k);
  const std::string path = TempFile("grid.asc");
  ASSERT_TRUE(WriteEsriGrid(path, dem).ok());
  Dem back;
  const Status s = ReadRaster(path, &back);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(back.nx, dem.nx);
  EXPECT_EQ(back.ny, dem.ny);
  EXPECT_TRUE(back.georeferenced);
  EXPECT_EQ(back.x_ll, dem.x_ll);
  // GDAL holds the upper-left corner: y_ll comes back through
  // yll + ny * cell - ny * cell.
  EXPECT_NEAR(back.y_ll, dem.y_ll, 1e-14);
  EXPECT_EQ(back.cell, dem.cell);
  ASSERT_EQ(back.z.size(), dem.z.size());
  for (size_t k = 0; k < dem.z.size(); ++k) {
    if (std::isnan(dem.z[k]))
      EXPECT_TRUE(std::isnan(back.z[k])) << k;
    else
      EXPECT_EQ(back.z[k], dem.z[k]) << k;  // Float64, not Float32
  }
}

TEST(Raster, EsriGridCellCentreCorners) {
  const std::string path = TempFile("centre.asc");
  std::ofstream(path) << "NCOLS 2\nNROWS 2\nXLLCENTER 10\nYLLCENTER 20\n"
                         "CELLSIZE 2\n1 2\n3 4\n";
  Dem dem;
  const Status s = ReadRaster(path, &dem);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(dem.georeferenced);
  EXPECT_EQ(dem.x_ll, 9);
  EXPECT_EQ(dem.y_ll, 19);
  EXPECT_EQ(dem.z, std::vector<double>({1, 2, 3, 4}));
}

// GDAL's AAIGrid driver reads these as zeros; the data check refuses them.
TEST(Raster, BadEsriGridDataIsRefusedWithItsLine) {
  const std::string path = TempFile("bad.asc");
  const std::string header =
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n";
  Dem dem;
  std::ofstream(path) << header << "1 2\n3 x\n";
  Status s = ReadRaster(path, &dem);
  EXPECT_NE(s.message().find(path + ":7: column 2: not a finite number: 'x'"),
            std::string::npos)
      << s.message();
  std::ofstream(path) << header << "1 2\n3\n";
  s = ReadRaster(path, &dem);
  EXPECT_NE(
      s.message().find(path + ": expected 4 values (ncols x nrows), got 3"),
      std::string::npos)
      << s.message();
  std::ofstream(path) << header << "1 inf\n3 4\n";
  s = ReadRaster(path, &dem);
  EXPECT_NE(s.message().find(path + ":6: column 2: not a finite number"),
            std::string::npos)
      << s.message();
  std::ofstream(path) << header << "1 2\n3 4 5\n";
  s = ReadRaster(path, &dem);
  EXPECT_NE(s.message().find("expected 4 values (ncols x nrows), got more"),
            std::string::npos)
      << s.message();
  // A header claiming 10^10 cells is refused before anything is allocated.
  std::ofstream(path) << "ncols 100000\nnrows 100000\nxllcorner 0\n"
                         "yllcorner 0\ncellsize 1\n1 2\n";
  s = ReadRaster(path, &dem);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(path + ":"), std::string::npos) << s.message();
}

TEST(Raster, GeoTiffBagAndNetcdfTerrainsReadAsTheSameHeights) {
  const double gt[6] = {500000, 2, 0, 4100006, 0, -2};
  struct Case {
    std::string driver, name;
    bool float32;
  };
  for (const Case& c :
       {Case{"GTiff", "t.tif", false}, Case{"BAG", "t.bag", true},
        Case{"netCDF", "t.nc", false}}) {
    SCOPED_TRACE(c.driver);
    const std::string path = TempFile(c.name);
    ASSERT_TRUE(MakeRaster(c.driver, path, 4, 3, gt, Heights(), -9999, 32631,
                           c.float32));
    Dem dem;
    const Status s = ReadRaster(path, &dem);
    ASSERT_TRUE(s.ok()) << s.message();
    ExpectHeights(dem);
    EXPECT_TRUE(dem.georeferenced);
    EXPECT_EQ(dem.cell, 2);
    EXPECT_EQ(dem.x_ll, 500000);
    EXPECT_EQ(dem.y_ll, 4100000);
  }
  // A GDAL dataset name that is not a file: the NetCDF variable by name.
  Dem dem;
  const std::string var = "NETCDF:\"" + TempFile("t.nc") + "\":Band1";
  const Status s = ReadRaster(var, &dem);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectHeights(dem);
}

TEST(Raster, SouthUpRasterIsFlippedToNorthFirst) {
  const double gt[6] = {0, 1, 0, 100, 0, 1};  // row 0 at y 100..101
  std::vector<double> south_up = Heights();
  for (int c = 0; c < 4; ++c) std::swap(south_up[c], south_up[8 + c]);
  const std::string path = TempFile("south.tif");
  ASSERT_TRUE(MakeRaster("GTiff", path, 4, 3, gt, south_up, -9999, 0));
  Dem dem;
  const Status s = ReadRaster(path, &dem);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectHeights(dem);
  EXPECT_EQ(dem.y_ll, 100);
}

TEST(Raster, RastersWithoutGeotransformAreNotGeoreferenced) {
  const double none[6] = {0, 1, 0, 0, 0, 1};
  const std::string path = TempFile("plain.tif");
  ASSERT_TRUE(MakeRaster("GTiff", path, 4, 3, none, Heights(), -9999, 0));
  Dem dem;
  ASSERT_TRUE(ReadRaster(path, &dem).ok());
  ExpectHeights(dem);
  EXPECT_FALSE(dem.georeferenced);
}

TEST(Raster, BadRastersAreRefusedNamingTheFile) {
  Dem dem;
  auto expect = [&](const std::string& path, const std::string& what) {
    const Status s = ReadRaster(path, &dem);
    EXPECT_EQ(s.code(), Status::Code::kInvalidInput);
    EXPECT_EQ(s.message().rfind(path + ": " + what, 0), 0u) << s.message();
  };
  expect(TempFile("missing.tif"), "cannot open file");
  const std::string text = TempFile("notes.txt");
  std::ofstream(text) << "not a raster\n";
  expect(text, "not a raster GDAL can read");
  const std::string rotated = TempFile("rotated.tif");
  const double gt_rot[6] = {0, 1, 0.2, 10, 0.1, -1};
  ASSERT_TRUE(MakeRaster("GTiff", rotated, 4, 3, gt_rot, Heights(), -9999, 0));
  expect(rotated, "rotated geotransform");
  const std::string oblong = TempFile("oblong.tif");
  const double gt_oblong[6] = {0, 1, 0, 10, 0, -2};
  ASSERT_TRUE(
      MakeRaster("GTiff", oblong, 4, 3, gt_oblong, Heights(), -9999, 0));
  expect(oblong, "non-square cells");
  const std::string mirrored = TempFile("mirrored.tif");
  const double gt_mirror[6] = {10, -1, 0, 10, 0, -1};
  ASSERT_TRUE(
      MakeRaster("GTiff", mirrored, 4, 3, gt_mirror, Heights(), -9999, 0));
  expect(mirrored, "pixel width -1");
  const std::string line = TempFile("line.tif");
  const double gt[6] = {0, 1, 0, 10, 0, -1};
  ASSERT_TRUE(MakeRaster("GTiff", line, 4, 1, gt, {1, 2, 3, 4}, kNaN, 0));
  expect(line, "raster of 4 x 1 cells: needs at least 2 x 2");
  std::vector<double> inf = Heights();
  inf[6] = std::numeric_limits<double>::infinity();
  const std::string infinite = TempFile("infinite.tif");
  ASSERT_TRUE(MakeRaster("GTiff", infinite, 4, 3, gt, inf, -9999, 0));
  expect(infinite, "row 2, column 3: infinite height");
}

TEST(Raster, WrittenGeoTiffOpensWithItsCrsBandsAndGeotransform) {
  const fs::path dir = TempDir() / "written";
  fs::remove_all(dir);
  fs::create_directories(dir);
  GeoRaster r;
  r.nx = 3;
  r.ny = 2;
  r.west_m = 431000.5;
  r.north_m = 4620000.25;
  r.cell_m = 0.5;
  r.epsg = 32631;
  r.bands.push_back({"depth_m", "m", {10, 11, kNaN, 13, 14, 15.125}});
  r.bands.push_back({"depth_std_m", "m", {0.1, 0.2, kNaN, 0.4, kNaN, 0.6}});
  const std::string path = (dir / "map.tif").string();
  const Status s = WriteGeoTiff(path, r);
  ASSERT_TRUE(s.ok()) << s.message();
  // Nothing else in the folder: no temporary file, no .aux.xml sidecar.
  EXPECT_EQ(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER, nullptr, nullptr, nullptr));
  ASSERT_NE(ds, nullptr);
  EXPECT_STREQ(ds->GetDriver()->GetDescription(), "GTiff");
  ASSERT_NE(ds->GetSpatialRef(), nullptr);
  EXPECT_STREQ(ds->GetSpatialRef()->GetAuthorityCode(nullptr), "32631");
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_EQ(std::vector<double>(gt, gt + 6),
            std::vector<double>({431000.5, 0.5, 0, 4620000.25, 0, -0.5}));
  ASSERT_EQ(ds->GetRasterCount(), 2);
  for (int b = 0; b < 2; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b + 1);
    EXPECT_EQ(band->GetDescription(), r.bands[b].description);
    EXPECT_STREQ(band->GetUnitType(), "m");
    EXPECT_EQ(band->GetRasterDataType(), GDT_Float64);
    int has = 0;
    EXPECT_EQ(band->GetNoDataValue(&has), kGeoTiffNodata);
    EXPECT_TRUE(has);
    std::vector<double> v(6);
    ASSERT_EQ(band->RasterIO(GF_Read, 0, 0, 3, 2, v.data(), 3, 2, GDT_Float64,
                             0, 0, nullptr),
              CE_None);
    for (size_t k = 0; k < v.size(); ++k)
      EXPECT_EQ(v[k], std::isnan(r.bands[b].values[k]) ? kGeoTiffNodata
                                                       : r.bands[b].values[k])
          << b << " " << k;
  }
  GDALClose(ds);
  // Read back as a terrain: band 1, NODATA as NaN, the corner.
  Dem dem;
  ASSERT_TRUE(ReadRaster(path, &dem).ok());
  EXPECT_EQ(dem.x_ll, 431000.5);
  EXPECT_EQ(dem.y_ll, 4619999.25);
  EXPECT_TRUE(std::isnan(dem.z[2]));
  EXPECT_EQ(dem.z[5], 15.125);
}

}  // namespace
}  // namespace auvslam
