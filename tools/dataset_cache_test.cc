// Dataset seeds as compare reads them, and the realisation cache: one
// simulation per (program, scenario, options, terrain, seed), reused.
#include "tools/dataset_cache.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "datasets/testing/temp_paths.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

TEST(ParseSeedList, RangesAndListsAndTheirRefusals) {
  std::vector<int64_t> s;
  ASSERT_TRUE(ParseSeedList("1-10", &s).ok());
  ASSERT_EQ(s.size(), 10u);
  EXPECT_EQ(s.front(), 1);
  EXPECT_EQ(s.back(), 10);
  ASSERT_TRUE(ParseSeedList("7", &s).ok());
  EXPECT_EQ(s, std::vector<int64_t>({7}));
  ASSERT_TRUE(ParseSeedList("4,1,9", &s).ok());
  EXPECT_EQ(s, std::vector<int64_t>({4, 1, 9}));  // the order given
  for (const char* bad : {"", "3-1", "1-", "-4", "a-b", "1,,2", "1,2,", "1,1",
                          "1.5", "0-10000", " 1"}) {
    const Status st = ParseSeedList(bad, &s);
    EXPECT_FALSE(st.ok()) << bad;
    EXPECT_EQ(st.ExitCode(), 2) << bad;
    EXPECT_NE(st.message().find("--dataset-seeds"), std::string::npos);
  }
}

TEST(SimulateRealisations, EachSeedOnceThenFromTheCache) {
  TempPaths temps;
  const std::string cache = temps.Make("auvslam_cache", "c");
  const std::string overlay = temps.Make("auvslam_cache", "o") + ".yaml";
  std::ofstream(overlay) << "mission: {duration_s: 20}\nterrain: {cell_m: 4}\n"
                            "sensors: {multibeam: {enabled: false}}\n";
  RealisationRequest req;
  req.scenario = "bathy-survey";
  req.overlays = {overlay};
  req.seeds = {2, 1};
  req.cache_dir = cache;
  req.jobs = 2;
  std::vector<std::string> dirs;
  ASSERT_TRUE(SimulateRealisations(req, &dirs).ok());
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_NE(dirs[0], dirs[1]);
  EXPECT_NE(dirs[0].find("seed-2"), std::string::npos);
  for (const auto& d : dirs)
    EXPECT_TRUE(fs::exists(fs::path(d) / "groundtruth.tum"));
  const auto stamp = fs::last_write_time(fs::path(dirs[0]) / "dataset.yaml");
  // Again: the same directories, not simulated again.
  std::vector<std::string> again;
  ASSERT_TRUE(SimulateRealisations(req, &again).ok());
  EXPECT_EQ(again, dirs);
  EXPECT_EQ(fs::last_write_time(fs::path(dirs[0]) / "dataset.yaml"), stamp);
  // Another overlay content: other realisations.
  std::ofstream(overlay) << "mission: {duration_s: 25}\nterrain: {cell_m: 4}\n"
                            "sensors: {multibeam: {enabled: false}}\n";
  std::vector<std::string> other;
  ASSERT_TRUE(SimulateRealisations(req, &other).ok());
  EXPECT_NE(other[0], dirs[0]);
  // A bad overlay is refused with its file, before anything is simulated.
  std::ofstream(overlay) << "mission: {duration_s: 20, linez: 3}\n";
  const Status bad = SimulateRealisations(req, &other);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find(overlay), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("linez"), std::string::npos) << bad.message();
}

}  // namespace
}  // namespace auvslam
