// Fuzz target: sweep plans (LoadSweepPlan, then the run config of the first
// and the last point). Inputs that name device or process files are
// skipped: the plan's paths are the file system's, not the parser's, to
// test.
#include "tests/fuzz/fuzz_input.h"
#include "tools/sweep.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (text.find("/dev") != std::string::npos ||
      text.find("/proc") != std::string::npos ||
      text.find("/sys") != std::string::npos)
    return 0;
  SweepPlan plan;
  std::string dir;
  if (!fuzz::ReadInput(
          "sweep", "sweep.yaml", data, size,
          [&](const std::string& p) { return LoadSweepPlan(p, &plan); }, &dir))
    return 0;
  fuzz::Require(plan.points() >= 1 && !plan.backends.empty(),
                "an accepted plan has no runs");
  std::string yaml;
  for (size_t p : {size_t{0}, plan.points() - 1})
    PointConfigYaml(plan, p, &yaml);
  return 0;
}
