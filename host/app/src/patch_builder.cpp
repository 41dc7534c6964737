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

// A mesh index as the patch's host id (protocol patch_node.id / patch_face.id: at most INT32_MAX).
std::uint32_t wire_id(mesh::Index i, const char* what) {
  if (static_cast<std::uint64_t>(i) > 2147483647ULL) {
    throw PatchError(std::string("patch: ") + what + " " + std::to_string(i) +
                     ": the protocol carries host ids up to 2147483647");
  }
  return static_cast<std::uint32_t>(i);
}

}  // namespace

BuiltPatch PatchBuilder::build(const mesh::Mesh& m, mesh::Index contact_face, const PatchSpec& spec) {
  if (contact_face >= m.face_count()) {
    throw PatchError("contact face " + std::to_string(contact_face) + ": expected a face index < " + std::to_string(m.face_count()));
  }
  std::vector<contact::Triangle> tris(m.face_count());
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    const auto& fn = m.face_nodes[f];
    tris[f] = {static_cast<std::int32_t>(fn[0]), static_cast<std::int32_t>(fn[1]), static_cast<std::int32_t>(fn[2])};
  }
  contact::PatchRegionFinder finder;
  finder.build(m);
  contact::PatchRegion region;
  finder.select(static_cast<std::int32_t>(contact_face), tris, contact::FaceAdjacency(m), region);
  return build(m, region, spec);
}

const contact::PatchRegion& PatchBuilder::fit(const mesh::Mesh& m, const contact::PatchRegion& region,
                                              const mesh::Vec3d& centre, BuiltPatch& out) {
  folded_.clear();
  const protocol::PatchDownload& cap = out.msg;
  if (region.simulated.size() <= cap.nodes.size() && region.ring.size() <= cap.ring.size() &&
      region.springs.size() <= cap.springs.size()) {
    return region;
  }
  contact::PatchRegion& t = trimmed_;
  t.face = region.face;
  t.simulated.assign(region.simulated.begin(), region.simulated.end());
  auto far = [&](std::int32_t v) { return core::norm(m.position[static_cast<std::size_t>(v)] - centre); };
  auto in = [](const std::vector<std::int32_t>& set, std::int32_t v) {
    return std::find(set.begin(), set.end(), v) != set.end();
  };
  // Board nodes: the contact face's corners (simulated[0..2]) always; then the level-one nodes nearest it.
  while (t.simulated.size() > cap.nodes.size()) {
    t.simulated.erase(std::max_element(t.simulated.begin() + 3, t.simulated.end(),
                                       [&](std::int32_t a, std::int32_t b) { return far(a) < far(b); }));
    ++out.held_level_one;
  }
  // The springs with a board end (that end first) and the ring: their other ends, in the region's order.
  t.springs.clear();
  t.ring.clear();
  for (contact::RegionSpring sp : region.springs) {
    const bool a = in(t.simulated, sp.a), b = in(t.simulated, sp.b);
    if (!a && !b) continue;
    if (!a) std::swap(sp.a, sp.b);
    t.springs.push_back(sp);
    if (!(a && b) && !in(t.ring, sp.b)) t.ring.push_back(sp.b);
  }
  // Ring nodes with the fewest springs into the patch go first (the least pull lost), the farthest among equals.
  auto links = [&](std::int32_t r) {
    return std::count_if(t.springs.begin(), t.springs.end(), [&](const contact::RegionSpring& sp) { return sp.b == r; });
  };
  while (t.ring.size() > cap.ring.size() || t.springs.size() > cap.springs.size()) {
    const auto it = std::min_element(t.ring.begin(), t.ring.end(), [&](std::int32_t a, std::int32_t b) {
      const auto la = links(a), lb = links(b);
      return la != lb ? la < lb : far(a) > far(b);
    });
    const std::int32_t r = *it;
    t.ring.erase(it);
    for (const contact::RegionSpring& sp : t.springs)
      if (sp.b == r) folded_.push_back(sp);
    std::erase_if(t.springs, [&](const contact::RegionSpring& sp) { return sp.b == r; });
    ++out.dropped_ring;
  }
  t.faces.clear();
  for (const std::int32_t f : region.faces) {
    bool all = true;
    for (const mesh::Index v : m.face_nodes[static_cast<std::size_t>(f)]) {
      const auto vi = static_cast<std::int32_t>(v);
      all = all && (in(t.simulated, vi) || in(t.ring, vi));
    }
    if (all) t.faces.push_back(f);
  }
  return t;
}

