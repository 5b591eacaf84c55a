// Fuzz target: TUM trajectories (ReadTum). An accepted file, written by
// WriteTum and read again, gives the same times and positions and the same
// rotations to 1e-12.
#include <cmath>
#include <string>
#include <vector>

#include "datasets/tum.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  std::vector<StampedPose> poses;
  std::string dir;
  if (!fuzz::ReadInput(
          "tum", "trajectory.tum", data, size,
          [&](const std::string& p) { return ReadTum(p, &poses); }, &dir))
    return 0;
  const std::string out = dir + "/again.tum";
  Status w = WriteTum(out, poses);
  fuzz::Require(w.ok(), "WriteTum: " + w.message());
  std::vector<StampedPose> again;
  w = ReadTum(out, &again);
  fuzz::Require(w.ok(), "the written trajectory is refused: " + w.message());
  fuzz::Require(again.size() == poses.size(), "pose count changes");
  for (size_t k = 0; k < poses.size(); ++k) {
    const SE3 &a = poses[k].pose, &b = again[k].pose;
    // The text may differ in a last digit: normalising a quaternion twice
    // is not exact.
    fuzz::Require(
        again[k].t == poses[k].t && a.translation() == b.translation() &&
            std::abs(std::abs(a.quaternion().dot(b.quaternion())) - 1) < 1e-12,
        "pose " + std::to_string(k) + " changes when written and read again");
  }
  return 0;
}
