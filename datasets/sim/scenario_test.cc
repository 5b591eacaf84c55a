// The reference scenarios (tag-survey, butts-survey: Barkby et al. 2012 §4.2
// and §4.1) and the mission pieces they need: repeated passes of one plan.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "datasets/dataset.h"
#include "datasets/se3.h"
#include "datasets/sim/simulator.h"
#include "datasets/testing/temp_paths.h"

namespace auvslam {
namespace {
namespace fs = std::filesystem;

std::string Tmp(const std::string& name) {
  static TempPaths temps;  // removed at exit
  return temps.Make("auvslam_scenario", name);
}

Status Sim(const std::string& scenario, const std::string& yaml,
           const std::string& out, SimulationSummary* sum) {
  SimulationRequest req;
  req.scenario = scenario;
  req.config_path = Tmp(fs::path(out).filename().string()) + ".yaml";
  std::ofstream(req.config_path) << yaml;
  req.out_dir = out;
  return Simulate(req, sum);
}

std::vector<GroundTruthPose> Truth(const std::string& dir) {
  Status s;
  auto r = DatasetReader::Open(dir, &s, {StreamKind::kGroundTruth});
  EXPECT_TRUE(r) << s.message();
  std::vector<GroundTruthPose> out;
  Event e;
  while (r && r->Next(&e)) out.push_back(std::get<GroundTruthPose>(e.record));
  return out;
}

TEST(ReferenceScenarios, CarryTheirExperimentsSensors) {
  // tag-survey: LBL ranges (an ROV at depth: no GPS, no USBL), 128 beams;
  // butts-survey: USBL fixes, 120 beams.
  struct Case {
    std::string scenario;
    StreamKind fixes, absent;
    size_t beams;
  };
  for (const Case& c :
       {Case{"tag-survey", StreamKind::kLbl, StreamKind::kUsbl, 128},
        Case{"butts-survey", StreamKind::kUsbl, StreamKind::kLbl, 120}}) {
    SCOPED_TRACE(c.scenario);
    const std::string out = Tmp(c.scenario);
    SimulationSummary sum;
    const Status s =
        Sim(c.scenario, "mission: {duration_s: 120}\nterrain: {cell_m: 2}\n",
            out, &sum);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_GT(sum.records[StreamName(c.fixes)], 0);
    EXPECT_EQ(sum.records.count(StreamName(c.absent)), 0u);
    Status st;
    auto r = DatasetReader::Open(out, &st, {StreamKind::kMultibeam});
    ASSERT_TRUE(r) << st.message();
    Event e;
    ASSERT_TRUE(r->Next(&e));
    EXPECT_EQ(std::get<MultibeamPing>(e.record).beams.size(), c.beams);
    const auto truth = Truth(out);
    ASSERT_FALSE(truth.empty());
    EXPECT_NEAR(truth.back().t.seconds(), 120.0, 0.2);
  }
}

TEST(ReferenceScenarios, TheirFullMissionsAreHoursLong) {
  // Only the plan, not the data: the mission without sensors and cut at
  // 1 s still reports the planned path (duration_s cuts the time only).
  for (const std::string scenario : {"tag-survey", "butts-survey"}) {
    std::string yaml;
    ASSERT_TRUE(DescribeScenario(scenario, "", &yaml).ok());
    EXPECT_NE(yaml.find("speed_mps: 0.5"), std::string::npos) << scenario;
  }
  const std::string out = Tmp("tag-plan");
  SimulationSummary sum;
  ASSERT_TRUE(Sim("tag-survey",
                  "terrain: {cell_m: 4}\nsensors: {multibeam: {enabled: "
                  "false}, groundtruth_rate_hz: 0.1, dvl: {rate_hz: 0.1}, "
                  "attitude: {rate_hz: 0.1}, depth: {rate_hz: 0.1}, fixes: "
                  "{lbl: false}}\n",
                  out, &sum)
                  .ok());
  // Four passes over a 140 m x 125 m plan at 0.5 m/s: several hours.
  EXPECT_GT(sum.duration_s, 3 * 3600.0);
  EXPECT_LT(sum.duration_s, 5 * 3600.0);
}

TEST(LawnmowerPasses, EachPassFliesThePlanAgainFromItsStart) {
  const std::string plan =
      "mission: {lines: 2, line_length_m: 60, line_spacing_m: 20, "
      "cross_lines: 0, turn_radius_m: 5, passes: %d}\n"
      "terrain: {cell_m: 2, margin_m: 30}\n"
      "sensors: {multibeam: {enabled: false}}\n";
  auto yaml = [&](int passes) {
    char buf[512];
    std::snprintf(buf, sizeof buf, plan.c_str(), passes);
    return std::string(buf);
  };
  SimulationSummary one, three;
  const std::string out1 = Tmp("pass1"), out3 = Tmp("pass3");
  ASSERT_TRUE(Sim("bathy-survey", yaml(1), out1, &one).ok());
  ASSERT_TRUE(Sim("bathy-survey", yaml(3), out3, &three).ok());
  // Three copies of the plan plus two transits back to its start (each
  // shorter than the area's diagonal plus a turn).
  EXPECT_GT(three.path_length_m, 3 * one.path_length_m);
  EXPECT_LT(three.path_length_m,
            3 * one.path_length_m + 2 * (std::hypot(120.0, 100.0) + 40));
  // Every pass flies the first line again: the vehicle crosses its midpoint
  // (30 m along +x from the start) once per pass, heading +x.
  const auto t1 = Truth(out1), t3 = Truth(out3);
  const Eigen::Vector3d mid = t1.front().position_m + Eigen::Vector3d(30, 0, 0);
  int visits = 0;
  bool near = false;
  for (const auto& g : t3) {
    const bool now = (g.position_m - mid).head<2>().norm() < 0.5;
    if (now && !near) {
      ++visits;
      EXPECT_NEAR(RollPitchYawFromQuaternion(g.orientation).z(), 0.0, 1e-3);
    }
    near = now;
  }
  EXPECT_EQ(visits, 3);
  // Bad pass counts are refused with the key's rule.
  SimulationSummary bad;
  const Status s = Sim("bathy-survey", yaml(0), Tmp("pass0"), &bad);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("passes >= 1"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace auvslam
