// What every particle filter map is built from: the shared, read-only
// multibeam log (Barkby et al. 2012 §3.2: "a common log of bathymetric
// observations"), and per ancestry-tree node the trajectory segment it owns
// (positions at consecutive steps). A particle's trajectory is its root-to-leaf
// segments concatenated (Fig. 1); the pings a node contributed to a map are the
// logged pings whose step falls in its segment, so maps need no per-node
// lists of their own: a node's map entries can always be recomputed.
#ifndef AUVSLAM_BACKEND_RBPF_PARTICLE_HISTORY_H_
#define AUVSLAM_BACKEND_RBPF_PARTICLE_HISTORY_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "backend/rbpf/particle_map.h"
#include "filters/ancestry_tree.h"

namespace auvslam {

// Where the cloud was when a ping was taken: every particle's position at
// that step, now and later (descendants inherit it), lies within
// cloud_radius_m of cloud_mean. `dr` is the dead-reckoned position.
struct PingPlace {
  Eigen::Vector2f cloud_mean = Eigen::Vector2f::Zero();
  float cloud_radius_m = 0;
  Eigen::Vector2f dr = Eigen::Vector2f::Zero();
};

class ParticleHistory {
 public:
  using Node = AncestryTree::Node;
  using PingPlace = ::auvslam::PingPlace;

  // Starts a new step (an instant at which every particle's position is
  // recorded); returns its index.
  uint32_t AddStep() {
    step_ping_.push_back(-1);
    return static_cast<uint32_t>(step_ping_.size() - 1);
  }
  uint32_t steps() const { return static_cast<uint32_t>(step_ping_.size()); }
  // Records the position of `leaf` at the current (last) step; a second call
  // at the same step replaces it.
  void Record(Node leaf, const Eigen::Vector2f& xy);
  // The same with a heading (filters whose particles hold [x, y, psi]; use
  // one form or the other for a whole run).
  void Record(Node leaf, const Eigen::Vector2f& xy, float yaw_rad);
  // A second planar vector of `leaf` at the current step, after its Record
  // there (e.g. iceberg's earth-frame position beside the ice-frame one);
  // a filter that uses it records it for every particle at every step.
  void RecordAux(Node leaf, const Eigen::Vector2f& v);
  // Logs a ping taken at the current step; returns its index.
  int AddPing(std::shared_ptr<const PingGeometry> ping,
              const PingPlace& place = PingPlace());
  const PingPlace& place(int k) const { return place_[k]; }
  int pings() const { return static_cast<int>(pings_.size()); }
  const PingGeometry& ping(int k) const { return *pings_[k]; }
  uint32_t ping_step(int k) const { return ping_step_[k]; }
  // Pings [0, inserted) have entered the maps (in log order).
  int inserted() const { return inserted_; }
  void SetInserted(int n) { inserted_ = n; }

  // The node of `leaf`'s lineage whose segment holds `step` (kNone if none).
  Node OwnerOf(const AncestryTree& tree, Node leaf, uint32_t step) const;
  Eigen::Vector2f PositionAt(Node owner, uint32_t step) const {
    const Segment& s = seg_[owner];
    return s.xy[step - s.first_step];
  }
  float YawAt(Node owner, uint32_t step) const {
    const Segment& s = seg_[owner];
    return s.yaw[step - s.first_step];
  }
  // Calls f(ping index, position) for every inserted ping in `node`'s segment.
  template <class F>
  void ForEachInsertedPing(Node node, const F& f) const {
    if (static_cast<size_t>(node) >= seg_.size()) return;
    const Segment& s = seg_[node];
    for (size_t k = 0; k < s.xy.size(); ++k) {
      const int p = step_ping_[s.first_step + k];
      if (p >= 0 && p < inserted_) f(p, s.xy[k]);
    }
  }
  // Tree changes (call after the map has handled them: it reads the segments).
  void Merge(Node child, Node into);
  void Remove(Node node);
  void Relabel(const std::vector<Node>& new_id);

  // Positions of `leaf`'s lineage at `steps` (ascending), as OwnerOf and
  // PositionAt would give them, walking the lineage once.
  void PositionsAt(const AncestryTree& tree, Node leaf,
                   const std::vector<uint32_t>& steps,
                   Eigen::Vector2f* out) const;
  // The deepest node of `leaf`'s lineage with a segment starting at or
  // before `step` (kNone if none): lineages through the same such node
  // have the same PositionsAt at every step up to `step`.
  Node SettledAncestor(const AncestryTree& tree, Node leaf,
                       uint32_t step) const;
  // Position at every step of the particle with leaf `leaf`.
  std::vector<Eigen::Vector2f> Path(const AncestryTree& tree, Node leaf) const;
  // Heading at every step (runs recorded with headings).
  std::vector<float> YawPath(const AncestryTree& tree, Node leaf) const;
  // RecordAux's vector at every step (runs that record it).
  std::vector<Eigen::Vector2f> AuxPath(const AncestryTree& tree,
                                       Node leaf) const;
  size_t MemoryBytes() const;

 private:
  struct Segment {
    uint32_t first_step = 0;
    std::vector<Eigen::Vector2f> xy;
    std::vector<float> yaw;  // empty unless recorded with headings
    std::vector<Eigen::Vector2f> aux;  // empty unless RecordAux is used
  };
  // One channel of the segments along `leaf`'s lineage, root first.
  template <class T>
  std::vector<T> Concatenate(const AncestryTree& tree, Node leaf,
                             std::vector<T> Segment::*channel,
                             const T& zero) const;
  Segment& At(Node n) {
    if (static_cast<size_t>(n) >= seg_.size()) seg_.resize(n + 1);
    return seg_[n];
  }
  std::vector<Segment> seg_;
  std::vector<int32_t> step_ping_;  // per step: the ping taken then, or -1
  std::vector<uint32_t> ping_step_;
  std::vector<PingPlace> place_;
  std::vector<std::shared_ptr<const PingGeometry>> pings_;
  int inserted_ = 0;
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_PARTICLE_HISTORY_H_
