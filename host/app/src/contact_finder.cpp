#include "hapticsim/app/contact_finder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/line_triangle.hpp"
#include "hapticsim/contact/surface.hpp"

namespace hapticsim::app {

namespace {

// The block 530 test of one face; keeps the nearest hit in `best`.
void test_face(const mesh::Mesh& m, std::span<const mesh::Vec3d> pos, std::size_t o, mesh::Index f,
               const mesh::Vec3d& tool_point, const mesh::Vec3d& dir, double ahead, double behind, ContactHit& best,
               double& best_abs) {
  const auto& fn = m.face_nodes[f];
  const auto h = core::intersect_line_triangle(tool_point, dir, pos[fn[0]], pos[fn[1]], pos[fn[2]], -behind, ahead,
                                               core::FaceSide::kEither);
  // Ties (a line through a shared edge or node) go to the lower object and face id, so the broad
  // phase, which visits faces in another order, picks the same face as the brute force.
  if (h.hit && (std::abs(h.t) < best_abs ||
                (std::abs(h.t) == best_abs && (o < best.object || (o == best.object && f < best.face))))) {
    best_abs = std::abs(h.t);
    best = {true, o, f, h.t, h.point};
  }
}

bool unit_dir(const mesh::Vec3d& axis, mesh::Vec3d& dir) {
  const double len = std::sqrt(core::dot(axis, axis));
  if (!(len > 0) || !std::isfinite(len)) return false;
  dir = axis * (-1.0 / len);
  return true;
}

}  // namespace

ContactHit find_contact(const std::vector<mesh::SceneObject>& objects,
                        std::span<const std::span<const mesh::Vec3d>> positions, const mesh::Vec3d& tool_point,
                        const mesh::Vec3d& axis, double ahead, double behind) {
  ContactHit best;
  mesh::Vec3d dir;
  if (!unit_dir(axis, dir)) return best;
  double best_abs = std::numeric_limits<double>::infinity();
  for (std::size_t o = 0; o < objects.size(); ++o) {
    const mesh::Mesh& m = objects[o].mesh;
    for (mesh::Index f = 0; f < m.face_count(); ++f) test_face(m, positions[o], o, f, tool_point, dir, ahead, behind, best, best_abs);
  }
  return best;
}

ContactHit find_contact(const std::vector<mesh::SceneObject>& objects, const mesh::Vec3d& tool_point,
                        const mesh::Vec3d& axis, double ahead, double behind) {
  std::vector<std::span<const mesh::Vec3d>> pos;
  for (const auto& ob : objects) pos.emplace_back(ob.mesh.position);
  return find_contact(objects, pos, tool_point, axis, ahead, behind);
}

void ContactFinder::build(const std::vector<mesh::SceneObject>& objects,
                          std::span<const std::span<const mesh::Vec3d>> positions) {
  obj_.clear();
  obj_.resize(objects.size());
  for (std::size_t o = 0; o < objects.size(); ++o) rebuild(o, objects[o].mesh, positions[o]);
}

void ContactFinder::rebuild(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions) {
  if (o >= obj_.size()) obj_.resize(o + 1);
  PerObject& po = obj_[o];
  po.tris.resize(m.face_count());
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    const auto& fn = m.face_nodes[f];
    po.tris[f] = {static_cast<std::int32_t>(fn[0]), static_cast<std::int32_t>(fn[1]), static_cast<std::int32_t>(fn[2])};
  }
  po.adj = contact::FaceAdjacency(m.node_count(), po.tris);
  po.longest_edge = 0;
  for (const auto& t : po.tris) {
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::size_t>(t[static_cast<std::size_t>(k)]);
      const auto b = static_cast<std::size_t>(t[static_cast<std::size_t>((k + 1) % 3)]);
      po.longest_edge = std::max(po.longest_edge, core::norm(positions[a] - positions[b]));
    }
  }
  po.stamp.assign(m.face_count(), 0);
  po.epoch = 0;
  po.snapshot.clear();  // refit() builds the grid over a fresh snapshot
  refit(o, positions);
}

void ContactFinder::refit(std::size_t o, std::span<const mesh::Vec3d> positions) {
  PerObject& po = obj_[o];
  po.snapshot.assign(positions.begin(), positions.end());
  if (po.snapshot.empty()) return;
  // Cells of about half the query pad (longest edge + 3 x drift): a query box then covers a few dozen
  // cells. Cells of one edge ([0081]) would make the box span tens of thousands of mostly empty cells on
  // a fine mesh (100k nodes: 33 ms per query, more than the brute force's half).
  po.grid.build(po.snapshot, std::max(0.5 * (po.longest_edge + 3.0 * max_drift_), 1e-6));
}

ContactHit ContactFinder::find(const std::vector<mesh::SceneObject>& objects,
                               std::span<const std::span<const mesh::Vec3d>> positions, const mesh::Vec3d& tool_point,
                               const mesh::Vec3d& axis, double ahead, double behind) {
  ContactHit best;
  last_candidates_ = 0;
  mesh::Vec3d dir;
  if (!unit_dir(axis, dir)) return best;
  double best_abs = std::numeric_limits<double>::infinity();
  // The searched piece of the line: from `behind` behind the point to `ahead` in front of it.
  const mesh::Vec3d p0 = tool_point - dir * behind, p1 = tool_point + dir * ahead;
  for (std::size_t o = 0; o < objects.size() && o < obj_.size(); ++o) {
    PerObject& po = obj_[o];
    if (po.snapshot.empty()) continue;
    // A face crossing the segment at x has a corner within (longest edge now) of x; now vs snapshot each
    // corner moved by at most d and each edge grew by at most 2d: some snapshot corner lies within L + 3d.
    const double pad = po.longest_edge + 3.0 * max_drift_;
    contact::Aabb box;
    box.lo = {std::min(p0.x, p1.x) - pad, std::min(p0.y, p1.y) - pad, std::min(p0.z, p1.z) - pad};
    box.hi = {std::max(p0.x, p1.x) + pad, std::max(p0.y, p1.y) + pad, std::max(p0.z, p1.z) + pad};
    nodes_.clear();
    po.grid.query(box, nodes_);
    if (++po.epoch == 0) {
      std::fill(po.stamp.begin(), po.stamp.end(), 0u);
      po.epoch = 1;
    }
    const mesh::Mesh& m = objects[o].mesh;
    for (const std::int32_t n : nodes_) {
      for (const std::int32_t f : po.adj.node_faces(n)) {
        const auto fi = static_cast<std::size_t>(f);
        if (po.stamp[fi] == po.epoch) continue;
        po.stamp[fi] = po.epoch;
        ++last_candidates_;
        test_face(m, positions[o], o, static_cast<mesh::Index>(f), tool_point, dir, ahead, behind, best, best_abs);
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
