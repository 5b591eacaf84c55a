// auvslam posegraph --input FILE --output FILE [--init odometry|chordal]
//                   [--cost geodesic|chordal] [--robust none|huber|cauchy|dcs]
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "backend/posegraph/solver.h"
#include "datasets/dataset.h"
#include "tools/cli_common.h"

namespace auvslam {

RunFunction AddPoseGraphCommand(CLI::App* sub) {
  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  auto o = std::make_shared<PoseGraphOptions>();
  sub->add_option("--input", *in, "Pose graph: g2o (VERTEX_SE2/EDGE_SE2, VERTEX_SE3:QUAT/EDGE_SE3:QUAT) or TORO (VERTEX2/EDGE2, VERTEX3/EDGE3)")
      ->required();
  sub->add_option("--output", *out, "Optimised graph, g2o")->required();
  sub->add_option("--init", o->init, "odometry (chain the i -> i+1 edges, default), chordal (Carlone et al. 2015) or input")
      ->check(CLI::IsMember({"odometry", "chordal", "input"}));
  sub->add_option("--cost", o->cost, "geodesic (g2o chi^2, default) or chordal (the SE-Sync objective)")
      ->check(CLI::IsMember({"geodesic", "chordal"}));
  sub->add_option("--robust", o->robust, "Kernel on loop closures: none (default), huber, cauchy, dcs")
      ->check(CLI::IsMember({"none", "huber", "cauchy", "dcs"}));
  sub->add_option("--robust-scale", o->robust_scale, "Kernel scale (0: default, see docs)");
  sub->add_option("--max-iterations", o->max_iterations, "Levenberg-Marquardt iterations (default 200)");
  sub->add_option("--threads", o->threads, "Threads (default 2; results do not depend on it)");
  sub->footer("Prints one JSON object: poses, edges, dimension, init, cost_type, initial_cost, final_cost\n"
              "(sum r^T Omega r, no 1/2), sesync_cost (SE-Sync objective of the result), iterations,\n"
              "solve_seconds, termination.");
  return [in, out, o]() {
    PoseGraph g;
    Status s = ReadPoseGraph(*in, &g);
    if (!s.ok()) return ReportStatus("posegraph", s);
    PoseGraphSummary sum;
    s = OptimizePoseGraph(*o, &g, &sum);
    if (!s.ok()) return ReportStatus("posegraph", s);
    if (sum.termination == "FAILURE")
      return ReportStatus("posegraph", Status::RunFailed("solver failed: " + sum.message));
    s = WriteFileAtomically(*out, PoseGraphToG2o(g));
    if (!s.ok()) return ReportStatus("posegraph", s);
    nlohmann::json j;
    j["poses"] = sum.poses;
    j["edges"] = sum.edges;
    j["dimension"] = sum.dimension;
    j["init"] = sum.init;
    j["cost_type"] = sum.cost_type;
    j["initial_cost"] = sum.initial_cost;
    j["final_cost"] = sum.final_cost;
    j["sesync_cost"] = sum.sesync_cost;
    j["iterations"] = sum.iterations;
    j["solve_seconds"] = sum.solve_seconds;
    j["termination"] = sum.termination;
    std::cout << j.dump() << "\n";
    return 0;
  };
}

}  // namespace auvslam
