#include "hapticsim/mesh/quality.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unordered_map>

namespace hapticsim::mesh {

namespace {

std::string g3(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

std::size_t find_root(std::vector<std::size_t>& p, std::size_t x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}

}  // namespace

MeshQuality mesh_quality(std::span<const Vec3d> nodes, std::span<const Triangle> faces) {
  MeshQuality q;
  q.nodes = nodes.size();
  q.faces = faces.size();
  std::unordered_map<std::uint64_t, std::size_t> edge_of;  // undirected key -> edge number
  std::vector<std::size_t> face_count;
  std::vector<std::array<std::size_t, 2>> ends;
  std::unordered_map<std::uint64_t, bool> directed;  // (a << 32 | b) present
  std::vector<std::size_t> root(nodes.size());
  for (std::size_t i = 0; i < root.size(); ++i) root[i] = i;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const std::size_t a = faces[f][c], b = faces[f][(c + 1) % 3], d = faces[f][(c + 2) % 3];
      const Vec3d u = nodes[b] - nodes[a], v = nodes[d] - nodes[a];
      const double cosine = dot(u, v) / (std::sqrt(dot(u, u)) * std::sqrt(dot(v, v)));
      const double deg = std::acos(std::clamp(cosine, -1.0, 1.0)) * (180.0 / std::numbers::pi);
      if (deg < q.min_angle_deg) {
        q.min_angle_deg = deg;
        q.min_angle_face = f;
      }
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      const auto [it, fresh] = edge_of.try_emplace(key, ends.size());
      if (fresh) {
        ends.push_back({a, b});
        face_count.push_back(0);
      }
      ++face_count[it->second];
      directed[(static_cast<std::uint64_t>(a) << 32) | b] = true;
      const std::size_t ra = find_root(root, a), rb = find_root(root, b);
      if (ra != rb) root[std::max(ra, rb)] = std::min(ra, rb);
    }
    bool sliver = false;
    for (int c = 0; c < 3; ++c) {
      const Vec3d u = nodes[faces[f][(c + 1) % 3]] - nodes[faces[f][c]], v = nodes[faces[f][(c + 2) % 3]] - nodes[faces[f][c]];
      const double cosine = dot(u, v) / (std::sqrt(dot(u, u)) * std::sqrt(dot(v, v)));
      sliver = sliver || std::acos(std::clamp(cosine, -1.0, 1.0)) * (180.0 / std::numbers::pi) < kSliverAngleDeg;
    }
    q.sliver_faces += sliver ? 1 : 0;
  }
  q.edges = ends.size();
  double sum = 0;
  q.edge_min = std::numeric_limits<double>::infinity();
  // Boundary: the face half a -> b of a one-face edge; on a valid surface each boundary node starts one.
  std::unordered_map<std::size_t, std::size_t> next_on_boundary;
  for (std::size_t e = 0; e < ends.size(); ++e) {
    const auto [a, b] = ends[e];
    const double l = norm(nodes[b] - nodes[a]);
    sum += l;
    if (l < q.edge_min) {
      q.edge_min = l;
      q.edge_min_a = a;
      q.edge_min_b = b;
    }
    q.edge_max = std::max(q.edge_max, l);
    if (face_count[e] == 1) {
      ++q.boundary_edges;
      if (directed.count((static_cast<std::uint64_t>(a) << 32) | b) != 0) next_on_boundary[a] = b;
      else next_on_boundary[b] = a;
    }
  }
  q.edge_mean = ends.empty() ? 0.0 : sum / static_cast<double>(ends.size());
  if (ends.empty()) q.edge_min = 0;
  std::unordered_map<std::size_t, bool> seen;
  std::vector<std::size_t> starts;
  for (const auto& [a, b] : next_on_boundary) starts.push_back(a);
  std::sort(starts.begin(), starts.end());
  for (const std::size_t s : starts) {
    if (seen.count(s) != 0) continue;
    ++q.boundary_loops;
    std::size_t v = s;
    while (seen.count(v) == 0 && next_on_boundary.count(v) != 0) {
      seen[v] = true;
      v = next_on_boundary[v];
    }
  }
  for (std::size_t i = 0; i < root.size(); ++i) q.components += find_root(root, i) == i ? 1 : 0;
  const long chi = static_cast<long>(q.nodes) - static_cast<long>(q.edges) + static_cast<long>(q.faces);
  q.genus = (2 * static_cast<long>(q.components) - chi - static_cast<long>(q.boundary_loops)) / 2;
  return q;
}

std::string format_quality(const MeshQuality& q) {
  std::string s = "quality: " + std::to_string(q.nodes) + " nodes, " + std::to_string(q.faces) + " faces, " +
                  std::to_string(q.edges) + " edges, min angle " + g3(q.min_angle_deg) + " deg (face " +
                  std::to_string(q.min_angle_face) + "), edges " + g3(q.edge_min) + " .. " + g3(q.edge_max) + " m (mean " +
                  g3(q.edge_mean) + "), ";
  s += q.boundary_loops == 0 ? std::string("closed")
                             : std::to_string(q.boundary_loops) + " boundary loop(s) (" + std::to_string(q.boundary_edges) + " edges)";
  return s + ", " + std::to_string(q.components) + " component(s), genus " + std::to_string(q.genus);
}

std::vector<std::string> quality_warnings(const MeshQuality& q, const std::string& where) {
  std::vector<std::string> out;
  if (q.sliver_faces > 0)
    out.push_back(where + ": " + std::to_string(q.sliver_faces) + " face(s) with a corner under " + g3(kSliverAngleDeg) +
                  " degrees (smallest " + g3(q.min_angle_deg) + " degrees at face " + std::to_string(q.min_angle_face) +
                  "): slivers stiffen the mesh and lower the stable step; expected corners of " + g3(kSliverAngleDeg) +
                  " degrees or more (remesh the OBJ)");
  if (q.edges > 0 && q.edge_min < kShortEdgeShare * q.edge_mean)
    out.push_back(where + ": shortest edge " + g3(q.edge_min) + " m (vertices " + std::to_string(q.edge_min_a + 1) + " and " +
                  std::to_string(q.edge_min_b + 1) + ") is " + g3(q.edge_min / q.edge_mean) + " of the mean " + g3(q.edge_mean) +
                  " m: it sets the stable step; expected edges of at least " + g3(kShortEdgeShare) + " x the mean (remesh the OBJ)");
  return out;
}

}  // namespace hapticsim::mesh
