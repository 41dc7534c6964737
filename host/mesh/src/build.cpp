// Validation of a node array + index array and construction of the half-spring structure (Fig. 9A).
#include "hapticsim/mesh/build.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace hapticsim::mesh {
namespace {

std::string fmt_num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string fmt_vec(const Vec3d& v) { return std::string("(") + fmt_num(v.x) + ", " + fmt_num(v.y) + ", " + fmt_num(v.z) + ")"; }

std::string fmt_tri(const Triangle& t) {
  return std::string("(") + std::to_string(t[0]) + ", " + std::to_string(t[1]) + ", " + std::to_string(t[2]) + ")";
}

void push(std::vector<Issue>& out, Issue issue) {
  if (out.size() < kMaxIssues) out.push_back(std::move(issue));
}

void check_param(std::vector<Issue>& out, const char* name, double v, bool ok, const char* expected) {
  if (!ok || std::isnan(v)) push(out, {IssueKind::kBadParameter, std::string("material.") + name, kNoIndex, fmt_num(v), expected});
}

// Directed face half-springs a -> b grouped by a (compressed rows): what both the validator and the
// builder use to pair a half-spring with its return spring in O(degree) instead of a hash map.
struct DirectedHalves {
  std::vector<Index> begin;  // size N + 1
  std::vector<Index> dest;   // terminal node of each entry
  std::vector<Index> corner; // 3 * face + corner of each entry

  DirectedHalves(std::size_t n, std::span<const Triangle> faces, const std::vector<char>* use) : begin(n + 1, 0) {
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (use != nullptr && (*use)[f] == 0) continue;
      for (int c = 0; c < 3; ++c) ++begin[faces[f][static_cast<std::size_t>(c)] + 1];
    }
    for (std::size_t i = 0; i < n; ++i) begin[i + 1] += begin[i];
    dest.resize(begin[n]);
    corner.resize(begin[n]);
    std::vector<Index> fill(begin.begin(), begin.end() - 1);
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (use != nullptr && (*use)[f] == 0) continue;
      for (std::size_t c = 0; c < 3; ++c) {
        const Index a = faces[f][c];
        const Index at = fill[a]++;
        dest[at] = faces[f][(c + 1) % 3];
        corner[at] = static_cast<Index>(3 * f + c);
      }
    }
  }
  // Entries a -> b. O(degree of a).
  template <typename Fn>
  void each(Index a, Index b, Fn&& fn) const {
    for (Index i = begin[a]; i < begin[a + 1]; ++i)
      if (dest[i] == b) fn(corner[i]);
  }
};

}  // namespace

void validate_material(const Material& m, std::vector<Issue>& out) {
  check_param(out, "node_mass", m.node_mass, m.node_mass > 0 && std::isfinite(m.node_mass), "a finite mass > 0 kg");
  check_param(out, "ks", m.ks, m.ks > 0 && std::isfinite(m.ks), "a finite spring constant > 0 N/m");
  check_param(out, "kd", m.kd, m.kd >= 0 && std::isfinite(m.kd), "a finite damping constant >= 0 N s/m");
  check_param(out, "kr", m.kr, m.kr > 0 && m.kr <= 1, "0 < k_r <= 1 ([0042])");
  check_param(out, "home_ks", m.home_ks, m.home_ks >= 0 && std::isfinite(m.home_ks), "a finite spring constant >= 0 N/m");
  check_param(out, "home_kd", m.home_kd, m.home_kd >= 0 && std::isfinite(m.home_kd), "a finite damping constant >= 0 N s/m");
  check_param(out, "cut_force_threshold", m.cut_force_threshold,
              m.cut_force_threshold >= 0 && std::isfinite(m.cut_force_threshold), "a finite force >= 0 N");
  check_param(out, "cut_hysteresis", m.cut_hysteresis, m.cut_hysteresis >= 0 && m.cut_hysteresis <= 0.99,
              "a share 0 <= h <= 0.99 ([0117])");
  check_param(out, "cut_give", m.cut_give, m.cut_give >= 0 && m.cut_give <= 1, "a share 0 <= g <= 1 ([0112])");
  check_param(out, "friction", m.friction, m.friction >= 0 && std::isfinite(m.friction), "a finite coefficient >= 0");
  check_param(out, "spring_power", m.spring_power, m.spring_power == 0 || (m.spring_power >= 1 && m.spring_power <= 10),
              "0 (Hooke) or an exponent 1 <= p <= 10 ([0130])");
  check_param(out, "return_scale", m.return_scale, m.return_scale >= 0 && m.return_scale <= 1000,
              "0 or a return half-spring scale 0 < s <= 1000");
}

