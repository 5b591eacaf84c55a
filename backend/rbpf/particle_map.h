// The map plug-ins of the lineage particle filter (lineage_filter.h). Every
// map keeps per-node data that follows the ancestry tree
// (filters/ancestry_tree.h) through the Listener callbacks, so particle
// maps are shared, never copied (LineageMap). A bathymetric ParticleMap
// also scores a ping against one particle's map and inserts a ping into
// it: the grid map (dp_grid_map.h) and the trajectory map of Barkby et al.
// 2012 (trajectory_map.h) are the two implementations.
#ifndef AUVSLAM_BACKEND_RBPF_PARTICLE_MAP_H_
#define AUVSLAM_BACKEND_RBPF_PARTICLE_MAP_H_

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "backend/backend.h"
#include "filters/ancestry_tree.h"

namespace auvslam {

// One ping's soundings relative to the vehicle's horizontal position. The
// attitude and depth are the shared navigation filter's (Barkby et al. 2012
// §3.1), so the geometry is the same for every particle; a particle at (x, y)
// puts sounding b at (x, y) + offset[b]. A filter whose particles correct
// the heading rotates the offsets about the vehicle by the particle's
// heading less `heading_rad` before scoring or inserting.
struct PingGeometry {
  Time t;
  float heading_rad = 0;  // the heading the offsets were computed with
  std::vector<Eigen::Vector2f> offset;  // world-frame horizontal offset, m
  std::vector<float> depth;             // world depth of the sounding (down), m
  std::vector<float> var;               // depth variance of the sounding, m^2
  size_t size() const { return depth.size(); }
};

// What the lineage filter needs of any map: the tree callbacks, the map of
// one particle for the result, and its size for the counters.
class LineageMap : public AncestryTree::Listener {
 public:
  // The map of `leaf` as a grid.
  virtual GridMap Render(const AncestryTree& tree,
                         AncestryTree::Node leaf) const = 0;
  // Current memory held by map data, bytes (approximate, allocations).
  virtual size_t MemoryBytes() const = 0;
  // Number of per-node entries held (cells x lineages).
  virtual size_t Entries() const = 0;
};

class ParticleMap : public LineageMap {
 public:
  // For each sounding b of `ping` as seen by the particle at `xy` whose
  // leaf is `leaf`: the log-likelihood of the sounding given the particle's
  // map in loglik[b] and |observed - predicted| in diff[b], or NaN in both
  // where the particle's map has not observed that place. Returns how many
  // soundings were scored. Thread-safe (const).
  // `active` (optional, one flag per sounding): soundings flagged 0 are not
  // looked up (NaN), see ActiveSoundings.
  virtual int Score(const AncestryTree& tree, AncestryTree::Node leaf,
                    const Eigen::Vector2d& xy, const PingGeometry& ping,
                    float* loglik, float* diff,
                    const char* active = nullptr) const = 0;
  // Called once per ping before the particles are scored (not
  // concurrently with Score), with every particle's leaf and position: a
  // map may share work between particles here. Returns false when the map
  // declines to weight this ping at all (Barkby et al. 2012 Algorithm 3 line
  // 21).
  virtual bool Prepare(const AncestryTree& tree,
                       const std::vector<Eigen::Vector2d>& xy,
                       const PingGeometry& ping, int threads) {
    (void)tree, (void)xy, (void)ping, (void)threads;
    return true;
  }
  // Flags the soundings that could fall on observed map for some particle
  // inside [lo, hi] (the cloud's bounding box); 0 only where no lineage has
  // observed any cell the sounding can reach, so skipping them is exact.
  virtual void ActiveSoundings(const PingGeometry& ping,
                               const Eigen::Vector2d& lo,
                               const Eigen::Vector2d& hi,
                               std::vector<char>* active) const {
    (void)lo, (void)hi;
    active->assign(ping.size(), 1);
  }
  // Adds the ping, placed at `xy`, to the map of `leaf` (leaf data only).
  virtual void Insert(AncestryTree::Node leaf, const Eigen::Vector2d& xy,
                      const PingGeometry& ping) = 0;
  // Inserts the ping for several nodes, in the given order (nodes distinct),
  // on up to `threads` threads; the result must not depend on `threads`.
  virtual void InsertMany(
      const std::vector<std::pair<AncestryTree::Node, Eigen::Vector2d>>& owners,
      const PingGeometry& ping, int threads) {
    (void)threads;
    for (const auto& [node, xy] : owners) Insert(node, xy, ping);
  }
};

}  // namespace auvslam

#endif  // AUVSLAM_BACKEND_RBPF_PARTICLE_MAP_H_
