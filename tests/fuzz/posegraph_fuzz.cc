// Fuzz target: g2o and TORO pose graphs (ReadPoseGraph). The first byte's
// low bit is --allow-gaps. An accepted graph, written as g2o and read
// again, is the same graph: the same vertices and edges, and the same
// numbers up to the rounding of a rotation stored as a quaternion (yaw and
// quaternion components agree to 1e-12; the text may differ in the last
// digit).
#include <cmath>

#include "backend/posegraph/pose_graph_solver.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace auvslam;

bool Near(double a, double b) {
  return std::abs(a - b) <= 1e-12 * (1 + std::abs(a));
}

bool SamePose(const SE3& a, const SE3& b) {
  for (int i = 0; i < 3; ++i)
    if (!Near(a.translation()(i), b.translation()(i))) return false;
  // q and -q are one rotation.
  const double dot = std::abs(a.quaternion().dot(b.quaternion()));
  return Near(dot, 1.0);
}

bool SameGraph(const PoseGraph& a, const PoseGraph& b) {
  if (a.dimension != b.dimension || a.num_poses() != b.num_poses() ||
      a.edges.size() != b.edges.size())
    return false;
  for (int k = 0; k < a.num_poses(); ++k)
    if (!SamePose(a.poses[k], b.poses[k])) return false;
  for (size_t k = 0; k < a.edges.size(); ++k) {
    const PoseGraphEdge &e = a.edges[k], &f = b.edges[k];
    if (e.i != f.i || e.j != f.j || !SamePose(e.measurement, f.measurement) ||
        e.information.rows() != f.information.rows())
      return false;
    for (int r = 0; r < e.information.rows(); ++r)
      for (int c = 0; c < e.information.cols(); ++c)
        if (!Near(e.information(r, c), f.information(r, c))) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  int allow_gaps = 0;
  if (!fuzz::SplitSelector(&data, &size, 2, &allow_gaps)) return 0;
  PoseGraph g;
  std::string dir;
  if (!fuzz::ReadInput(
          "posegraph", "graph.g2o", data, size,
          [&](const std::string& p) {
            return ReadPoseGraph(p, &g, allow_gaps != 0);
          },
          &dir))
    return 0;
  fuzz::Require(g.dimension == 2 || g.dimension == 3, "bad dimension");
  for (const PoseGraphEdge& e : g.edges)
    fuzz::Require(
        e.i >= 0 && e.j >= 0 && e.i < g.num_poses() && e.j < g.num_poses(),
        "an edge names a vertex the graph does not have");
  const std::string text = PoseGraphToG2o(g);
  const std::string again = fuzz::WriteText(dir, "again.g2o", text);
  PoseGraph g2;
  const Status s2 = ReadPoseGraph(again, &g2);
  fuzz::Require(s2.ok(), "the written graph is refused: " + s2.message());
  fuzz::Require(SameGraph(g, g2),
                "the graph changes when written and read again");
  return 0;
}
