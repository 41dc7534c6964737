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
  std::vector<std::uint32_t> offset(n + 1, 0);
  for (std::size_t s = 0; s < m; ++s) {
    if (sys.spring_i[s] == sys.spring_j[s]) continue;  // retired
    ++offset[sys.spring_i[s] + 1];
    ++offset[sys.spring_j[s] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] += offset[i];
  sys.adj_spring.resize(offset[n]);
  sys.adj_node.resize(offset[n]);
  sys.adj_begin.assign(offset.begin(), offset.end() - 1);
  sys.adj_end.assign(offset.begin(), offset.end() - 1);
  for (std::size_t s = 0; s < m; ++s) {
    const std::uint32_t a = sys.spring_i[s];
    const std::uint32_t b = sys.spring_j[s];
    if (a == b) continue;
    sys.adj_spring[sys.adj_end[a]] = static_cast<std::uint32_t>(s);
    sys.adj_node[sys.adj_end[a]++] = b;
    sys.adj_spring[sys.adj_end[b]] = static_cast<std::uint32_t>(s);
    sys.adj_node[sys.adj_end[b]++] = a;
  }
  sys.adj_capacity.resize(n);
  for (std::size_t i = 0; i < n; ++i) sys.adj_capacity[i] = sys.adj_end[i] - sys.adj_begin[i];
  sys.adj_unused = 0;
}

namespace {

void list_push(SpringSystem& sys, std::uint32_t n, std::uint32_t spring, std::uint32_t other) {
  if (sys.adj_end[n] - sys.adj_begin[n] == sys.adj_capacity[n]) {
    // Full: the list moves to the end of the arrays with room to grow; its old slot is left unused.
    const std::uint32_t deg = sys.adj_end[n] - sys.adj_begin[n];
    const auto at = static_cast<std::uint32_t>(sys.adj_spring.size());
    const std::uint32_t cap = 2 * deg + 2;
    sys.adj_spring.resize(at + cap);
    sys.adj_node.resize(at + cap);
    std::copy(sys.adj_spring.begin() + sys.adj_begin[n], sys.adj_spring.begin() + sys.adj_end[n], sys.adj_spring.begin() + at);
    std::copy(sys.adj_node.begin() + sys.adj_begin[n], sys.adj_node.begin() + sys.adj_end[n], sys.adj_node.begin() + at);
    sys.adj_unused += sys.adj_capacity[n] + cap - deg;
    sys.adj_begin[n] = at;
    sys.adj_end[n] = at + deg;
    sys.adj_capacity[n] = cap;
  }
  --sys.adj_unused;
  sys.adj_spring[sys.adj_end[n]] = spring;
  sys.adj_node[sys.adj_end[n]++] = other;
}

void list_erase(SpringSystem& sys, std::uint32_t n, std::uint32_t spring) {
  for (std::uint32_t k = sys.adj_begin[n]; k < sys.adj_end[n]; ++k) {
    if (sys.adj_spring[k] != spring) continue;
    const std::uint32_t last = --sys.adj_end[n];
    sys.adj_spring[k] = sys.adj_spring[last];
    sys.adj_node[k] = sys.adj_node[last];
    ++sys.adj_unused;
    return;
  }
}

}  // namespace

void add_nodes(SpringSystem& sys, std::size_t count) {
  const std::size_t n = sys.node_count() + count;
  if (n >= std::size_t{0xFFFFFFFFu}) fail("spring system", "too many nodes: " + std::to_string(n));
  sys.position.resize(n);
  sys.prev_position.resize(n);
  sys.velocity.resize(n);
  sys.home.resize(n);
  sys.mass.resize(n, 1.0);
  sys.inv_mass.resize(n, 1.0);
  sys.home_ks.resize(n, 0.0);
  sys.home_kd.resize(n, 0.0);
  const auto end = static_cast<std::uint32_t>(sys.adj_spring.size());
  sys.adj_begin.resize(n, end);
  sys.adj_end.resize(n, end);
  sys.adj_capacity.resize(n, 0);
}

std::uint32_t add_spring(SpringSystem& sys, std::uint32_t i, std::uint32_t j, double ks, double kd, double rest) {
  const std::size_t n = sys.node_count();
  if (i >= n || j >= n || i == j) {
    std::ostringstream os;
    os << "(" << i << ", " << j << "): expected two distinct node indices < " << n;
    fail("add_spring", os.str());
  }
  std::uint32_t s;
  if (!sys.retired.empty()) {
    s = sys.retired.back();
    sys.retired.pop_back();
  } else {
    s = static_cast<std::uint32_t>(sys.spring_count());
    sys.spring_i.push_back(0);
    sys.spring_j.push_back(0);
    sys.ks.push_back(0);
    sys.kd.push_back(0);
    sys.rest.push_back(0);
  }
  // Mostly unused slots: compact first (O(N + E), amortised over the edits that left them), while s is in no
  // list and looks retired (both ends the same), so the rebuilt lists leave it out.
  if (sys.adj_unused > sys.adj_spring.size() / 2 + 64) build_adjacency(sys);
  sys.spring_i[s] = i;
  sys.spring_j[s] = j;
  list_push(sys, i, s, j);
  list_push(sys, j, s, i);
  sys.ks[s] = ks;
  sys.kd[s] = kd;
  sys.rest[s] = rest;
  return s;
}

void retire_spring(SpringSystem& sys, std::uint32_t s) {
  if (sys.is_retired(s)) return;
  list_erase(sys, sys.spring_i[s], s);
  list_erase(sys, sys.spring_j[s], s);
  sys.spring_j[s] = sys.spring_i[s];
  sys.ks[s] = 0.0;
  sys.kd[s] = 0.0;
  sys.rest[s] = 0.0;
  sys.retired.push_back(s);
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
