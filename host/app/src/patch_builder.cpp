#include "hapticsim/app/patch_builder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace hapticsim::app {
namespace {

std::array<float, 3> rel(const mesh::Vec3d& p, const mesh::Vec3d& o) {
  return {static_cast<float>(p.x - o.x), static_cast<float>(p.y - o.y), static_cast<float>(p.z - o.z)};
}

// A position as the board decodes it: i16 steps of 10 um relative to the origin (protocol patch_node).
std::array<std::int64_t, 3> on_wire(const mesh::Vec3d& p, const mesh::Vec3d& o) {
  auto q = [](double v) {
    return static_cast<std::int64_t>(std::clamp(std::llround(v / 1e-5), -32768LL, 32767LL));
  };
  return {q(p.x - o.x), q(p.y - o.y), q(p.z - o.z)};
}

// Twice the area of the triangle in wire steps squared is zero: the board would reject the patch.
bool degenerate_on_wire(const std::array<std::int64_t, 3>& a, const std::array<std::int64_t, 3>& b,
                        const std::array<std::int64_t, 3>& c) {
  const std::int64_t ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const std::int64_t vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  return uy * vz - uz * vy == 0 && uz * vx - ux * vz == 0 && ux * vy - uy * vx == 0;
}

void capacity(const char* what, std::size_t n, std::size_t cap, mesh::Index face) {
  if (n > cap) {
    throw PatchError("patch for face " + std::to_string(face) + ": " + std::to_string(n) + " " + what +
                     ", the protocol carries at most " + std::to_string(cap) + " (a coarser mesh or a smaller patch is needed)");
  }
}

}  // namespace

