// GDAL rasters at the command line: a GeoTIFF or BAG terrain drives
// `simulate` to the same dataset as the same heights in an ESRI grid, a bad
// raster is refused naming it; `run` writes map.tif beside map.asc, with the
// UTM CRS of the dataset's geodetic origin, the corner of map.asc offset by
// the origin, map.asc's values (transposed: east columns, north rows) and a
// depth std band.
#include <gdal_priv.h>
#include <gdal_utils.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/esri_grid.h"
#include "datasets/manifest.h"
#include "datasets/raster.h"
#include "tests/cli_runner.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("auvslam_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A 14 x 11 terrain (heights in metres, positive up, a sloping bowl with a
// ridge), exact in Float32 (BAG stores Float32).
Dem Terrain() {
  Dem dem;
  dem.nx = 14;
  dem.ny = 11;
  dem.georeferenced = true;
  dem.x_ll = 500000;
  dem.y_ll = 4100000;
  dem.cell = 10;
  for (int r = 0; r < dem.ny; ++r)
    for (int c = 0; c < dem.nx; ++c)
      dem.z.push_back(-40 + 0.25 * ((c - 6) * (c - 6) + (r - 5) * (r - 5)) +
                      (c == 9 ? 3.5 : 0));
  return dem;
}

// `dem` written by GDAL's `driver` (from a MEM dataset, CreateCopy), with
// the CRS `epsg`.
bool WriteWithGdal(const Dem& dem, const std::string& driver,
                   const std::string& path, int epsg = 32631) {
  GDALAllRegister();
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* out = GetGDALDriverManager()->GetDriverByName(driver.c_str());
  if (!mem || !out) return false;
  GDALDataset* src = mem->Create("", dem.nx, dem.ny, 1, GDT_Float32, nullptr);
  double gt[6] = {dem.x_ll, dem.cell, 0, dem.y_ll + dem.ny * dem.cell,
                  0,        -dem.cell};
  src->SetGeoTransform(gt);
  OGRSpatialReference srs;
  srs.importFromEPSG(epsg);
  src->SetSpatialRef(&srs);
  std::vector<double> z = dem.z;
  if (src->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, dem.nx, dem.ny, z.data(),
                                      dem.nx, dem.ny, GDT_Float64, 0, 0,
                                      nullptr) != CE_None)
    return false;
  GDALDataset* dst =
      out->CreateCopy(path.c_str(), src, FALSE, nullptr, nullptr, nullptr);
  GDALClose(src);
  if (!dst) return false;
  GDALClose(dst);
  return true;
}

// Every file of a dataset directory, dataset.yaml without its terrain line
// (the terrain's file name).
std::map<std::string, std::string> DatasetFiles(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string text = Slurp(e.path());
    if (e.path().filename() == "dataset.yaml") {
      std::istringstream in(text);
      std::string line, kept;
      while (std::getline(in, line))
        if (line.find("\"terrain\":") == std::string::npos) kept += line + "\n";
      text = kept;
    }
    files[fs::relative(e.path(), dir).string()] = text;
  }
  return files;
}

