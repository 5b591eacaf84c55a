// The one backend interface. Every SLAM backend (dead reckoning, EKF
// families, particle filters, pose-graph smoothers) is created by name from
// the registry, receives the frontend's time-ordered output stream through
// Process(), and returns one BackendResult. A backend that has no use for an
// event kind ignores it explicitly in its Process(); there is no other way
// in, so every backend sees exactly the same evidence.
//
// Adding a backend: a folder backend/NAME/ with a class implementing
// Backend, and one AUVSLAM_REGISTER_BACKEND line (see backend/dr/).
#ifndef AUVSLAM_BACKEND_BACKEND_H_
#define AUVSLAM_BACKEND_BACKEND_H_

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "datasets/manifest.h"
#include "datasets/stamped_pose.h"
#include "datasets/status.h"
#include "datasets/yaml_config.h"
#include "frontend/frontend.h"

namespace auvslam {

// Everything a backend is told before the stream starts.
struct BackendContext {
  // The run's dataset, opened once (set before Start). A backend reads its
  // directory and manifest (beacons, mounts, frames) from it; the data
  // reaches it only through Process().
  const Dataset* dataset = nullptr;
  const Manifest& manifest() const { return dataset->manifest(); }
  StartPose start;    // the same for every backend
  uint64_t seed = 1;  // the only source of randomness
  int threads = 1;    // results must not depend on it
  // The backend's own section of the run config (may be empty); the backend
  // must read it strictly (unknown keys are errors).
  YamlMap config;
};

// A map for the report: a regular grid (bathymetric depth in metres, or
// occupancy probability), cell (i, j) at x0 + i*cell, y0 + j*cell.
struct GridMap {
  std::string kind;  // "bathymetry" | "occupancy"
  double x0_m = 0, y0_m = 0, cell_m = 1;
  int nx = 0, ny = 0;
  std::vector<double> values;  // row-major by j; NaN = unobserved
  // The standard deviation of each cell's value (bathymetry: of its depth
  // estimate, m), as `values`; empty when the map has none.
  std::vector<double> std_m;
};

// How a run went. A backend whose run failed says so through Finish's
// Status (RunFailed), the one failure channel; `message` is a caveat of a
// run that counts.
struct BackendSummary {
  std::string message;
  std::map<std::string, double>
      counters;  // e.g. "loop_closures_used", "particles"
  double runtime_s = 0;
};

// The particle cloud at one instant (particle filters), for reports.
struct CloudSnapshot {
  Time t;
  std::vector<Eigen::Vector2f> xy;  // particle positions, world frame, m
};

// The motion of a moving map frame (the `iceberg` backend: the ice) as the
// backend estimated it, at one instant: the frame's planar pose in the world,
// its velocity in its own axes, and the spread of each over the particles.
struct IceEstimateSample {
  Time t;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();      // x_m, y_m, yaw_rad
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // u_mps, v_mps, r_radps
  Eigen::Vector3d velocity_std = Eigen::Vector3d::Zero();  // same units
};

// What a backend mapping in a moving frame adds to its result: the vehicle's
// trajectory in that frame (the map's frame) and the frame's motion.
struct IceEstimate {
  std::vector<StampedPose> trajectory_ice;
  std::vector<IceEstimateSample> samples;
};

// A file a backend's options ask for beside the run's standard outputs
// (e.g. posegraph's export_graph), written by the run with them: `path` is
// relative to the run's output directory and stays inside it (the run
// refuses any other), staged and committed with the other files.
struct BackendFile {
  std::string path;
  std::string contents;
};

struct BackendResult {
  std::vector<StampedPose> trajectory;  // world frame
  // Only from a backend that maps in a moving frame (then `map` is in it).
  std::optional<IceEstimate> ice;
  std::optional<GridMap> map;
  std::vector<CloudSnapshot> clouds;  // empty unless the backend has particles
  // (t s, NIS / dof) of every applied measurement update, for filters that
  // report innovation consistency (empty otherwise).
  std::vector<std::array<double, 2>> nis_over_time;
  // (t s, effective sample size / N, 1 if it resampled else 0) at every
  // weighting of a particle filter (empty otherwise).
  std::vector<std::array<double, 3>> ess_over_time;
  std::vector<BackendFile> files;  // empty unless the options ask for one
  BackendSummary summary;
};

class Backend {
 public:
  virtual ~Backend() = default;
  Backend() = default;
  Backend(const Backend&) = delete;
  Backend& operator=(const Backend&) = delete;

  // Called once before the stream. An error status stops the run (exit 2
  // for bad config, 1 for failures).
  virtual Status Start(const BackendContext& context) = 0;
  // One call per frontend output, in time order.
  virtual void Process(const FrontendEvent& event) = 0;
  // After the last event: the result. RunFailed when the run failed
  // (diverged, solver failure): `result` is then not used.
  virtual Status Finish(BackendResult* result) = 0;
  // The effective options (defaults + `config`, its section of the run
  // config) as YAML, for `run --print-config`; empty for a backend without
  // options. Errors as Start() would report them.
  virtual Status DescribeConfig(const YamlMap& config,
                                std::string* yaml) const {
    (void)config;
    yaml->clear();
    return Status::Ok();
  }
};

using BackendFactory = std::function<std::unique_ptr<Backend>()>;
// Whether a backend has what it needs in a dataset (its streams); `compare`
// runs, by default, every registered backend that applies.
using BackendApplies = std::function<bool(const Manifest&)>;

class BackendRegistry {
 public:
  static BackendRegistry& Get();
  // `applies` empty: the backend applies to every dataset.
  bool Register(const std::string& name, const std::string& description,
                BackendFactory factory, BackendApplies applies = nullptr);
  std::unique_ptr<Backend> Create(const std::string& name) const;
  std::vector<std::string> Names() const;
  std::string Description(const std::string& name) const;
  bool Applies(const std::string& name, const Manifest& manifest) const;

 private:
  struct Entry {
    std::string description;
    BackendFactory factory;
    BackendApplies applies;
  };
  std::map<std::string, Entry> entries_;
};

// One line per backend, in its own .cc: registers at static-init time. The
// backend library is linked whole (CMake) so registrations are never dropped.
#define AUVSLAM_REGISTER_BACKEND(NAME, DESCRIPTION, CLASS)               \
  static const bool auvslam_backend_registered_##CLASS =                 \
      ::auvslam::BackendRegistry::Get().Register(NAME, DESCRIPTION, [] { \
        return std::unique_ptr<::auvslam::Backend>(new CLASS());         \
      })
// The same, for a backend that needs some streams: APPLIES is a callable
// bool(const Manifest&).
#define AUVSLAM_REGISTER_BACKEND_IF(NAME, DESCRIPTION, CLASS, APPLIES)     \
  static const bool auvslam_backend_registered_##CLASS =                   \
      ::auvslam::BackendRegistry::Get().Register(                          \
          NAME, DESCRIPTION,                                               \
          [] { return std::unique_ptr<::auvslam::Backend>(new CLASS()); }, \
          APPLIES)

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_BACKEND_H_
