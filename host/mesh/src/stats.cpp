#include "hapticsim/mesh/stats.hpp"

#include <algorithm>
#include <limits>
#include <vector>

namespace hapticsim::mesh {

MeshStats compute_stats(const Mesh& m) {
  MeshStats s;
  s.nodes = m.node_count();
  s.edges = m.edge_count();
  s.half_springs = m.half_spring_count();
  s.faces = m.face_count();
  s.euler_characteristic = static_cast<long>(s.nodes) - static_cast<long>(s.edges) + static_cast<long>(s.faces);
  if (s.edges > 0) {
    s.edge_min = std::numeric_limits<double>::infinity();
    double sum = 0;
    for (std::size_t e = 0; e < s.edges; ++e) {
      const double l = norm(m.position[m.hs_origin[2 * e]] - m.position[m.hs_origin[2 * e + 1]]);
      s.edge_min = std::min(s.edge_min, l);
      s.edge_max = std::max(s.edge_max, l);
      sum += l;
      if (is_boundary_edge(m, static_cast<Index>(e))) ++s.boundary_edges;
    }
    s.edge_mean = sum / static_cast<double>(s.edges);
  }
  std::vector<char> seen(s.half_springs, 0);
  for (std::size_t h = 0; h < s.half_springs; ++h) {
    if (m.hs_face[h] != kNone || seen[h] != 0) continue;
    ++s.boundary_loops;
    Index g = static_cast<Index>(h);
    while (seen[g] == 0) {
      seen[g] = 1;
      g = m.hs_next[g];
    }
  }
  for (double mass : m.mass) s.total_mass += mass;
  if (s.nodes > 0) {
    s.bbox_min = s.bbox_max = m.position[0];
    for (const Vec3d& p : m.position) {
      s.bbox_min = {std::min(s.bbox_min.x, p.x), std::min(s.bbox_min.y, p.y), std::min(s.bbox_min.z, p.z)};
      s.bbox_max = {std::max(s.bbox_max.x, p.x), std::max(s.bbox_max.y, p.y), std::max(s.bbox_max.z, p.z)};
    }
  }
  return s;
}

}  // namespace hapticsim::mesh
