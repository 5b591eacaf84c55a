// Fuzz target: TUM trajectories (ReadTum). An accepted file, written by
// WriteTum and read again, gives the same poses.
#include <vector>

#include "datasets/tum.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const std::string dir = fuzz::FreshDir("tum");
  const std::string path = fuzz::WriteInput(dir, "trajectory.tum", data, size);
  std::vector<StampedPose> poses;
  const Status s = ReadTum(path, &poses);
  fuzz::RequireNamesFile(s, path);
  if (!s.ok()) return 0;
  const std::string out = dir + "/again.tum";
  Status w = WriteTum(out, poses);
  fuzz::Require(w.ok(), "WriteTum: " + w.message());
  std::vector<StampedPose> again;
  w = ReadTum(out, &again);
  fuzz::Require(w.ok(), "the written trajectory is refused: " + w.message());
  fuzz::Require(again.size() == poses.size(), "pose count changes");
  const std::string text = fuzz::ReadWhole(out);
  fuzz::Require(WriteTum(dir + "/third.tum", again).ok() &&
                    fuzz::ReadWhole(dir + "/third.tum") == text,
                "the trajectory changes when written and read again");
  return 0;
}
