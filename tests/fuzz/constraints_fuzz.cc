// Fuzz target: loop-closure constraint files (ReadConstraints). Accepted
// constraints, written and read again, are written to the same text.
#include <vector>

#include "frontend/constraints_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  std::vector<LoopConstraint> c;
  std::string dir;
  if (!fuzz::ReadInput(
          "constraints", "constraints.csv", data, size,
          [&](const std::string& p) { return ReadConstraints(p, &c); }, &dir))
    return 0;
  const std::string text = ConstraintsToCsv(c);
  const std::string again = fuzz::WriteText(dir, "again.csv", text);
  std::vector<LoopConstraint> c2;
  const Status s2 = ReadConstraints(again, &c2);
  fuzz::Require(s2.ok(),
                "the written constraints are refused: " + s2.message());
  fuzz::Require(ConstraintsToCsv(c2) == text,
                "the constraints change when written and read again");
  return 0;
}
