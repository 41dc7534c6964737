#include "hapticsim/app/scene_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/line_triangle.hpp"

namespace hapticsim::app {

void SceneContact::build(const mesh::Scene& scene, std::span<const std::span<const mesh::Vec3d>> positions) {
  obj_.clear();
  obj_.resize(scene.objects.size());
  for (std::size_t o = 0; o < scene.objects.size(); ++o) rebuild(o, scene.objects[o].mesh, positions[o]);
}

void SceneContact::rebuild(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions) {
  if (o >= obj_.size()) obj_.resize(o + 1);
  PerObject& po = obj_[o];
  po.pos = positions;
  po.tris.resize(m.face_count());
  po.longest_edge = 0;
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    const auto& fn = m.face_nodes[f];
    po.tris[f] = {static_cast<std::int32_t>(fn[0]), static_cast<std::int32_t>(fn[1]), static_cast<std::int32_t>(fn[2])};
    for (std::size_t k = 0; k < 3; ++k) {
      po.longest_edge = std::max(po.longest_edge, core::norm(positions[fn[k]] - positions[fn[(k + 1) % 3]]));
    }
  }
  if (po.tris.empty()) return;
  // Cells of about half the drift-grown pad: a query box then covers a few dozen cells, where cells of one
  // edge would make it span many mostly empty cells on a fine mesh.
  const double cell = std::max(0.5 * (po.longest_edge + 3.0 * max_drift_), 1e-6);
  po.search.build(contact::SurfaceView{po.pos, po.tris}, m, cell, "object " + std::to_string(o));
  po.regions.build(m);
  // Room for what cuts append (update()), so that the first cuts do not copy every array.
  po.tris.reserve(po.tris.size() + po.tris.size() / 8 + 256);
  const std::size_t rn = m.node_count() + m.node_count() / 8 + 256, rf = po.tris.capacity();
  if (node_mark_.size() < rn) node_mark_.resize(rn, 0);
  if (face_mark_.size() < rf) face_mark_.resize(rf, 0);
}

void SceneContact::update(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions,
                          const TopologyChange& change) {
  if (change.everything || o >= obj_.size() || obj_[o].tris.empty() || m.face_count() == 0) {
    rebuild(o, m, positions);
    return;
  }
  PerObject& po = obj_[o];
  po.pos = positions;
  const std::size_t n = m.node_count(), old_f = po.tris.size(), new_f = m.face_count();
  if (node_mark_.size() < n) node_mark_.resize(std::max(n, 2 * node_mark_.size()), 0);
  if (face_mark_.size() < std::max(old_f, new_f)) face_mark_.resize(std::max(std::max(old_f, new_f), 2 * face_mark_.size()), 0);
  if (++epoch_ == 0) {
    std::fill(node_mark_.begin(), node_mark_.end(), 0u);
    std::fill(face_mark_.begin(), face_mark_.end(), 0u);
    epoch_ = 1;
  }
  nodes_.clear();
  faces_.clear();
  auto add_node = [&](std::size_t v) {
    if (v >= n || node_mark_[v] == epoch_) return;
    node_mark_[v] = epoch_;
    nodes_.push_back(static_cast<std::int32_t>(v));
  };
  auto add_face = [&](std::size_t f) {
    if (f >= new_f || face_mark_[f] == epoch_) return;
    face_mark_[f] = epoch_;
    faces_.push_back(static_cast<std::int32_t>(f));
  };
  const contact::FaceAdjacency& old = po.search.adjacency();  // as before the edit, with po.tris
  std::vector<mesh::Index> around;
  // The faces around a node before the edit (old ids, old corners) and after it.
  auto each_face = [&](std::size_t v, auto&& fn) {
    if (v < old.node_count()) {
      for (const std::int32_t f : old.node_faces(static_cast<std::int32_t>(v))) fn(static_cast<std::size_t>(f), true);
    }
    around.clear();
    mesh::node_faces(m, static_cast<mesh::Index>(v), around);
    for (const mesh::Index f : around) fn(f, false);
  };
  auto corners = [&](std::size_t f, bool before) {
    if (before) {
      for (const std::int32_t c : po.tris[f]) add_node(static_cast<std::size_t>(c));
    } else {
      for (const mesh::Index c : m.face_nodes[f]) add_node(c);
    }
  };
  for (const mesh::Index v : change.nodes) add_node(v);
  const std::size_t changed = nodes_.size();
  for (std::size_t f = new_f; f < old_f; ++f) corners(f, true);  // dropped by the compaction: moved or gone
  for (std::size_t f = old_f; f < new_f; ++f) corners(f, false);
  // The changed nodes' faces, before and after, and their corners: a face whose id was reused for a new
  // triangle leaves the lists of its old corners.
  for (std::size_t k = 0; k < changed; ++k) each_face(static_cast<std::size_t>(nodes_[k]), corners);
  for (std::size_t k = 0; k < nodes_.size(); ++k) {
    each_face(static_cast<std::size_t>(nodes_[k]), [&](std::size_t f, bool) { add_face(f); });
  }
  for (std::size_t f = old_f; f < new_f; ++f) add_face(f);
  po.tris.resize(new_f);
  for (const std::int32_t f : faces_) {
    const auto& fn = m.face_nodes[static_cast<std::size_t>(f)];
    po.tris[static_cast<std::size_t>(f)] = {static_cast<std::int32_t>(fn[0]), static_cast<std::int32_t>(fn[1]),
                                            static_cast<std::int32_t>(fn[2])};
    for (std::size_t k = 0; k < 3; ++k) {
      po.longest_edge = std::max(po.longest_edge, core::norm(positions[fn[k]] - positions[fn[(k + 1) % 3]]));
    }
  }
  po.search.update(contact::SurfaceView{po.pos, po.tris}, m, nodes_, faces_);
  po.regions.update(m, nodes_);
}

