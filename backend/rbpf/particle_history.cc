#include "backend/rbpf/particle_history.h"

#include <algorithm>
#include <limits>

namespace auvslam {

void ParticleHistory::Record(Node leaf, const Eigen::Vector2f& xy) {
  Segment& s = At(leaf);
  const uint32_t step = steps() - 1;
  if (s.xy.empty()) s.first_step = step;
  if (s.first_step + s.xy.size() == step + 1)
    s.xy.back() = xy;  // same step again
  else
    s.xy.push_back(xy);
}

void ParticleHistory::Record(Node leaf, const Eigen::Vector2f& xy,
                             float yaw_rad) {
  Record(leaf, xy);
  Segment& s = seg_[leaf];
  s.yaw.resize(s.xy.size());
  s.yaw.back() = yaw_rad;
}

void ParticleHistory::RecordAux(Node leaf, const Eigen::Vector2f& v) {
  Segment& s = seg_[leaf];
  s.aux.resize(s.xy.size());
  s.aux.back() = v;
}

int ParticleHistory::AddPing(std::shared_ptr<const PingGeometry> ping,
                             const PingPlace& place) {
  pings_.push_back(std::move(ping));
  place_.push_back(place);
  ping_step_.push_back(steps() - 1);
  step_ping_.back() = static_cast<int32_t>(pings_.size() - 1);
  return static_cast<int>(pings_.size() - 1);
}

ParticleHistory::Node ParticleHistory::OwnerOf(const AncestryTree& tree, Node n,
                                               uint32_t step) const {
  for (; n != AncestryTree::kNone; n = tree.parent(n)) {
    if (static_cast<size_t>(n) >= seg_.size()) continue;
    const Segment& s = seg_[n];
    if (!s.xy.empty() && s.first_step <= step &&
        step < s.first_step + s.xy.size())
      return n;
  }
  return AncestryTree::kNone;
}

void ParticleHistory::Merge(Node child, Node into) {
  Segment& c = At(child);
  Segment& p = At(into);
  if (p.xy.empty()) p.first_step = c.first_step;
  // A child recorded at the parent's last step again (the step was
  // recorded anew after resampling) replaces the parent's entry there. A
  // child without records (resampled again before the next step) adds
  // nothing.
  if (!c.xy.empty() && !p.xy.empty() &&
      c.first_step < p.first_step + p.xy.size()) {
    const size_t keep =
        c.first_step > p.first_step ? c.first_step - p.first_step : 0;
    p.xy.resize(keep);
    if (!p.yaw.empty()) p.yaw.resize(keep);
    if (!p.aux.empty()) p.aux.resize(keep);
  }
  p.xy.insert(p.xy.end(), c.xy.begin(), c.xy.end());
  p.yaw.insert(p.yaw.end(), c.yaw.begin(), c.yaw.end());
  p.aux.insert(p.aux.end(), c.aux.begin(), c.aux.end());
  std::vector<Eigen::Vector2f>().swap(c.xy);
  std::vector<float>().swap(c.yaw);
  std::vector<Eigen::Vector2f>().swap(c.aux);
  c.first_step = 0;
}

void ParticleHistory::Remove(Node node) {
  Segment& s = At(node);
  std::vector<Eigen::Vector2f>().swap(s.xy);
  std::vector<float>().swap(s.yaw);
  std::vector<Eigen::Vector2f>().swap(s.aux);
  s.first_step = 0;
}

void ParticleHistory::Relabel(const std::vector<Node>& new_id) {
  std::vector<Segment> seg;
  for (size_t n = 0; n < seg_.size() && n < new_id.size(); ++n) {
    if (new_id[n] == AncestryTree::kNone) continue;
    if (seg.size() <= static_cast<size_t>(new_id[n])) seg.resize(new_id[n] + 1);
    seg[new_id[n]] = std::move(seg_[n]);
  }
  seg_ = std::move(seg);
}

void ParticleHistory::PositionsAt(const AncestryTree& tree, Node leaf,
                                  const std::vector<uint32_t>& steps,
                                  Eigen::Vector2f* out) const {
  // The lineage's segments, root first: disjoint and in step order (a
  // child's segment starts after its parent's), so one forward walk.
  std::vector<const Segment*> segs;
  for (Node n = leaf; n != AncestryTree::kNone; n = tree.parent(n))
    if (static_cast<size_t>(n) < seg_.size() && !seg_[n].xy.empty())
      segs.push_back(&seg_[n]);
  std::reverse(segs.begin(), segs.end());
  size_t j = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    while (j + 1 < segs.size() && segs[j + 1]->first_step <= steps[k]) ++j;
    const Segment* s = j < segs.size() ? segs[j] : nullptr;
    if (s && s->first_step <= steps[k] &&
        steps[k] < s->first_step + s->xy.size())
      out[k] = s->xy[steps[k] - s->first_step];
    else
      out[k] =
          Eigen::Vector2f::Constant(std::numeric_limits<float>::quiet_NaN());
  }
}

ParticleHistory::Node ParticleHistory::SettledAncestor(const AncestryTree& tree,
                                                       Node n,
                                                       uint32_t step) const {
  for (; n != AncestryTree::kNone; n = tree.parent(n))
    if (static_cast<size_t>(n) < seg_.size() && !seg_[n].xy.empty() &&
        seg_[n].first_step <= step)
      return n;
  return AncestryTree::kNone;
}

template <class T>
std::vector<T> ParticleHistory::Concatenate(const AncestryTree& tree, Node leaf,
                                            std::vector<T> Segment::*channel,
                                            const T& zero) const {
  std::vector<Node> lineage = tree.Path(leaf);
  std::reverse(lineage.begin(), lineage.end());
  std::vector<T> path;
  path.reserve(steps());
  for (Node n : lineage) {
    if (static_cast<size_t>(n) >= seg_.size() || seg_[n].xy.empty()) continue;
    const Segment& s = seg_[n];
    const std::vector<T>& v = s.*channel;
    if (s.first_step > path.size())
      path.resize(s.first_step, path.empty() ? zero : path.back());
    path.resize(s.first_step);
    path.insert(path.end(), v.begin(), v.end());
  }
  path.resize(steps(), path.empty() ? zero : path.back());
  return path;
}

std::vector<Eigen::Vector2f> ParticleHistory::Path(const AncestryTree& tree,
                                                   Node leaf) const {
  return Concatenate(tree, leaf, &Segment::xy, Eigen::Vector2f::Zero().eval());
}

std::vector<float> ParticleHistory::YawPath(const AncestryTree& tree,
                                            Node leaf) const {
  return Concatenate(tree, leaf, &Segment::yaw, 0.0f);
}

std::vector<Eigen::Vector2f> ParticleHistory::AuxPath(const AncestryTree& tree,
                                                      Node leaf) const {
  return Concatenate(tree, leaf, &Segment::aux, Eigen::Vector2f::Zero().eval());
}

size_t ParticleHistory::MemoryBytes() const {
  size_t b = seg_.capacity() * sizeof(Segment) + step_ping_.capacity() * 4 +
             ping_step_.capacity() * 4 + place_.capacity() * sizeof(PingPlace);
  for (const Segment& s : seg_)
    b += s.xy.capacity() * sizeof(Eigen::Vector2f) +
         s.yaw.capacity() * sizeof(float) +
         s.aux.capacity() * sizeof(Eigen::Vector2f);
  for (const auto& p : pings_) b += p->size() * 16 + sizeof(PingGeometry);
  return b;
}

}  // namespace auvslam
