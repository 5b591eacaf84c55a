// Fuzz target: MATLAB level-5 MAT-files (ReadMat5, the Plaza importer's
// reader). Every matrix read has rows * cols values.
#include <map>

#include "datasets/importers/mat5.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  std::map<std::string, MatMatrix> m;
  std::string dir;
  if (!fuzz::ReadInput(
          "mat5", "input.mat", data, size,
          [&](const std::string& p) { return ReadMat5(p, &m); }, &dir))
    return 0;
  for (const auto& [name, mat] : m)
    fuzz::Require(
        mat.rows >= 0 && mat.cols >= 0 &&
            mat.data.size() == static_cast<size_t>(mat.rows) * mat.cols,
        "matrix " + name + ": size does not match its values");
  return 0;
}