void SceneContact::region(std::size_t o, mesh::Index face, contact::PatchRegion& out) {
  PerObject& po = obj_[o];
  po.regions.select(static_cast<std::int32_t>(face), po.tris, po.search.adjacency(), out);
}

void SceneContact::refit() {
  for (PerObject& po : obj_) {
    if (!po.tris.empty()) po.search.refit(contact::SurfaceView{po.pos, po.tris});
  }
}

void SceneContact::track_motion(const mesh::Vec3d& tool_point, double t) {
  motion_.update(tool_point, t - last_motion_t_);
  last_motion_t_ = t;
}

SceneHit SceneContact::find(const mesh::Vec3d& tool_point, const mesh::Vec3d& axis, double reach, double approach) {
  SceneHit best;
  last_candidates_ = 0;
  const double len = core::norm(axis);
  if (!(len > 0) || !std::isfinite(len) || !core::is_finite(tool_point)) return best;
  const mesh::Vec3d dir = axis * (1.0 / len);
  for (std::size_t o = 0; o < obj_.size(); ++o) {
    PerObject& po = obj_[o];
    if (po.tris.empty()) continue;
    // Block 520: the motion box around the tool point, grown to the searched piece of the line, padded so that
    // it holds a corner (as of the last refit) of every face that piece crosses.
    const double pad = po.longest_edge + 3.0 * max_drift_;
    core::MotionBoxParams<double> prm = box_;
    prm.base_half_extent = pad;
    contact::Aabb box = core::motion_box(tool_point, motion_.velocity, prm);
    for (const mesh::Vec3d& end : {tool_point - dir * approach, tool_point + dir * reach}) {
      box.lo = {std::min(box.lo.x, end.x - pad), std::min(box.lo.y, end.y - pad), std::min(box.lo.z, end.z - pad)};
      box.hi = {std::max(box.hi.x, end.x + pad), std::max(box.hi.y, end.y + pad), std::max(box.hi.z, end.z + pad)};
    }
    const contact::ContactHit h =
        po.search.find(contact::SurfaceView{po.pos, po.tris}, box, tool_point, dir, reach, approach);
    last_candidates_ += po.search.candidate_faces().size();
    if (h.hit && (!best.hit || std::abs(h.t) < std::abs(best.t))) {
      best.hit = true;
      best.object = o;
      best.face = static_cast<mesh::Index>(h.face);
      best.t = h.t;
      best.bary = {h.bary[0], h.bary[1], h.bary[2]};
      best.point = h.point;
    }
  }
  return best;
}

mesh::Vec3d suggest_contact_point(const mesh::Scene& scene, ContactKind kind) {
  if (scene.objects.empty()) return {};
  const mesh::Mesh& m = scene.objects.front().mesh;
  mesh::Vec3d c{};
  // On the loaded surface (the positions at load: settled pre-tension moves the home anchors off it).
  for (const auto& p : m.position) c = c + p;
  c = c * (1.0 / static_cast<double>(std::max<std::size_t>(1, m.node_count())));
  // The up-facing face whose centre is nearest the centroid in x, y, offset so the tool does not start
  // exactly on a vertex or an edge.
  double best = std::numeric_limits<double>::infinity();
  mesh::Vec3d out = c;
  mesh::Vec3d node = c, edge = c;
  for (mesh::Index f = 0; f < m.face_count(); ++f) {
    const auto& fn = m.face_nodes[f];
    const mesh::Vec3d a = m.position[fn[0]], b = m.position[fn[1]], d = m.position[fn[2]];
    const mesh::Vec3d n = core::face_normal(a, b, d);
    if (n.z <= 0.5 * std::sqrt(core::dot(n, n))) continue;
    // Weights away from a tie between corners: on the example meshes the nearest node (block 610) is a by a
    // clear margin, so every implementation of the selection picks the same node.
    const mesh::Vec3d ctr = (a * 0.6 + b * 0.25 + d * 0.15);
    const double dx = ctr.x - c.x, dy = ctr.y - c.y;
    const double r = dx * dx + dy * dy - 1e-3 * ctr.z;  // prefer the top when several layers overlap
    if (r < best) {
      best = r;
      out = ctr;
      node = a;
      edge = (a + b) * 0.5;
    }
  }
  return kind == ContactKind::kNode ? node : kind == ContactKind::kEdge ? edge : out;
}

}  // namespace hapticsim::app
