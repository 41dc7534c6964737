// Small helpers shared by the physics tests.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <vector>

#include "hapticsim/physics/grid_meshes.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics::testing {

inline SpringSystem grid_system(std::uint32_t nx, std::uint32_t ny, const Material& m = {}, double edge = 1e-3) {
  const TriangleMesh mesh = make_grid(nx, ny, edge);
  return build_spring_system(mesh.positions, mesh.triangles, m);
}

inline std::uint32_t centre(std::uint32_t nx, std::uint32_t ny) { return (ny / 2) * nx + nx / 2; }

// Breadth-first edge distance from `sources`, computed independently of the propagator.
inline std::vector<std::uint32_t> bfs_levels(const SpringSystem& s, const std::vector<std::uint32_t>& sources) {
  std::vector<std::uint32_t> lv(s.node_count(), std::numeric_limits<std::uint32_t>::max());
  std::deque<std::uint32_t> q;
  for (const std::uint32_t x : sources) {
    lv[x] = 0;
    q.push_back(x);
  }
  while (!q.empty()) {
    const std::uint32_t n = q.front();
    q.pop_front();
    for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
      const std::uint32_t j = s.adj_node[k];
      if (lv[j] == std::numeric_limits<std::uint32_t>::max()) {
        lv[j] = lv[n] + 1;
        q.push_back(j);
      }
    }
  }
  return lv;
}

}  // namespace hapticsim::physics::testing