TEST(RasterCli, GeoTiffAndBagTerrainsGiveTheDatasetOfTheSameAscHeights) {
  const fs::path base = FreshDir("raster_terrain");
  const Dem dem = Terrain();
  const std::string asc = (base / "t.asc").string(),
                    tif = (base / "t.tif").string(),
                    bag = (base / "t.bag").string();
  ASSERT_TRUE(WriteEsriGrid(asc, dem).ok());
  ASSERT_TRUE(WriteWithGdal(dem, "GTiff", tif));
  ASSERT_TRUE(WriteWithGdal(dem, "BAG", bag));
  const std::string cfg = (base / "short.yaml").string();
  std::ofstream(cfg) << "mission: {duration_s: 40}\nterrain: {cell_m: 2}\n";
  std::map<std::string, std::map<std::string, std::string>> made;
  for (const std::string& t : {asc, tif, bag}) {
    const fs::path out =
        base / ("sim_" + fs::path(t).extension().string().substr(1));
    const CliRun r = RunAuvslam(
        "simulate --scenario bathy-survey --seed 3 "
        "--config " +
        cfg + " --terrain " + t + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.out;
    made[t] = DatasetFiles(out);
  }
  ASSERT_GT(made[asc].size(), 3u);
  ASSERT_TRUE(made[asc].count("multibeam.bin"));
  EXPECT_TRUE(made[tif] == made[asc]);
  EXPECT_TRUE(made[bag] == made[asc]);
  // A different terrain gives a different seabed: the comparison can fail.
  Dem flat = dem;
  for (double& z : flat.z) z = z * 0.5 + 1;
  flat.z[20] += 4;
  const std::string other = (base / "other.tif").string();
  ASSERT_TRUE(WriteWithGdal(flat, "GTiff", other));
  const fs::path out = base / "sim_other";
  ASSERT_EQ(RunAuvslam("simulate --scenario bathy-survey --seed 3 --config " +
                       cfg + " --terrain " + other + " --out " + out.string())
                .code,
            0);
  EXPECT_NE(DatasetFiles(out)["multibeam.bin"], made[asc]["multibeam.bin"]);
  fs::remove_all(base);
}

TEST(RasterCli, BadTerrainRastersAreRefusedNamingTheFile) {
  const fs::path base = FreshDir("raster_bad");
  const fs::path never = base / "never";
  auto refused = [&](const std::string& path, const std::string& what) {
    const CliRun r = RunAuvslam("simulate --scenario bathy-survey --terrain " +
                                path + " --out " + never.string());
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(path + ": " + what), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(never));
  };
  const std::string text = (base / "notes.tif").string();
  std::ofstream(text) << "II* a TIFF byte order mark, then text\n";
  refused(text, "not a raster GDAL can read");
  Dem dem = Terrain();
  const std::string asc = (base / "short.asc").string();
  std::string grid = FormatEsriGrid(dem);
  grid.resize(grid.rfind(' '));  // the last height cut off
  std::ofstream(asc) << grid << "\n";
  refused(asc, "expected 154 values (ncols x nrows), got 153");
  refused((base / "missing.bag").string(), "cannot open file");
  fs::remove_all(base);
}

// map.asc's header and rows.
struct Asc {
  int ncols = 0, nrows = 0;
  double xll = 0, yll = 0, cell = 0;
  std::vector<double> z;  // row-major, north row first, -9999 kept
};
Asc ReadAsc(const fs::path& p) {
  Asc a;
  std::ifstream in(p);
  std::string key;
  double nodata;
  in >> key >> a.ncols >> key >> a.nrows >> key >> a.xll >> key >> a.yll >>
      key >> a.cell >> key >> nodata;
  double v;
  while (in >> v) a.z.push_back(v);
  return a;
}

// Simulates a short survey into base/data; with `origin`, the UTM frame of
// a geodetic origin in zone 31 north is added to its manifest.
std::string SimulateSurvey(const fs::path& base, const std::string& name,
                           bool origin) {
  const std::string cfg = (base / "survey.yaml").string(),
                    data = (base / name).string();
  std::ofstream(cfg) << "mission: {duration_s: 60}\nterrain: {cell_m: 2}\n";
  if (RunAuvslam("simulate --scenario bathy-survey --seed 1 --config " + cfg +
                 " --out " + data)
          .code != 0)
    return "";
  if (!origin) return data;
  Manifest m;
  if (!ReadManifest(data, &m).ok()) return "";
  m.metadata["utm_zone"] = "31";
  m.metadata["utm_hemisphere"] = "north";
  m.metadata["utm_origin_easting_m"] = "503000.5";
  m.metadata["utm_origin_northing_m"] = "4660000.25";
  m.metadata["origin_lat_deg"] = "42.1";
  m.metadata["origin_lon_deg"] = "3.04";
  m.metadata["datum"] = "WGS84";
  std::ofstream(data + "/dataset.yaml") << ManifestToYaml(m);
  return data;
}