std::vector<Triangle> triangles_from_delimited(std::span<const std::int64_t> indices, std::vector<Issue>& issues) {
  std::vector<Triangle> tris;
  std::vector<Index> poly;
  std::size_t face_start = 0;
  std::size_t face_no = 0;
  auto close = [&](std::size_t pos) {
    if (poly.size() < 3) {
      push(issues, {IssueKind::kBadDelimitedIndex, "index", face_start, std::to_string(poly.size()) + " node(s) in face " + std::to_string(face_no),
                    "at least 3 nodes between -1 delimiters ([0035])"});
    } else {
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
    }
    poly.clear();
    face_start = pos + 1;
    ++face_no;
  };
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const std::int64_t v = indices[i];
    if (v == -1) {
      close(i);
    } else if (v < 0 || v >= static_cast<std::int64_t>(kNone)) {
      push(issues, {IssueKind::kBadDelimitedIndex, "index", i, std::to_string(v), "a node index >= 0 or the delimiter -1"});
    } else {
      poly.push_back(static_cast<Index>(v));
    }
  }
  if (!poly.empty() || (face_start < indices.size())) close(indices.size());
  return tris;
}

std::vector<Issue> validate_input(std::span<const Vec3d> nodes, std::span<const Triangle> faces, const Material& mat) {
  std::vector<Issue> out;
  validate_material(mat, out);
  // Ids are 32-bit and half-spring ids reach 3 F: refuse sizes that would overflow them.
  if (nodes.size() >= kNone || faces.size() >= kNone / 3) {
    push(out, {IssueKind::kBadParameter, "mesh", kNoIndex, std::to_string(nodes.size()) + " nodes, " + std::to_string(faces.size()) + " faces",
               "fewer than 2^32 - 1 nodes and (2^32 - 1) / 3 faces"});
    return out;
  }
  const std::size_t n = nodes.size();
  std::vector<char> finite(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (!core::is_finite(nodes[i])) {
      finite[i] = 0;
      push(out, {IssueKind::kNonFiniteCoordinate, "node", i, fmt_vec(nodes[i]), "finite coordinates (m)"});
    }
  }
  if (faces.empty()) push(out, {IssueKind::kBadParameter, "faces", kNoIndex, "0 faces", "at least one triangle"});

  // Per-face checks; `use` marks faces fit for the topological checks below.
  std::vector<char> use(faces.size(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const Triangle& t = faces[f];
    if (t[0] >= n || t[1] >= n || t[2] >= n) {
      push(out, {IssueKind::kIndexOutOfRange, "face", f, fmt_tri(t), std::string("node indices below the node count ") + std::to_string(n)});
      continue;
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      push(out, {IssueKind::kZeroAreaFace, "face", f, fmt_tri(t), "three distinct nodes"});
      continue;
    }
    if (finite[t[0]] != 0 && finite[t[1]] != 0 && finite[t[2]] != 0) {
      const Vec3d a = nodes[t[0]], b = nodes[t[1]], c = nodes[t[2]];
      const double area2 = norm_squared(cross(b - a, c - a));
      const double longest = std::max({norm_squared(b - a), norm_squared(c - b), norm_squared(a - c)});
      // Relative test: scale-free, so millimetre and metre meshes are judged alike.
      if (!(area2 > 1e-24 * longest * longest) || longest == 0.0) {
        push(out, {IssueKind::kZeroAreaFace, "face", f, fmt_tri(t), "non-collinear corners (area > 1e-12 of the longest edge squared)"});
        continue;
      }
    }
    use[f] = 1;
  }

  // Duplicate faces: same node set, either orientation.
  {
    std::vector<std::pair<Triangle, Index>> keys;
    keys.reserve(faces.size());
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (use[f] == 0) continue;
      Triangle k = faces[f];
      std::sort(k.begin(), k.end());
      keys.emplace_back(k, static_cast<Index>(f));
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 1; i < keys.size(); ++i) {
      if (keys[i].first == keys[i - 1].first) {
        const Index f = keys[i].second;
        push(out, {IssueKind::kDuplicateFace, "face", f, fmt_tri(faces[f]),
                   std::string("no other face on the same nodes (face ") + std::to_string(keys[i - 1].second) + " is " +
                       fmt_tri(faces[keys[i - 1].second]) + ")"});
        use[f] = 0;
      }
    }
  }

  // Edges: count the faces running a -> b and b -> a on each edge.
  const DirectedHalves dh(n, faces, &use);
  bool edges_ok = true;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (use[f] == 0) continue;
    for (std::size_t c = 0; c < 3; ++c) {
      const Index a = faces[f][c], b = faces[f][(c + 1) % 3];
      // Report each bad edge once: at its first face corner (lowest corner id among all its faces).
      const Index my = static_cast<Index>(3 * f + c);
      Index first = my;
      std::size_t n_same = 0, n_rev = 0;
      dh.each(a, b, [&](Index k) { ++n_same; first = std::min(first, k); });
      dh.each(b, a, [&](Index k) { ++n_rev; first = std::min(first, k); });
      if (first != my || (n_same + n_rev <= 2 && n_same < 2)) continue;
      std::vector<Index> same, rev;
      dh.each(a, b, [&](Index k) { same.push_back(k / 3); });
      dh.each(b, a, [&](Index k) { rev.push_back(k / 3); });
      std::sort(same.begin(), same.end());
      std::string list;
      for (Index g : same) list += std::string(list.empty() ? "" : ", ") + std::to_string(g);
      for (Index g : rev) list += std::string(list.empty() ? "" : ", ") + std::to_string(g);
      const std::string edge = std::string("edge (") + std::to_string(a) + ", " + std::to_string(b) + ")";
      if (same.size() + rev.size() > 2) {
        edges_ok = false;
        push(out, {IssueKind::kNonManifoldEdge, "face", f, edge,
                   std::string("at most 2 faces on an edge, found ") + std::to_string(same.size() + rev.size()) + " (faces " + list + ")"});
      } else if (same.size() == 2) {
        edges_ok = false;
        push(out, {IssueKind::kInconsistentOrientation, "face", same[1], edge,
                   std::string("faces ") + list + " to run along the edge in opposite directions (counter-clockwise corners, [0034])"});
      }
    }
  }

  // Non-manifold node with a boundary gap: more than one outgoing boundary half-spring.
  if (edges_ok) {
    std::vector<Index> gaps(n, 0);
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (use[f] == 0) continue;
      for (std::size_t c = 0; c < 3; ++c) {
        const Index a = faces[f][c], b = faces[f][(c + 1) % 3];
        bool has_rev = false;
        dh.each(b, a, [&](Index) { has_rev = true; });
        if (!has_rev) ++gaps[b];  // the boundary half b -> a leaves b
      }
    }
    for (std::size_t v = 0; v < n; ++v) {
      if (gaps[v] > 1)
        push(out, {IssueKind::kNonManifoldNode, "node", v, std::to_string(gaps[v]) + " boundary gaps",
                   "the faces around a node to form a single fan (at most one boundary gap)"});
    }
  }

  // Unused nodes (out-of-range faces don't count as uses, they were reported above).
  std::vector<char> used(n, 0);
  for (const Triangle& t : faces)
    for (Index v : t)
      if (v < n) used[v] = 1;
  for (std::size_t v = 0; v < n; ++v)
    if (used[v] == 0) push(out, {IssueKind::kUnusedNode, "node", v, fmt_vec(nodes[v]), "every node to belong to a face"});
  return out;
}

