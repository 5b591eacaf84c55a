// `rbpf-traj`: BPSLAM with trajectory maps and Gaussian-process regression
// (Barkby et al. 2012 in full): the shared particle filter (rbpf_filter.h) with
// the trajectory map (trajectory_map.h), and each swath raytraced into depth
// observations with depth-only uncertainty (§3.7, frontend/swath_raytrace.h).
#include <memory>

#include "backend/backend.h"
#include "backend/rbpf/rbpf_filter.h"
#include "backend/rbpf/trajectory_map.h"
#include "datasets/config_binder.h"
#include "frontend/backend_common.h"
#include "frontend/swath_raytrace.h"

namespace auvslam {
namespace {

struct RbpfTrajOptions {
  BathymetricRbpfOptions filter;
  TrajectoryMapOptions map;
  bool raytrace = true;  // §3.7; false: beams projected with their range noise
  SwathRaytraceOptions raytracing;
  double selection_cell_m =
      1.0;  // grid cell of the offline final selection (Algorithm 5)
  RbpfTrajOptions() {
    filter.range_std_fraction = 0.015;  // §4.1: 1.5 % of the range
  }
  template <class B>
  void Bind(B& b) {
    filter.Bind(b);
    map.Bind(b);
    b.Field("raytrace", &raytrace);
    b.Section("raytracing", [&] { raytracing.Bind(b); });
    b.Field("selection_cell_m", &selection_cell_m);
    // The raytracing checks name the section.
    b.Check(raytracing.length_rad > 0, "raytracing", "length_rad must be > 0");
    b.Check(raytracing.train_window > 0, "raytracing",
            "train_window must be > 0");
    b.Check(raytracing.samples >= 3, "raytracing", "samples must be >= 3");
    b.Check(selection_cell_m > 0, "selection_cell_m", "must be > 0");
    // The GP training places logged soundings at each particle's past
    // positions without its heading, so only the DVL scale is modelled.
    const NavigationErrorOptions& e = filter.errors;
    b.Check(e.heading_bias_std_deg == 0 && e.compass_deviation_std_deg == 0 &&
                e.heading_gm_std_deg == 0,
            "heading_bias_std_deg",
            "rbpf-traj models no heading errors (set it, "
            "compass_deviation_std_deg and heading_gm_std_deg to 0; rbpf-grid "
            "models them)");
  }
};

class RbpfTrajBackend : public BathymetricRbpf {
 public:
  Status DescribeConfig(const YamlMap& c, std::string* yaml) const override {
    return DescribeOptions<decltype(o_)>(c, yaml);
  }
  Status Start(const BackendContext& c) override {
    if (Status s = LoadOptions(c.config, &o_); !s.ok()) return s;
    auto map = std::make_unique<TrajectoryMap>(o_.map, &history());
    map_ = map.get();
    return StartFilter("rbpf-traj", c, o_.filter, std::move(map));
  }

 private:
  double SelectionCellM() const override { return o_.selection_cell_m; }

  PingGeometry Geometry(const MultibeamPing& ping) const override {
    if (!o_.raytrace) return BathymetricRbpf::Geometry(ping);
    const Eigen::Quaterniond q = QuaternionFromRollPitchYaw(
        nav().rpy_rad(0), nav().rpy_rad(1), nav().rpy_rad(2));
    const Eigen::Matrix3d R = q.toRotationMatrix() * mount_rotation();
    const Eigen::Vector3d lever = q * mount().lever_arm_m;
    beams_.clear();
    for (size_t b = 0; b < ping.beams.size(); b += options().beam_stride) {
      const MultibeamBeam& beam = ping.beams[b];
      if (beam.quality <= 0 || beam.range_m <= 0) continue;
      beams_.push_back({beam.across_rad, beam.along_rad, beam.range_m,
                        options().range_std_fraction * beam.range_m});
    }
    RaytraceSwath(beams_, R, o_.raytracing, &traced_);
    PingGeometry g;
    g.t = ping.t;
    for (const DepthSounding& s : traced_) {
      const Eigen::Vector3d v = lever + s.offset_m;
      g.offset.emplace_back(static_cast<float>(v.x()),
                            static_cast<float>(v.y()));
      g.depth.push_back(static_cast<float>(nav().depth_m + v.z()));
      g.var.push_back(static_cast<float>(
          s.depth_var_m2 + nav().depth_std_m * nav().depth_std_m + 1e-6));
      ++raytraced_[s.raytraced];
    }
    return g;
  }

  void ReleaseWeightingData() override { map_->ReleaseFits(); }

  void AddMapCounters(std::map<std::string, double>* c) const override {
    const auto& k = map_->counters();
    (*c)["gp_length_m"] = map_->hyperparameters().length_m;
    (*c)["gp_sigma0"] = map_->hyperparameters().sigma0;
    (*c)["gp_noise_std_m"] = map_->hyperparameters().noise_std_m;
    (*c)["gp_relearns"] = k.relearns;
    (*c)["gp_fits"] = k.fits;
    (*c)["gp_fit_cache_hits"] = k.cache_hits;
    (*c)["gp_own_fits"] = k.own_fits;
    (*c)["gp_groups_per_ping"] =
        k.prepared ? static_cast<double>(k.groups) / k.prepared : 0.0;
    (*c)["raytraced_fraction"] = raytraced_[0] + raytraced_[1] > 0
                                     ? static_cast<double>(raytraced_[1]) /
                                           (raytraced_[0] + raytraced_[1])
                                     : 0.0;
  }

  RbpfTrajOptions o_;
  TrajectoryMap* map_ = nullptr;  // owned by the base
  mutable std::vector<SwathBeam> beams_;
  mutable std::vector<DepthSounding> traced_;
  mutable long raytraced_[2] = {0, 0};
};

}  // namespace

AUVSLAM_REGISTER_BACKEND_IF(
    "rbpf-traj",
    "bathymetric RBPF-SLAM with trajectory maps and GP "
    "regression (BPSLAM trajectory, Barkby et al. 2012)",
    RbpfTrajBackend,
    [](const Manifest& m) { return m.Has(StreamKind::kMultibeam); });

}  // namespace auvslam