TEST(RasterCli, RunWritesMapTifWithTheCrsTheCornerAndTheValuesOfMapAsc) {
  const fs::path base = FreshDir("raster_run");
  const std::string data = SimulateSurvey(base, "geo", true);
  ASSERT_FALSE(data.empty());
  const fs::path out = base / "run";
  const CliRun r = RunAuvslam("run --dataset " + data +
                              " --backend rbpf-grid --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const Asc asc = ReadAsc(out / "map.asc");
  ASSERT_GT(asc.ncols, 10);
  ASSERT_GT(asc.nrows, 10);
  const std::string tif = (out / "map.tif").string();
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(
      GDALOpenEx(tif.c_str(), GDAL_OF_RASTER, nullptr, nullptr, nullptr));
  ASSERT_NE(ds, nullptr);
  // gdalinfo's report names the CRS and the bands.
  char* info = GDALInfo(ds, nullptr);
  const std::string text = info;
  CPLFree(info);
  EXPECT_NE(text.find("WGS 84 / UTM zone 31N"), std::string::npos) << text;
  EXPECT_NE(text.find("ID[\"EPSG\",32631]"), std::string::npos) << text;
  EXPECT_NE(text.find("Description = depth_m"), std::string::npos) << text;
  EXPECT_NE(text.find("Description = depth_std_m"), std::string::npos) << text;
  ASSERT_NE(ds->GetSpatialRef(), nullptr);
  EXPECT_STREQ(ds->GetSpatialRef()->GetAuthorityCode(nullptr), "32631");
  ASSERT_EQ(ds->GetRasterCount(), 2);
  EXPECT_STREQ(ds->GetRasterBand(1)->GetDescription(), "depth_m");
  EXPECT_STREQ(ds->GetRasterBand(2)->GetDescription(), "depth_std_m");
  // NED: raster columns are east (world y, map.asc's rows), raster rows are
  // north (world x, map.asc's columns); the corner is map.asc's plus the
  // origin's easting and northing.
  ASSERT_EQ(ds->GetRasterXSize(), asc.nrows);
  ASSERT_EQ(ds->GetRasterYSize(), asc.ncols);
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_EQ(gt[0], 503000.5 + asc.yll);
  EXPECT_EQ(gt[3], 4660000.25 + (asc.xll + asc.ncols * asc.cell));
  EXPECT_EQ(gt[1], asc.cell);
  EXPECT_EQ(gt[5], -asc.cell);
  EXPECT_EQ(gt[2], 0);
  EXPECT_EQ(gt[4], 0);
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<double> depth(static_cast<size_t>(w) * h), sd(depth.size());
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, w, h, depth.data(), w,
                                           h, GDT_Float64, 0, 0, nullptr),
            CE_None);
  ASSERT_EQ(ds->GetRasterBand(2)->RasterIO(GF_Read, 0, 0, w, h, sd.data(), w, h,
                                           GDT_Float64, 0, 0, nullptr),
            CE_None);
  int has = 0;
  EXPECT_EQ(ds->GetRasterBand(1)->GetNoDataValue(&has), -9999);
  EXPECT_TRUE(has);
  GDALClose(ds);
  int mismatches = 0, observed = 0, bad_std = 0;
  for (int row = 0; row < h; ++row)
    for (int col = 0; col < w; ++col) {
      // Raster (row, col) is world x from the north, world y from the west:
      // map.asc column ncols - 1 - row, row nrows - 1 - col.
      const double a =
          asc.z[static_cast<size_t>(asc.nrows - 1 - col) * asc.ncols +
                (asc.ncols - 1 - row)];
      const double d = depth[static_cast<size_t>(row) * w + col],
                   s = sd[static_cast<size_t>(row) * w + col];
      mismatches += a != d;
      if (a == -9999) {
        bad_std += s != -9999;
        continue;
      }
      ++observed;
      bad_std += !(s > 0 && s < 1);  // the fused soundings' std, m
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(observed, w * h / 4);
  EXPECT_EQ(bad_std, 0);
  fs::remove_all(base);
}