BuiltPatch PatchBuilder::build(const mesh::Mesh& m, mesh::Index contact_face, const PatchSpec& spec) {
  // local_ must be all -1 between builds; a capacity error part-way resets it here.
  std::fill(local_.begin(), local_.end(), -1);
  if (contact_face >= m.face_count()) {
    throw PatchError("contact face " + std::to_string(contact_face) + ": expected a face index < " + std::to_string(m.face_count()));
  }
  BuiltPatch out;
  auto& msg = out.msg;
  const auto& fn = m.face_nodes[contact_face];
  out.origin = (m.home[fn[0]] + m.home[fn[1]] + m.home[fn[2]]) * (1.0 / 3.0);
  // Levels 0 and 1 of the contact face's nodes are what the board simulates ([0052], DESIGN.md).
  finder_.find(m, std::span<const mesh::Index>(fn.data(), 3), 1, rings_);
  out.board_nodes.assign(rings_.nodes.begin(), rings_.nodes.end());
  capacity("nodes", out.board_nodes.size(), msg.nodes.size(), contact_face);
  finder_.springs_of(m, out.board_nodes, inner_, crossing_);
  if (local_.size() < m.node_count()) local_.assign(m.node_count(), -1);
  const std::size_t n = out.board_nodes.size();
  for (std::size_t k = 0; k < n; ++k) local_[out.board_nodes[k]] = static_cast<std::int32_t>(k);
  for (const mesh::Index h : crossing_) {
    const mesh::Index t = mesh::terminal_node(m, h);
    if (local_[t] < 0) {
      local_[t] = static_cast<std::int32_t>(n + out.ring_nodes.size());
      out.ring_nodes.push_back(t);
    }
  }
  capacity("ring nodes", out.ring_nodes.size(), msg.ring.size(), contact_face);
  // Protocol 2.0: home springs travel in the node records ([0044]), not as springs, so the spring
  // capacity is spent on edge springs only.
  const std::size_t springs = inner_.size() + crossing_.size();
  capacity("springs", springs, msg.springs.size(), contact_face);

  msg.patch_id = spec.patch_id;
  msg.features = spec.features;
  msg.origin = {static_cast<float>(out.origin.x), static_cast<float>(out.origin.y), static_cast<float>(out.origin.z)};
  for (std::size_t k = 0; k < n; ++k) {
    const mesh::Index v = out.board_nodes[k];
    // Per-node home spring constants ([0044]: each node may have its own), as the scene set them.
    msg.nodes[k] = {rel(m.position[v], out.origin), rel(m.home[v], out.origin), static_cast<float>(m.mass[v]),
                    static_cast<float>(m.home_ks[v]), static_cast<float>(m.home_kd[v])};
  }
  msg.node_count = static_cast<std::uint8_t>(n);
  std::size_t s = 0;
  auto add = [&](mesh::Index a, mesh::Index b, mesh::Index e) {
    msg.springs[s++] = {static_cast<std::uint8_t>(local_[a]), static_cast<std::uint8_t>(local_[b]),
                        static_cast<float>(m.ks[e]), static_cast<float>(m.kd[e]), static_cast<float>(m.rest_length[e])};
  };
  for (const mesh::Index e : inner_) add(m.hs_origin[mesh::half_of(e)], m.hs_origin[mesh::half_of(e) ^ 1u], e);
  for (const mesh::Index h : crossing_) add(m.hs_origin[h], mesh::terminal_node(m, h), mesh::edge_of(h));
  msg.spring_count = static_cast<std::uint8_t>(s);
  // Faces whose three nodes the board knows, the contact face first; those with more board nodes first
  // when the capacity cuts the list (the board follows the contact only over faces it has, block 540).
  faces_scratch_.clear();
  std::vector<mesh::Index> around;
  for (const mesh::Index v : out.board_nodes) {
    mesh::node_faces(m, v, around);
    for (const mesh::Index f : around) faces_scratch_.push_back(f);
  }
  std::sort(faces_scratch_.begin(), faces_scratch_.end());
  faces_scratch_.erase(std::unique(faces_scratch_.begin(), faces_scratch_.end()), faces_scratch_.end());
  auto board_count = [&](mesh::Index f) {
    int c = 0;
    for (const mesh::Index v : m.face_nodes[f]) c += (local_[v] >= 0 && static_cast<std::size_t>(local_[v]) < n) ? 1 : 0;
    return c;
  };
  std::erase_if(faces_scratch_, [&](mesh::Index f) {
    for (const mesh::Index v : m.face_nodes[f]) if (local_[v] < 0) return true;
    return false;
  });
  // The board checks every face at its "home" positions as it decodes them (board nodes: home, ring
  // nodes: the ring position) and rejects a patch with a zero-area face. Cuts make such faces: the two
  // copies of a split node (E/F, D/D', Figs. 18-19) share a home, and a ring copy's position can equal
  // its twin's home. Such a face cannot carry contact anyway: leave it out (not the contact face).
  auto wire_home = [&](mesh::Index v) {
    const auto k = static_cast<std::size_t>(local_[v]);
    return k < n ? on_wire(m.home[v], out.origin) : on_wire(m.position[v], out.origin);
  };
  auto flat = [&](mesh::Index f) {
    const auto& t = m.face_nodes[f];
    return degenerate_on_wire(wire_home(t[0]), wire_home(t[1]), wire_home(t[2]));
  };
  if (flat(contact_face)) {
    throw PatchError("patch for face " + std::to_string(contact_face) +
                     ": the contact face has zero area at its home positions (10 um wire resolution)");
  }
  std::erase_if(faces_scratch_, flat);
  std::stable_sort(faces_scratch_.begin(), faces_scratch_.end(), [&](mesh::Index a, mesh::Index b) {
    if ((a == contact_face) != (b == contact_face)) return a == contact_face;
    return board_count(a) > board_count(b);
  });
  if (faces_scratch_.size() > msg.faces.size()) faces_scratch_.resize(msg.faces.size());
  out.faces = faces_scratch_;
  for (std::size_t k = 0; k < out.faces.size(); ++k) {
    const auto& f = m.face_nodes[out.faces[k]];
    msg.faces[k].n = {static_cast<std::uint8_t>(local_[f[0]]), static_cast<std::uint8_t>(local_[f[1]]),
                      static_cast<std::uint8_t>(local_[f[2]])};
  }
  msg.face_count = static_cast<std::uint8_t>(out.faces.size());
  msg.contact_face = 0;
  for (std::size_t k = 0; k < out.ring_nodes.size(); ++k) {
    msg.ring[k] = {static_cast<std::uint8_t>(k), rel(m.position[out.ring_nodes[k]], out.origin)};
  }
  msg.ring_count = static_cast<std::uint8_t>(out.ring_nodes.size());
  msg.cut_threshold = static_cast<float>(spec.cut_threshold);
  msg.friction = static_cast<float>(spec.friction);
  // Leave the workspace clean for the next build (no O(N) clear).
  for (const mesh::Index v : out.board_nodes) local_[v] = -1;
  for (const mesh::Index v : out.ring_nodes) local_[v] = -1;
  return out;
}

}  // namespace hapticsim::app
