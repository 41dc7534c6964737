// Summary numbers of a mesh for reports and sanity checks (hapticsim-scene-info prints them).
#pragma once

#include <cstddef>

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

struct MeshStats {
  std::size_t nodes = 0, edges = 0, half_springs = 0, faces = 0;
  std::size_t boundary_edges = 0;
  std::size_t boundary_loops = 0;
  long euler_characteristic = 0;  // V - E + F: 2 for a closed sphere, 1 for a disc
  double edge_min = 0, edge_mean = 0, edge_max = 0;  // current edge lengths (m)
  double total_mass = 0;                             // kg
  Vec3d bbox_min{}, bbox_max{};                      // of current positions (m)
};

// O(N + H) time, O(H) memory (boundary loop marks).
[[nodiscard]] MeshStats compute_stats(const Mesh& m);

}  // namespace hapticsim::mesh
