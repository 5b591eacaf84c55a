// Fuzz target: MATLAB level-5 MAT-files (ReadMat5, the Plaza importer's
// reader). Every matrix read has rows * cols values.
#include <map>

#include "datasets/importers/mat5.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const std::string dir = fuzz::FreshDir("mat5");
  const std::string path = fuzz::WriteInput(dir, "input.mat", data, size);
  std::map<std::string, MatMatrix> m;
  const Status s = ReadMat5(path, &m);
  fuzz::RequireNamesFile(s, path);
  if (!s.ok()) return 0;
  for (const auto& [name, mat] : m)
    fuzz::Require(
        mat.rows >= 0 && mat.cols >= 0 &&
            mat.data.size() == static_cast<size_t>(mat.rows) * mat.cols,
        "matrix " + name + ": size does not match its values");
  return 0;
}
