#include "hapticsim/physics/spring_system.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>

namespace hapticsim::physics {
namespace {

[[noreturn]] void fail(std::string_view source, const std::string& what) {
  std::ostringstream os;
  os << source << ": " << what;
  throw PhysicsError(os.str());
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

constexpr std::size_t kNoIndex = static_cast<std::size_t>(-1);

void check_constant(std::string_view source, std::string_view field, std::size_t index, double value,
                    bool strictly_positive) {
  const bool ok = std::isfinite(value) && (strictly_positive ? value > 0.0 : value >= 0.0);
  if (!ok) {
    const std::string at = index == kNoIndex ? std::string(field) : std::string(field) + "[" + std::to_string(index) + "]";
    fail(source, at + " = " + fmt(value) + ": expected a finite value " +
                     (strictly_positive ? "> 0" : ">= 0"));
  }
}

}  // namespace

SpringSystem build_spring_system(std::span<const Vec3d> positions, std::span<const Triangle> triangles,
                                 const Material& material, std::span<const ExtraSpring> extra,
                                 std::string_view source) {
  const std::size_t n = positions.size();
  if (n == 0) fail(source, "positions is empty: expected at least one node");
  if (n >= std::size_t{0xFFFFFFFFu}) fail(source, "too many nodes: " + std::to_string(n));
  for (std::size_t i = 0; i < n; ++i) {
    if (!core::is_finite(positions[i])) {
      fail(source, "positions[" + std::to_string(i) + "] = (" + fmt(positions[i].x) + ", " + fmt(positions[i].y) + ", " +
                       fmt(positions[i].z) + "): expected finite coordinates");
    }
  }
  check_constant(source, "material.node_mass", kNoIndex, material.node_mass, true);
  check_constant(source, "material.edge_ks", kNoIndex, material.edge_ks, false);
  check_constant(source, "material.edge_kd", kNoIndex, material.edge_kd, false);
  check_constant(source, "material.home_ks", kNoIndex, material.home_ks, false);
  check_constant(source, "material.home_kd", kNoIndex, material.home_kd, false);
  check_constant(source, "material.rest_ratio", kNoIndex, material.rest_ratio, false);
  if (!(material.power >= 1.0) || !std::isfinite(material.power)) {
    fail(source, "material.power = " + fmt(material.power) + ": expected a finite exponent >= 1");
  }

  // Distinct undirected edges of the triangles, as (min, max) pairs.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  edges.reserve(triangles.size() * 3);
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    for (std::size_t c = 0; c < 3; ++c) {
      if (tri[c] >= n) {
        fail(source, "triangles[" + std::to_string(t) + "][" + std::to_string(c) + "] = " + std::to_string(tri[c]) +
                         ": expected a node index < " + std::to_string(n));
      }
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
      fail(source, "triangles[" + std::to_string(t) + "] = (" + std::to_string(tri[0]) + ", " + std::to_string(tri[1]) +
                       ", " + std::to_string(tri[2]) + "): expected three distinct nodes");
    }
    for (std::size_t c = 0; c < 3; ++c) {
      const std::uint32_t a = tri[c];
      const std::uint32_t b = tri[(c + 1) % 3];
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());

  for (std::size_t e = 0; e < extra.size(); ++e) {
    const ExtraSpring& s = extra[e];
    const std::string at = "extra[" + std::to_string(e) + "]";
    if (s.i >= n) fail(source, at + ".i = " + std::to_string(s.i) + ": expected a node index < " + std::to_string(n));
    if (s.j >= n) fail(source, at + ".j = " + std::to_string(s.j) + ": expected a node index < " + std::to_string(n));
    if (s.i == s.j) fail(source, at + " joins node " + std::to_string(s.i) + " to itself: expected two distinct nodes");
    check_constant(source, at + ".ks", kNoIndex, s.ks, false);
    check_constant(source, at + ".kd", kNoIndex, s.kd, false);
    check_constant(source, at + ".rest", kNoIndex, s.rest, false);
  }

  SpringSystem sys;
  sys.law = material.law;
  sys.power = material.power;
  sys.position.assign(positions.begin(), positions.end());
  sys.prev_position = sys.position;
  sys.home = sys.position;
  sys.velocity.assign(n, Vec3d{});
  sys.mass.assign(n, material.node_mass);
  sys.inv_mass.assign(n, 1.0 / material.node_mass);
  sys.home_ks.assign(n, material.home_ks);
  sys.home_kd.assign(n, material.home_kd);

  const std::size_t m = edges.size() + extra.size();
  sys.spring_i.reserve(m);
  sys.spring_j.reserve(m);
  sys.ks.reserve(m);
  sys.kd.reserve(m);
  sys.rest.reserve(m);
  for (const auto& [a, b] : edges) {
    sys.spring_i.push_back(a);
    sys.spring_j.push_back(b);
    sys.ks.push_back(material.edge_ks);
    sys.kd.push_back(material.edge_kd);
    sys.rest.push_back(material.rest_ratio * core::norm(positions[b] - positions[a]));
  }
  sys.edge_spring_count = edges.size();
  append_springs(sys, extra);
  build_adjacency(sys);
  return sys;
}

void append_springs(SpringSystem& sys, std::span<const ExtraSpring> extra) {
  for (const ExtraSpring& s : extra) {
    sys.spring_i.push_back(s.i);
    sys.spring_j.push_back(s.j);
    sys.ks.push_back(s.ks);
    sys.kd.push_back(s.kd);
    sys.rest.push_back(s.rest);
  }
}

void build_adjacency(SpringSystem& sys) {
  // Counting sort by node: O(N + E).
  const std::size_t n = sys.node_count();
  const std::size_t m = sys.spring_count();
  sys.adj_offset.assign(n + 1, 0);
  for (std::size_t s = 0; s < m; ++s) {
    ++sys.adj_offset[sys.spring_i[s] + 1];
    ++sys.adj_offset[sys.spring_j[s] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) sys.adj_offset[i + 1] += sys.adj_offset[i];
  sys.adj_spring.resize(2 * m);
  sys.adj_node.resize(2 * m);
  std::vector<std::uint32_t> fill(sys.adj_offset.begin(), sys.adj_offset.end() - 1);
  for (std::size_t s = 0; s < m; ++s) {
    const std::uint32_t a = sys.spring_i[s];
    const std::uint32_t b = sys.spring_j[s];
    sys.adj_spring[fill[a]] = static_cast<std::uint32_t>(s);
    sys.adj_node[fill[a]++] = b;
    sys.adj_spring[fill[b]] = static_cast<std::uint32_t>(s);
    sys.adj_node[fill[b]++] = a;
  }
}

void reset_to_home(SpringSystem& sys) {
  sys.position = sys.home;
  sys.prev_position = sys.home;
  std::fill(sys.velocity.begin(), sys.velocity.end(), Vec3d{});
}

void validate(const SpringSystem& sys, std::string_view source) {
  const std::size_t n = sys.node_count();
  for (std::size_t i = 0; i < n; ++i) {
    check_constant(source, "mass", i, sys.mass[i], true);
    check_constant(source, "home_ks", i, sys.home_ks[i], false);
    check_constant(source, "home_kd", i, sys.home_kd[i], false);
  }
  for (std::size_t s = 0; s < sys.spring_count(); ++s) {
    check_constant(source, "ks", s, sys.ks[s], false);
    check_constant(source, "kd", s, sys.kd[s], false);
    check_constant(source, "rest", s, sys.rest[s], false);
  }
  if (!(sys.power >= 1.0) || !std::isfinite(sys.power)) {
    fail(source, "power = " + fmt(sys.power) + ": expected a finite exponent >= 1");
  }
}

}  // namespace hapticsim::physics
