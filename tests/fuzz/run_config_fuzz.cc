// Fuzz target: run configs (LoadRunConfig: frontend, registration,
// loop_closure and every backends.NAME section through its backend's
// strict options). A refused config's message names the file.
#include "tests/fuzz/fuzz_input.h"
#include "tools/run_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const std::string dir = fuzz::FreshDir("run-config");
  const std::string path = fuzz::WriteInput(dir, "run.yaml", data, size);
  RunConfig config;
  fuzz::RequireNamesFile(LoadRunConfig(path, &config), path);
  return 0;
}
