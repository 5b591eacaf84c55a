// Fuzz target: simulator scenario configs (`simulate --config`,
// DescribeScenario). The first byte picks the scenario. An accepted
// config's effective options, given back as a config, describe the same
// options.
#include "datasets/sim/simulator.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const auto& names = ScenarioNames();
  int pick = 0;
  if (!fuzz::SplitSelector(&data, &size, static_cast<int>(names.size()), &pick))
    return 0;
  std::string yaml;
  std::string dir;
  if (!fuzz::ReadInput(
          "scenario", "scenario.yaml", data, size,
          [&](const std::string& p) {
            return DescribeScenario(names[pick], p, &yaml);
          },
          &dir))
    return 0;
  const std::string again = fuzz::WriteText(dir, "effective.yaml", yaml);
  std::string yaml2;
  const Status s2 = DescribeScenario(names[pick], again, &yaml2);
  fuzz::Require(s2.ok(), "the effective options are refused: " + s2.message());
  fuzz::Require(yaml2 == yaml, "the effective options are not a fixed point");
  return 0;
}