TEST(RasterCli, WithoutAGeodeticOriginMapTifHasNoCrsAndLocalCoordinates) {
  const fs::path base = FreshDir("raster_local");
  const std::string data = SimulateSurvey(base, "local", false);
  ASSERT_FALSE(data.empty());
  const fs::path out = base / "run";
  const CliRun r = RunAuvslam("run --dataset " + data +
                              " --backend rbpf-traj --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const Asc asc = ReadAsc(out / "map.asc");
  const std::string tif = (out / "map.tif").string();
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(
      GDALOpenEx(tif.c_str(), GDAL_OF_RASTER, nullptr, nullptr, nullptr));
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(ds->GetSpatialRef(), nullptr);
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_EQ(gt[0], asc.yll);
  EXPECT_EQ(gt[3], asc.xll + asc.ncols * asc.cell);
  EXPECT_EQ(ds->GetRasterCount(), 2);  // rbpf-traj: the cells' standard error
  GDALClose(ds);
  fs::remove_all(base);
}

TEST(RasterCli, AMalformedGeodeticOriginIsRefusedAndNothingWritten) {
  const fs::path base = FreshDir("raster_badorigin");
  const std::string data = SimulateSurvey(base, "geo", true);
  ASSERT_FALSE(data.empty());
  Manifest m;
  ASSERT_TRUE(ReadManifest(data, &m).ok());
  m.metadata["utm_hemisphere"] = "up";
  std::ofstream(data + "/dataset.yaml") << ManifestToYaml(m);
  const fs::path out = base / "run";
  const CliRun r = RunAuvslam("run --dataset " + data + " --backend dr --out " +
                              out.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(data + "/dataset.yaml: metadata 'utm_hemisphere': "
                              "expected north or south, got 'up'"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(base);
}

}  // namespace
}  // namespace auvslam

namespace auvslam {
namespace {

// The poses of a TUM trajectory file, one row of 8 numbers each.
std::vector<std::vector<double>> Tum(const fs::path& p) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<double> v;
    for (double x; ss >> x;) v.push_back(x);
    rows.push_back(v);
  }
  return rows;
}

// A prior map with a CRS is placed through the dataset's geodetic origin:
// the map.tif of a run, or a BAG of its elevations (negated, as a BAG is
// positive up), gives the same run as its map.asc in the world frame. In a
// dataset without an origin, or in another UTM zone, it is refused.
TEST(RasterCli, PriorMapFromMapTifOrABagIsPlacedByTheGeodeticOrigin) {
  const fs::path base = FreshDir("raster_prior");
  const std::string data = SimulateSurvey(base, "geo", true);
  ASSERT_FALSE(data.empty());
  const fs::path prior = base / "prior";
  CliRun r = RunAuvslam("run --dataset " + data + " --backend rbpf-grid --out " +
                        prior.string());
  ASSERT_EQ(r.code, 0) << r.out;
  Dem tif;
  ASSERT_TRUE(ReadRaster((prior / "map.tif").string(), &tif).ok());
  Dem bag = tif;
  for (double& z : bag.z) z = -z;
  const std::string bag_path = (base / "prior.bag").string();
  ASSERT_TRUE(WriteWithGdal(bag, "BAG", bag_path));
  auto run = [&](const std::string& name, const std::string& map,
                 const std::string& dataset) {
    const std::string cfg = (base / (name + ".yaml")).string();
    std::ofstream(cfg) << "backends:\n  rbpf-grid: {particles: 40, prior_map: "
                       << map << "}\n";
    return RunAuvslam("run --dataset " + dataset +
                      " --backend rbpf-grid --config " + cfg + " --out " +
                      (base / name).string());
  };
  for (const auto& [name, map] :
       {std::pair<std::string, std::string>{"asc", (prior / "map.asc").string()},
        {"tif", (prior / "map.tif").string()},
        {"bag", bag_path}}) {
    r = run(name, map, data);
    ASSERT_EQ(r.code, 0) << name << ": " << r.out;
  }
  const auto a = Tum(base / "asc" / "trajectory.tum");
  ASSERT_GT(a.size(), 100u);
  for (const char* other : {"tif", "bag"}) {
    const auto b = Tum(base / other / "trajectory.tum");
    ASSERT_EQ(b.size(), a.size()) << other;
    double worst = 0;
    for (size_t k = 0; k < a.size(); ++k)
      for (size_t q = 0; q < a[k].size(); ++q)
        worst = std::max(worst, std::fabs(a[k][q] - b[k][q]));
    EXPECT_LT(worst, 1e-6) << other;
  }
  // Without the sign: the BAG read as depths is another seabed.
  const std::string wrong = (base / "wrong.yaml").string();
  std::ofstream(wrong) << "backends:\n  rbpf-grid: {particles: 40, "
                          "prior_map_values: depth, prior_map: "
                       << bag_path << "}\n";
  ASSERT_EQ(RunAuvslam("run --dataset " + data +
                       " --backend rbpf-grid --config " + wrong + " --out " +
                       (base / "wrong").string())
                .code,
            0);
  EXPECT_NE(Slurp(base / "wrong" / "trajectory.tum"),
            Slurp(base / "bag" / "trajectory.tum"));
  // No geodetic origin, or another zone: refused, naming the key and why.
  const std::string plain = SimulateSurvey(base, "plain", false);
  ASSERT_FALSE(plain.empty());
  r = run("noorigin", (prior / "map.tif").string(), plain);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("prior_map"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("geodetic origin"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(base / "noorigin"));
  const std::string zone32 = (base / "zone32.tif").string();
  ASSERT_TRUE(WriteWithGdal(tif, "GTiff", zone32, 32632));
  r = run("zone32", zone32, data);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("EPSG:32632"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("EPSG:32631"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(base / "zone32"));
  fs::remove_all(base);
}

}  // namespace
}  // namespace auvslam
