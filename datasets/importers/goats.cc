// GOATS 2002 (real AUV, real LBL) from PyFG text (factor_graph.pyfg):
//   VERTEX_XY Lk x y                       known LBL beacon positions
//   VERTEX_SE2 t Ai x y th                 reference pose at ping time t
//   EDGE_SE2 t Ai Aj dx dy dth c_xx c_xy c_xt c_yy c_yt c_tt
//                                          DR odometry (covariance)
//   EDGE_RANGE t Ai Lk range variance      acoustic range at pose Ai
// Edge times are 0 in the files: odometry and ranges take the time of the
// pose they end at. The world is planar (2D ranges).
#include <algorithm>
#include <map>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/text_lines.h"
#include "datasets/planar_pose.h"
#include "datasets/se3.h"

namespace auvslam {
namespace {

bool ParseId(std::string_view tok, char prefix, int* id) {
  if (tok.size() < 2 || tok[0] != prefix) return false;
  double v;
  return ParseDouble(tok.substr(1), &v) && DoubleToInt(v, id) && *id >= 0;
}

// An EDGE_SE2 line: poses i -> j, v = dx dy dth c_xx c_xy c_xt c_yy c_yt c_tt.
struct Edge {
  int i, j;
  double v[9];
  long line;
};

// An EDGE_RANGE line: range (m) and its variance (m^2) from pose to beacon.
struct Range {
  int pose, beacon;
  double range, var;
  long line;
};

// A VERTEX_SE2 line: the reference pose at time t_s (z_m = 0, the world is
// planar).
struct Vertex {
  double t_s = 0;
  PlanarPose pose;
};

// The parsed PyFG file.
struct GoatsGraph {
  std::map<int, Eigen::Vector2d> beacons;
  std::map<int, Vertex> poses;  // by id
  std::vector<Edge> edges;
  std::vector<Range> ranges;
};

using Fields = std::vector<std::string_view>;

Status ParseVertexXy(const Fields& f, const TextLines& src, GoatsGraph* g) {
  int id;
  if (f.size() != 4 || !ParseId(f[1], 'L', &id))
    return Status::InvalidInput(src.Where("VERTEX_XY") +
                                "expected 'VERTEX_XY Lk x y'");
  Status s;
  double x, y;
  if (!FieldDouble(f, 2, "x", src, &x, &s) ||
      !FieldDouble(f, 3, "y", src, &y, &s))
    return s;
  g->beacons[id] = Eigen::Vector2d(x, y);
  return Status::Ok();
}

Status ParseVertexSe2(const Fields& f, const TextLines& src, GoatsGraph* g) {
  int id;
  if (f.size() != 6 || !ParseId(f[2], 'A', &id))
    return Status::InvalidInput(src.Where("VERTEX_SE2") +
                                "expected 'VERTEX_SE2 t Ai x y th'");
  Status s;
  double t, x, y, th;
  if (!FieldDouble(f, 1, "t", src, &t, &s) ||
      !FieldDouble(f, 3, "x", src, &x, &s) ||
      !FieldDouble(f, 4, "y", src, &y, &s) ||
      !FieldDouble(f, 5, "th", src, &th, &s))
    return s;
  g->poses[id] = {t, {x, y, 0.0, th}};
  return Status::Ok();
}

Status ParseEdgeSe2(const Fields& f, const TextLines& src, GoatsGraph* g) {
  Edge e;
  e.line = src.line_no();
  if (f.size() != 13 || !ParseId(f[2], 'A', &e.i) || !ParseId(f[3], 'A', &e.j))
    return Status::InvalidInput(
        src.Where("EDGE_SE2") +
        "expected 'EDGE_SE2 t Ai Aj dx dy dth' + 6 covariance values");
  static const char* kNames[9] = {"dx",   "dy",   "dth",  "c_xx", "c_xy",
                                  "c_xt", "c_yy", "c_yt", "c_tt"};
  Status s;
  for (int k = 0; k < 9; ++k)
    if (!FieldDouble(f, 4 + k, kNames[k], src, &e.v[k], &s)) return s;
  g->edges.push_back(e);
  return Status::Ok();
}

Status ParseEdgeRange(const Fields& f, const TextLines& src, GoatsGraph* g) {
  Range r;
  r.line = src.line_no();
  if (f.size() != 6 || !ParseId(f[2], 'A', &r.pose) ||
      !ParseId(f[3], 'L', &r.beacon))
    return Status::InvalidInput(src.Where("EDGE_RANGE") +
                                "expected 'EDGE_RANGE t Ai Lk range variance'");
  Status s;
  if (!FieldDouble(f, 4, "range", src, &r.range, &s) ||
      !FieldDouble(f, 5, "variance", src, &r.var, &s))
    return s;
  if (r.range < 0 || r.var <= 0)
    return Status::InvalidInput(src.Where("variance") +
                                "range >= 0 and variance > 0 required");
  g->ranges.push_back(r);
  return Status::Ok();
}

// Reads every line of `path` into *g; blank and '#' lines are skipped.
Status ReadGraph(const std::string& path, GoatsGraph* g) {
  TextLines src;
  Status s = src.Open(path);
  if (!s.ok()) return s;
  std::string line;
  while (src.Next(&line)) {
    const auto f = SplitWhitespace(line);
    if (f.empty() || f[0][0] == '#') continue;
    if (f[0] == "VERTEX_XY") {
      s = ParseVertexXy(f, src, g);
    } else if (f[0] == "VERTEX_SE2") {
      s = ParseVertexSe2(f, src, g);
    } else if (f[0] == "EDGE_SE2") {
      s = ParseEdgeSe2(f, src, g);
    } else if (f[0] == "EDGE_RANGE") {
      s = ParseEdgeRange(f, src, g);
    } else {
      s = Status::InvalidInput(src.Where("type") + "unknown line type '" +
                               std::string(f[0]) + "'");
    }
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Manifest GoatsManifest(const ImportRequest& req, const GoatsGraph& g) {
  Manifest m;
  m.name = "goats";
  m.description =
      "GOATS 2002 AUV (MIT): DR odometry, LBL ranges to 4 beacons, reference "
      "poses (imported)";
  m.world_frame = "planar";
  for (StreamKind k :
       {StreamKind::kGroundTruth, StreamKind::kOdometry2d, StreamKind::kLbl})
    m.streams.push_back(
        {k, std::string(StreamName(k)) + StreamExtension(k), {}, 0});
  for (const auto& [id, p] : g.beacons)
    m.beacons.push_back({id, Eigen::Vector3d(p.x(), p.y(), 0.0)});
  m.metadata["importer"] = "goats";
  m.metadata["source"] = req.in_path;
  return m;
}

Status WriteGroundTruth(const std::string& path, const GoatsGraph& g,
                        DatasetWriter* w) {
  for (const auto& [id, p] : g.poses) {
    GroundTruthPose gt;
    gt.t = Time::FromSeconds(p.t_s);
    gt.position_m = p.pose.xyz_m();
    gt.orientation = QuaternionFromRollPitchYaw(0, 0, p.pose.yaw_rad);
    if (Status s = w->Write(gt); !s.ok())
      return Status::InvalidInput(path + ": VERTEX_SE2 A" + std::to_string(id) +
                                  ": " + s.message());
  }
  return Status::Ok();
}

// Odometry takes the time of the pose it ends at.
Status WriteOdometry(const std::string& path, const GoatsGraph& g,
                     DatasetWriter* w) {
  for (const Edge& e : g.edges) {
    if (e.j != e.i + 1 || !g.poses.count(e.j))
      return Status::InvalidInput(Where(path, e.line, "Aj") +
                                  "odometry must link consecutive known poses");
    Odometry2dRecord o;
    o.t = Time::FromSeconds(g.poses.at(e.j).t_s);
    o.delta = Eigen::Vector3d(e.v[0], e.v[1], e.v[2]);
    o.covariance << e.v[3], e.v[4], e.v[5], e.v[4], e.v[6], e.v[7], e.v[5],
        e.v[7], e.v[8];
    if (Status s = w->Write(o); !s.ok())
      return Status::InvalidInput(Where(path, e.line) + s.message());
  }
  return Status::Ok();
}

// Ranges in pose order (stable: file order within a pose), each at the time
// of its pose.
Status WriteRanges(const std::string& path, GoatsGraph* g, DatasetWriter* w) {
  std::stable_sort(
      g->ranges.begin(), g->ranges.end(),
      [&](const Range& a, const Range& b) { return a.pose < b.pose; });
  for (const Range& r : g->ranges) {
    if (!g->poses.count(r.pose))
      return Status::InvalidInput(Where(path, r.line, "Ai") + "unknown pose");
    if (!g->beacons.count(r.beacon))
      return Status::InvalidInput(Where(path, r.line, "Lk") + "unknown beacon");
    LblRangeRecord l{Time::FromSeconds(g->poses.at(r.pose).t_s), r.beacon,
                     r.range, std::sqrt(r.var)};
    if (Status s = w->Write(l); !s.ok())
      return Status::InvalidInput(Where(path, r.line) + s.message());
  }
  return Status::Ok();
}

}  // namespace

Status ImportGoats(const ImportRequest& req, ImportSummary* sum) {
  GoatsGraph g;
  Status s = ReadGraph(req.in_path, &g);
  if (!s.ok()) return s;
  if (g.poses.empty())
    return Status::InvalidInput(req.in_path +
                                ": no VERTEX_SE2 reference poses");
  auto w = DatasetWriter::Create(req.out_dir, GoatsManifest(req, g), &s);
  if (!w) return s;
  if (s = WriteGroundTruth(req.in_path, g, w.get()); !s.ok()) return s;
  if (s = WriteOdometry(req.in_path, g, w.get()); !s.ok()) return s;
  if (s = WriteRanges(req.in_path, &g, w.get()); !s.ok()) return s;
  sum->records["groundtruth"] = static_cast<long>(g.poses.size());
  sum->records["odometry2d"] = static_cast<long>(g.edges.size());
  sum->records["lbl"] = static_cast<long>(g.ranges.size());
  return w->Finish();
}

}  // namespace auvslam
