// Level-n rings of a node set ([0052], [0064], Fig. 7): X itself (level 0), its level-one-connected
// nodes (level 1), their further neighbours (level 2) and so on. Method 300 limits its force and
// displacement work to these sets, so a query costs time proportional to the ring, not the mesh.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

// The result: nodes grouped by level, level k = nodes[level_begin[k] .. level_begin[k+1]).
// Within a level, nodes appear in breadth-first discovery order (deterministic).
struct Rings {
  std::vector<Index> nodes;
  std::vector<std::uint32_t> level_begin;  // levels() + 1 entries

  [[nodiscard]] std::size_t levels() const { return level_begin.empty() ? 0 : level_begin.size() - 1; }
  [[nodiscard]] std::span<const Index> level(std::size_t k) const {
    return {nodes.data() + level_begin[k], nodes.data() + level_begin[k + 1]};
  }
};

inline constexpr std::uint32_t kAllLevels = 0xFFFFFFFFu;

// Reusable workspace: one visit stamp per node, allocated once (O(N) the first time and when the mesh
// grows) and never cleared, a fresh stamp value per query instead. Not thread-safe; one per thread.
class RingFinder {
 public:
  // Fills `out` with levels 0 .. max_level of the seed set (duplicates in `seeds` are dropped; level 0
  // keeps the first occurrence order). Stops early when a level comes out empty, so the last level is
  // never empty. max_level = kAllLevels walks the whole connected component.
  // Throws std::out_of_range naming the seed if a seed is not a node of `m`.
  // Time O(sum of degrees of the returned nodes) plus O(N) on first use; no allocation once `out`
  // and the workspace have grown to size.
  void find(const Mesh& m, std::span<const Index> seeds, std::uint32_t max_level, Rings& out);

  // The edge springs of a node set, e.g. a patch (DESIGN.md: the patch holds every spring among its
  // nodes and the springs from them to the next ring): `inner` gets each edge with both ends in
  // `nodes` once, `crossing` each half-spring leaving the set (initial node inside, terminal outside,
  // so terminal_node() is the outside end). Outputs are cleared first; order follows `nodes` and the
  // counter-clockwise rotation. Throws std::out_of_range for a node not in `m`.
  // O(sum of degrees of `nodes`), no allocation once the outputs have grown.
  void springs_of(const Mesh& m, std::span<const Index> nodes, std::vector<Index>& inner, std::vector<Index>& crossing);

 private:
  std::uint32_t next_epoch(std::size_t n);
  std::vector<std::uint32_t> stamp_;
  std::uint32_t epoch_ = 0;
};

}  // namespace hapticsim::mesh