Mesh build_mesh(std::span<const Vec3d> nodes, std::span<const Triangle> faces, const Material& mat, const Context& ctx) {
  std::vector<Issue> issues = validate_input(nodes, faces, mat);
  if (!issues.empty()) throw MeshError(ctx, std::move(issues));

  const std::size_t n = nodes.size();
  const std::size_t nf = faces.size();
  const DirectedHalves dh(n, faces, nullptr);

  Mesh m;
  m.position.assign(nodes.begin(), nodes.end());
  m.home.assign(nodes.begin(), nodes.end());
  m.velocity.assign(n, Vec3d{});
  m.mass.assign(n, mat.node_mass);
  m.home_ks.assign(n, mat.home_ks);
  m.home_kd.assign(n, mat.home_kd);
  m.node_spring.assign(n, kNone);
  m.face_nodes.assign(faces.begin(), faces.end());
  m.face_spring.resize(nf);

  // Pair each face corner with its return corner; an unpaired corner gets a boundary return spring.
  std::vector<Index> half_of_corner(3 * nf, kNone);
  Index edges = 0;
  std::vector<Index> boundary_halves;
  for (std::size_t f = 0; f < nf; ++f) {
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t k = 3 * f + c;
      if (half_of_corner[k] != kNone) continue;
      const Index e = edges++;
      half_of_corner[k] = 2 * e;
      Index twin = kNone;
      dh.each(faces[f][(c + 1) % 3], faces[f][c], [&](Index k2) { twin = k2; });
      if (twin != kNone) {
        half_of_corner[twin] = 2 * e + 1;
      } else {
        boundary_halves.push_back(2 * e + 1);
      }
    }
  }
  const std::size_t nh = 2 * static_cast<std::size_t>(edges);
  m.hs_origin.assign(nh, kNone);
  m.hs_face.assign(nh, kNone);
  m.hs_next.assign(nh, kNone);
  m.hs_prev.assign(nh, kNone);
  for (std::size_t f = 0; f < nf; ++f) {
    for (std::size_t c = 0; c < 3; ++c) {
      const Index h = half_of_corner[3 * f + c];
      m.hs_origin[h] = faces[f][c];
      m.hs_face[h] = static_cast<Index>(f);
      m.hs_next[h] = half_of_corner[3 * f + (c + 1) % 3];
      m.hs_prev[h] = half_of_corner[3 * f + (c + 2) % 3];
      if (m.node_spring[faces[f][c]] == kNone) m.node_spring[faces[f][c]] = h;
    }
    m.face_spring[f] = half_of_corner[3 * f];
  }
  // Boundary half-springs: origin is the terminal of the face half; loop them along the hole.
  for (Index h : boundary_halves) {
    m.hs_origin[h] = m.hs_origin[m.hs_next[h ^ 1u]];
    m.node_spring[m.hs_origin[h]] = h;  // validation guarantees one per node
  }
  for (Index h : boundary_halves) {
    const Index nxt = m.node_spring[m.hs_origin[h ^ 1u]];
    m.hs_next[h] = nxt;
    m.hs_prev[nxt] = h;
  }

  // A node whose faces form two closed fans (e.g. two closed surfaces touching at a point) passes the
  // per-edge checks; the rotation from node_spring then misses part of its half-springs.
  std::vector<Index> degree(n, 0);
  for (std::size_t h = 0; h < nh; ++h) ++degree[m.hs_origin[h]];
  for (Index v = 0; v < n; ++v) {
    Index count = 0;
    for_each_outgoing(m, v, [&](Index) { ++count; });
    if (count != degree[v])
      push(issues, {IssueKind::kNonManifoldNode, "node", v, std::to_string(degree[v]) + " springs, " + std::to_string(count) + " in its first fan",
                    "the faces around a node to form a single fan"});
  }
  if (!issues.empty()) throw MeshError(ctx, std::move(issues));

  m.rest_length.resize(edges);
  m.ks.assign(edges, mat.half_edge_springs ? 0.5 * mat.ks : mat.ks);  // [0067]: each half-edge spring at ks/2
  m.kd.assign(edges, mat.kd);
  for (Index e = 0; e < edges; ++e)
    m.rest_length[e] = mat.kr * norm(m.home[m.hs_origin[2 * e]] - m.home[m.hs_origin[2 * e + 1]]);
  return m;
}

Mesh build_mesh_delimited(std::span<const Vec3d> nodes, std::span<const std::int64_t> indices, const Material& mat,
                          const Context& ctx) {
  std::vector<Issue> issues;
  const std::vector<Triangle> tris = triangles_from_delimited(indices, issues);
  if (!issues.empty()) throw MeshError(ctx, std::move(issues));
  return build_mesh(nodes, tris, mat, ctx);
}

}  // namespace hapticsim::mesh