BuiltPatch PatchBuilder::build(const mesh::Mesh& m, const contact::PatchRegion& full, const PatchSpec& spec) {
  // local_ is all -1 between builds (the nodes this build sets are reset on every way out), so a build costs
  // O(patch), not O(mesh).
  struct Reset {
    std::vector<std::int32_t>& local;
    const contact::PatchRegion& region;  // the nodes this build sets: a subset of full.simulated and full.ring
    ~Reset() {
      for (const std::int32_t v : region.simulated)
        if (static_cast<std::size_t>(v) < local.size()) local[static_cast<std::size_t>(v)] = -1;
      for (const std::int32_t v : region.ring)
        if (static_cast<std::size_t>(v) < local.size()) local[static_cast<std::size_t>(v)] = -1;
    }
  } reset{local_, full};
  BuiltPatch out;
  const auto contact_face = static_cast<mesh::Index>(full.face);
  if (full.face < 0 || contact_face >= m.face_count()) {
    throw PatchError("contact face " + std::to_string(full.face) + ": expected a face index < " + std::to_string(m.face_count()));
  }
  auto& msg = out.msg;
  const auto& fn = m.face_nodes[contact_face];
  out.origin = (m.home[fn[0]] + m.home[fn[1]] + m.home[fn[2]]) * (1.0 / 3.0);
  const contact::PatchRegion& region = fit(m, full, out.origin, out);
  // Levels 0 and 1 of the contact face's nodes are what the board simulates ([0052], DESIGN.md).
  out.board_nodes.assign(region.simulated.begin(), region.simulated.end());
  capacity("nodes", out.board_nodes.size(), msg.nodes.size(), contact_face);
  out.ring_nodes.assign(region.ring.begin(), region.ring.end());
  capacity("ring nodes", out.ring_nodes.size(), msg.ring.size(), contact_face);
  // Home springs travel in the node records ([0044]), not as springs, so the spring capacity is spent on edge
  // springs only.
  capacity("springs", region.springs.size(), msg.springs.size(), contact_face);
  if (local_.size() < m.node_count()) local_.resize(std::max(m.node_count(), 2 * local_.size()), -1);
  const std::size_t n = out.board_nodes.size();
  for (std::size_t k = 0; k < n; ++k) local_[out.board_nodes[k]] = static_cast<std::int32_t>(k);
  for (std::size_t k = 0; k < out.ring_nodes.size(); ++k) local_[out.ring_nodes[k]] = static_cast<std::int32_t>(n + k);

  msg.patch_id = spec.patch_id;
  msg.features = spec.features;
  msg.origin = {static_cast<float>(out.origin.x), static_cast<float>(out.origin.y), static_cast<float>(out.origin.z)};
  // Per-node home spring constants ([0044]: each node may have its own), as the scene set them.
  home_ks_.resize(n);
  home_kd_.resize(n);
  out.homes.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const mesh::Index v = out.board_nodes[k];
    home_ks_[k] = m.home_ks[v] + (v < spec.connector_ks.size() ? spec.connector_ks[v] : 0.0);
    home_kd_[k] = m.home_kd[v] + (v < spec.connector_kd.size() ? spec.connector_kd[v] : 0.0);
    out.homes[k] = m.home[v];
  }
  // A dropped spring (a, r) stretched to |d| > L pulls a towards r with ks (|d| - L) = k |d|, k = ks (1 - L / |d|):
  // a zero-rest spring of k anchored at r's position has that force at the current positions and the real
  // spring's stiffness across it (out of the surface, where a press moves a); added to the home spring as one
  // spring of home_ks + k to the weighted mean of the anchors. A slack or compressed spring is dropped.
  for (const contact::RegionSpring& sp : folded_) {
    const auto k = static_cast<std::size_t>(local_[static_cast<std::size_t>(sp.a)]);
    const auto e = static_cast<std::size_t>(sp.edge);
    const mesh::Vec3d xr = m.position[static_cast<std::size_t>(sp.b)];
    const double len = core::norm(xr - m.position[static_cast<std::size_t>(sp.a)]);
    if (!(len > m.rest_length[e]) || !(m.ks[e] > 0)) continue;
    const double ks = m.ks[e] * (1.0 - m.rest_length[e] / len);
    out.homes[k] = (out.homes[k] * home_ks_[k] + xr * ks) * (1.0 / (home_ks_[k] + ks));
    home_ks_[k] += ks;
    home_kd_[k] += m.kd[e] * (ks / m.ks[e]);
  }
  for (std::size_t k = 0; k < n; ++k) {
    const mesh::Index v = out.board_nodes[k];
    msg.nodes[k] = {rel(m.position[v], out.origin), rel(out.homes[k], out.origin), static_cast<float>(m.mass[v]),
                    static_cast<float>(home_ks_[k]), static_cast<float>(home_kd_[k]), wire_id(v, "node")};
  }
  msg.node_count = static_cast<std::uint8_t>(n);
  std::size_t s = 0;
  for (const contact::RegionSpring& sp : region.springs) {
    const auto e = static_cast<std::size_t>(sp.edge);
    msg.springs[s++] = {static_cast<std::uint8_t>(local_[static_cast<std::size_t>(sp.a)]),
                        static_cast<std::uint8_t>(local_[static_cast<std::size_t>(sp.b)]), static_cast<float>(m.ks[e]),
                        static_cast<float>(m.kd[e]), static_cast<float>(m.rest_length[e])};
  }
  msg.spring_count = static_cast<std::uint8_t>(s);
  // The board checks every face at its "home" positions as it decodes them (board nodes: home, ring
  // nodes: the ring position) and rejects a patch with a zero-area face. Cuts make such faces: the two
  // copies of a split node (E/F, D/D', Figs. 18-19) share a home, and a ring copy's position can equal
  // its twin's home. Such a face cannot carry contact anyway: leave it out (not the contact face).
  auto wire_home = [&](mesh::Index v) {
    const auto k = static_cast<std::size_t>(local_[v]);
    return k < n ? on_wire(out.homes[k], out.origin) : on_wire(m.position[v], out.origin);
  };
  auto flat = [&](mesh::Index f) {
    const auto& t = m.face_nodes[f];
    return degenerate_on_wire(wire_home(t[0]), wire_home(t[1]), wire_home(t[2]));
  };
  if (flat(contact_face)) {
    throw PatchError("patch for face " + std::to_string(contact_face) +
                     ": the contact face has zero area at its home positions (10 um wire resolution)");
  }
  faces_scratch_.assign(region.faces.begin(), region.faces.end());
  std::erase_if(faces_scratch_, flat);
  // The contact face first, then those with more board nodes first, when the capacity cuts the list (the
  // board follows the contact only over faces it has, block 540).
  auto board_count = [&](mesh::Index f) {
    int c = 0;
    for (const mesh::Index v : m.face_nodes[f]) c += (local_[v] >= 0 && static_cast<std::size_t>(local_[v]) < n) ? 1 : 0;
    return c;
  };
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
    msg.faces[k].id = wire_id(out.faces[k], "face");
  }
  msg.face_count = static_cast<std::uint8_t>(out.faces.size());
  msg.contact_face = 0;
  for (std::size_t k = 0; k < out.ring_nodes.size(); ++k) {
    msg.ring[k] = {static_cast<std::uint8_t>(k), rel(m.position[out.ring_nodes[k]], out.origin)};
  }
  msg.ring_count = static_cast<std::uint8_t>(out.ring_nodes.size());
  msg.cut_threshold = static_cast<float>(spec.cut_threshold);
  auto percent = [](double share, double most) {
    return static_cast<std::uint8_t>(std::lround(100.0 * std::clamp(share, 0.0, most)));
  };
  msg.cut_hysteresis = percent(spec.cut_hysteresis, 0.99);
  msg.cut_give = percent(spec.cut_give, 1.0);
  msg.friction = static_cast<float>(spec.friction);
  msg.spring_power = static_cast<float>(spec.spring_power);
  msg.return_scale = static_cast<float>(spec.return_scale);
  return out;
}

}  // namespace hapticsim::app
