// Fuzz target: run configs (LoadRunConfig: frontend, registration,
// loop_closure and every backends.NAME section through its backend's
// strict options). A refused config's message names the file.
#include "tests/fuzz/fuzz_input.h"
#include "tools/run_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  RunConfig config;
  std::string dir;
  fuzz::ReadInput(
      "run-config", "run.yaml", data, size,
      [&](const std::string& p) { return LoadRunConfig(p, &config); }, &dir);
  return 0;
}
