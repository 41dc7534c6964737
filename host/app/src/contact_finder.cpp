#include "hapticsim/app/contact_finder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/line_triangle.hpp"

namespace hapticsim::app {

ContactHit find_contact(const std::vector<mesh::SceneObject>& objects, const mesh::Vec3d& tool_point,
                        const mesh::Vec3d& axis, double ahead, double behind) {
  ContactHit best;
  const double len = std::sqrt(core::dot(axis, axis));
  if (!(len > 0) || !std::isfinite(len)) return best;
  const mesh::Vec3d dir = axis * (-1.0 / len);
  double best_abs = std::numeric_limits<double>::infinity();
  for (std::size_t o = 0; o < objects.size(); ++o) {
    const mesh::Mesh& m = objects[o].mesh;
    for (mesh::Index f = 0; f < m.face_count(); ++f) {
      const auto& fn = m.face_nodes[f];
      const auto h = core::intersect_line_triangle(tool_point, dir, m.position[fn[0]], m.position[fn[1]],
                                                   m.position[fn[2]], -behind, ahead, core::FaceSide::kEither);
      if (h.hit && std::abs(h.t) < best_abs) {
        best_abs = std::abs(h.t);
        best = {true, o, f, h.t, h.point};
      }
    }
  }
  return best;
}

mesh::Vec3d suggest_contact_point(const mesh::Scene& scene) {
  if (scene.objects.empty()) return {};
  const mesh::Mesh& m = scene.objects.front().mesh;
  mesh::Vec3d c{};
  for (const auto& p : m.home) c = c + p;
  c = c * (1.0 / static_cast<double>(std::max<std::size_t>(1, m.node_count())));
  // The up-facing face whose centre is nearest the centroid in x, y, offset so the tool does not start
  // exactly on a vertex or an edge.
  double best = std::numeric_limits<double>::infinity();
  mesh::Vec3d out = c;
  for (mesh::Index f = 0; f < m.face_count(); ++f) {
    const auto& fn = m.face_nodes[f];
    const mesh::Vec3d a = m.home[fn[0]], b = m.home[fn[1]], d = m.home[fn[2]];
    const mesh::Vec3d n = core::face_normal(a, b, d);
    if (n.z <= 0.5 * std::sqrt(core::dot(n, n))) continue;
    const mesh::Vec3d ctr = (a * 0.5 + b * 0.3 + d * 0.2);
    const double dx = ctr.x - c.x, dy = ctr.y - c.y;
    const double r = dx * dx + dy * dy - 1e-3 * ctr.z;  // prefer the top when several layers overlap
    if (r < best) { best = r; out = ctr; }
  }
  return out;
}

}  // namespace hapticsim::app
