#include "hapticsim/contact/contact_search.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/line_triangle.hpp"

namespace hapticsim::contact {

ContactHit test_face(const SurfaceView& s, std::int32_t face, const Vec3& tool_point, const Vec3& axis, double reach,
                     double approach) {
  const Triangle& t = s.triangles[static_cast<std::size_t>(face)];
  const auto h = core::intersect_line_triangle(tool_point, axis, s.positions[static_cast<std::size_t>(t[0])],
                                               s.positions[static_cast<std::size_t>(t[1])],
                                               s.positions[static_cast<std::size_t>(t[2])], -approach, reach,
                                               core::FaceSide::kAlongNormal);
  ContactHit r;
  if (!h.hit) return r;
  r.hit = true;
  r.face = face;
  r.t = h.t;
  for (int k = 0; k < 3; ++k) r.bary[k] = h.bary[k];
  r.point = h.point;
  return r;
}

namespace {
// Nearest to the tool point along the axis (|t|: faces ahead of a free tool count with approach > 0); ties (a
// line through a shared edge or node) by face id, so the broad phase picks what the brute force picks.
void keep_nearest(ContactHit& best, const ContactHit& h) {
  if (!h.hit) return;
  const double a = std::abs(h.t), b = std::abs(best.t);
  if (!best.hit || a < b || (a == b && h.face < best.face)) best = h;
}
}  // namespace

ContactHit find_contact_brute(const SurfaceView& s, const Vec3& tool_point, const Vec3& axis, double reach,
                              const Aabb* box, double approach) {
  ContactHit best;
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    if (box != nullptr) {
      const Triangle& t = s.triangles[f];
      bool any = false;
      for (const std::int32_t n : t) any = any || box->contains(s.positions[static_cast<std::size_t>(n)]);
      if (!any) continue;
    }
    keep_nearest(best, test_face(s, static_cast<std::int32_t>(f), tool_point, axis, reach, approach));
  }
  return best;
}

void ContactSearch::build(const SurfaceView& s, double cell_size, const std::string& source) {
  validate_surface(s, source);
  adj_ = FaceAdjacency(s.positions.size(), s.triangles);
  build_grid(s, cell_size);
}

void ContactSearch::build(const SurfaceView& s, const mesh::Mesh& topology, double cell_size,
                          const std::string& source) {
  validate_surface(s, source);
  if (topology.face_count() != s.triangles.size() || topology.node_count() != s.positions.size()) {
    throw std::invalid_argument(source + ": topology has " + std::to_string(topology.node_count()) + " nodes and " +
                                std::to_string(topology.face_count()) + " faces: expected " +
                                std::to_string(s.positions.size()) + " and " + std::to_string(s.triangles.size()));
  }
  adj_ = FaceAdjacency(topology);
  build_grid(s, cell_size);
}

void ContactSearch::build_grid(const SurfaceView& s, double cell_size) {
  longest_edge_ = 0;
  for (const Triangle& t : s.triangles)
    for (int k = 0; k < 3; ++k)
      longest_edge_ = std::max(longest_edge_, core::norm(s.positions[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])] -
                                                         s.positions[static_cast<std::size_t>(t[static_cast<std::size_t>((k + 1) % 3)])]));
  face_stamp_.reserve(s.triangles.size() + s.triangles.size() / 8 + 256);  // room for a cut's new faces
  face_stamp_.assign(s.triangles.size(), 0);
  stamp_ = 0;
  grid_.build(s.positions, cell_size > 0 ? cell_size : (longest_edge_ > 0 ? longest_edge_ : 1.0));
}

void ContactSearch::update(const SurfaceView& s, const mesh::Mesh& topology, std::span<const std::int32_t> nodes,
                           std::span<const std::int32_t> faces) {
  adj_.update(topology, nodes, faces);
  for (const std::int32_t f : faces) {
    if (static_cast<std::size_t>(f) >= s.triangles.size()) continue;
    const Triangle& t = s.triangles[static_cast<std::size_t>(f)];
    for (int k = 0; k < 3; ++k)
      longest_edge_ = std::max(longest_edge_, core::norm(s.positions[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])] -
                                                         s.positions[static_cast<std::size_t>(t[static_cast<std::size_t>((k + 1) % 3)])]));
  }
  face_stamp_.resize(s.triangles.size(), 0);
  grid_.add_loose(s.positions, nodes);
}

void ContactSearch::refit(const SurfaceView& s) { grid_.build(s.positions, grid_.cell_size()); }

ContactHit ContactSearch::find(const SurfaceView& s, const Aabb& box, const Vec3& tool_point, const Vec3& axis,
                               double reach, double approach) {
  cand_nodes_.clear();
  cand_faces_.clear();
  grid_.query(box, cand_nodes_);  // block 520: list 502
  if (++stamp_ == 0) {
    std::fill(face_stamp_.begin(), face_stamp_.end(), 0u);
    stamp_ = 1;
  }
  ContactHit best;
  for (const std::int32_t n : cand_nodes_) {  // block 530: list 503, each face once
    for (const std::int32_t f : adj_.node_faces(n)) {
      if (face_stamp_[static_cast<std::size_t>(f)] == stamp_) continue;
      face_stamp_[static_cast<std::size_t>(f)] = stamp_;
      cand_faces_.push_back(f);
      keep_nearest(best, test_face(s, f, tool_point, axis, reach, approach));
    }
  }
  return best;
}

}  // namespace hapticsim::contact
