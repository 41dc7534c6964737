#include "hapticsim/mesh/rings.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace hapticsim::mesh {

std::uint32_t RingFinder::next_epoch(std::size_t n) {
  if (stamp_.size() < n) stamp_.resize(n, epoch_);
  if (++epoch_ == 0) {  // wrapped: old stamps could collide with the new value
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    epoch_ = 1;
  }
  return epoch_;
}

void RingFinder::springs_of(const Mesh& m, std::span<const Index> nodes, std::vector<Index>& inner, std::vector<Index>& crossing) {
  const std::size_t n = m.node_count();
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i] >= n)
      throw std::out_of_range("RingFinder::springs_of: nodes[" + std::to_string(i) + "] = " + std::to_string(nodes[i]) +
                              ": expected a node index below " + std::to_string(n));
  // Two stamp values: `in` marks members, `done` members already walked (so a node listed twice is
  // walked once and the output keeps the order of `nodes`).
  const std::uint32_t in = next_epoch(n);
  const std::uint32_t done = next_epoch(n);
  inner.clear();
  crossing.clear();
  for (Index v : nodes) stamp_[v] = in;
  for (Index v : nodes) {
    if (stamp_[v] == done) continue;
    stamp_[v] = done;
    for_each_outgoing(m, v, [&](Index h) {
      const Index t = terminal_node(m, h);
      if (stamp_[t] != in && stamp_[t] != done) {
        crossing.push_back(h);
      } else if (v < t) {
        inner.push_back(edge_of(h));  // once per edge: from its smaller end
      }
    });
  }
}

void RingFinder::find(const Mesh& m, std::span<const Index> seeds, std::uint32_t max_level, Rings& out) {
  const std::size_t n = m.node_count();
  for (std::size_t i = 0; i < seeds.size(); ++i)
    if (seeds[i] >= n)
      throw std::out_of_range(std::string("RingFinder::find: seed ") + std::to_string(i) + " = node " + std::to_string(seeds[i]) +
                              std::string(": expected a node index below ") + std::to_string(n));
  next_epoch(n);
  out.nodes.clear();
  out.level_begin.clear();
  out.level_begin.push_back(0);
  for (Index s : seeds) {
    if (stamp_[s] == epoch_) continue;
    stamp_[s] = epoch_;
    out.nodes.push_back(s);
  }
  if (out.nodes.empty()) return;
  out.level_begin.push_back(static_cast<std::uint32_t>(out.nodes.size()));
  for (std::uint32_t level = 1; level <= max_level; ++level) {
    const std::uint32_t b = out.level_begin[level - 1], e = out.level_begin[level];
    for (std::uint32_t i = b; i < e; ++i) {
      for_each_outgoing(m, out.nodes[i], [&](Index h) {
        const Index t = terminal_node(m, h);
        if (stamp_[t] != epoch_) {
          stamp_[t] = epoch_;
          out.nodes.push_back(t);
        }
      });
    }
    if (out.nodes.size() == e) break;
    out.level_begin.push_back(static_cast<std::uint32_t>(out.nodes.size()));
    if (level == kAllLevels) break;
  }
}

}  // namespace hapticsim::mesh
