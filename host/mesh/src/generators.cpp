#include "hapticsim/mesh/generators.hpp"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <unordered_map>

namespace hapticsim::mesh {
namespace {

void require(bool ok, const char* name, const std::string& value, const char* expected) {
  if (!ok) throw MeshError({}, {{IssueKind::kBadParameter, std::string("generator.") + name, kNoIndex, value, expected}});
}

std::string num(double v) { return std::to_string(v); }

}  // namespace

Surface make_grid(unsigned nx, unsigned ny, double width, double height) {
  require(nx >= 1 && nx <= 4096, "nx", std::to_string(nx), "1 <= nx <= 4096");
  require(ny >= 1 && ny <= 4096, "ny", std::to_string(ny), "1 <= ny <= 4096");
  require(width > 0 && std::isfinite(width), "width", num(width), "a finite width > 0 m");
  require(height > 0 && std::isfinite(height), "height", num(height), "a finite height > 0 m");
  Surface s;
  s.nodes.reserve(static_cast<std::size_t>(nx + 1) * (ny + 1));
  s.faces.reserve(2 * static_cast<std::size_t>(nx) * ny);
  for (unsigned j = 0; j <= ny; ++j)
    for (unsigned i = 0; i <= nx; ++i)
      s.nodes.push_back({width * (static_cast<double>(i) / nx - 0.5), height * (static_cast<double>(j) / ny - 0.5), 0.0});
  const auto id = [nx](unsigned i, unsigned j) { return static_cast<Index>(j * (nx + 1) + i); };
  for (unsigned j = 0; j < ny; ++j) {
    for (unsigned i = 0; i < nx; ++i) {
      const Index a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if ((i + j) % 2 == 0) {  // diagonal a-c
        s.faces.push_back({a, b, c});
        s.faces.push_back({a, c, d});
      } else {  // diagonal b-d
        s.faces.push_back({a, b, d});
        s.faces.push_back({b, c, d});
      }
    }
  }
  return s;
}

Surface make_disc(double radius, unsigned rings) {
  require(radius > 0 && std::isfinite(radius), "radius", num(radius), "a finite radius > 0 m");
  require(rings >= 1 && rings <= 1024, "rings", std::to_string(rings), "1 <= rings <= 1024");
  Surface s;
  s.nodes.push_back({0, 0, 0});
  std::vector<Index> ring_start{0};
  for (unsigned k = 1; k <= rings; ++k) {
    ring_start.push_back(static_cast<Index>(s.nodes.size()));
    const unsigned count = 6 * k;
    const double r = radius * k / rings;
    for (unsigned j = 0; j < count; ++j) {
      const double a = 2.0 * std::numbers::pi * j / count;
      s.nodes.push_back({r * std::cos(a), r * std::sin(a), 0.0});
    }
  }
  // Between ring k-1 (m nodes) and ring k (6k nodes): walk both rings by angle, always advancing the
  // one whose next node comes first, so each triangle spans the smallest angular step.
  for (unsigned k = 1; k <= rings; ++k) {
    const unsigned m = k == 1 ? 1 : 6 * (k - 1);
    const unsigned o = 6 * k;
    const auto in = [&](unsigned i) { return ring_start[k - 1] + (i % m); };
    const auto out = [&](unsigned j) { return ring_start[k] + (j % o); };
    if (k == 1) {
      for (unsigned j = 0; j < o; ++j) s.faces.push_back({0, out(j), out(j + 1)});
      continue;
    }
    unsigned i = 0, j = 0;
    while (i < m || j < o) {
      // Compare the angles of the next nodes, (j+1)/o against (i+1)/m, in integers.
      const bool advance_outer = i == m || (j < o && static_cast<std::uint64_t>(j + 1) * m <= static_cast<std::uint64_t>(i + 1) * o);
      if (advance_outer) {
        s.faces.push_back({in(i), out(j), out(j + 1)});
        ++j;
      } else {
        s.faces.push_back({in(i), out(j), in(i + 1)});
        ++i;
      }
    }
  }
  return s;
}

Surface make_icosphere(double radius, unsigned subdivisions) {
  require(radius > 0 && std::isfinite(radius), "radius", num(radius), "a finite radius > 0 m");
  require(subdivisions <= 9, "subdivisions", std::to_string(subdivisions), "0 <= subdivisions <= 9");
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  Surface s;
  s.nodes = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
             {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  s.faces = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
             {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  // Orientation by construction, not by trusting the table: outward normal points away from the centre.
  for (Triangle& t : s.faces) {
    const Vec3d a = s.nodes[t[0]], b = s.nodes[t[1]], c = s.nodes[t[2]];
    if (dot(cross(b - a, c - a), a + b + c) < 0) std::swap(t[1], t[2]);
  }
  for (Vec3d& v : s.nodes) v = v / norm(v);
  for (unsigned level = 0; level < subdivisions; ++level) {
    std::unordered_map<std::uint64_t, Index> mid;
    mid.reserve(s.faces.size() * 2);
    const auto midpoint = [&](Index a, Index b) {
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      auto [it, inserted] = mid.try_emplace(key, static_cast<Index>(s.nodes.size()));
      if (inserted) {
        const Vec3d m = s.nodes[a] + s.nodes[b];
        s.nodes.push_back(m / norm(m));
      }
      return it->second;
    };
    std::vector<Triangle> next;
    next.reserve(s.faces.size() * 4);
    for (const Triangle& t : s.faces) {
      const Index ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({t[1], bc, ab});
      next.push_back({t[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    s.faces = std::move(next);
  }
  for (Vec3d& v : s.nodes) v = v * radius;
  return s;
}

LayeredOrgan make_layered_organ(const Vec3d& radii, double inner_scale, unsigned subdivisions) {
  require(radii.x > 0 && radii.y > 0 && radii.z > 0 && core::is_finite(radii), "radii",
          std::string("(") + num(radii.x) + ", " + num(radii.y) + ", " + num(radii.z) + ")", "three finite semi-axes > 0 m");
  require(inner_scale > 0 && inner_scale < 1, "inner_scale", num(inner_scale), "0 < inner_scale < 1");
  LayeredOrgan o;
  o.outer = make_icosphere(1.0, subdivisions);
  for (Vec3d& v : o.outer.nodes) v = {v.x * radii.x, v.y * radii.y, v.z * radii.z};
  o.inner = o.outer;
  for (Vec3d& v : o.inner.nodes) v = v * inner_scale;
  o.links.reserve(o.outer.nodes.size());
  for (std::size_t i = 0; i < o.outer.nodes.size(); ++i) o.links.emplace_back(static_cast<Index>(i), static_cast<Index>(i));
  return o;
}

LayeredOrgan make_inner_layer(const Surface& outer, double depth) {
  require(depth > 0 && std::isfinite(depth), "inner_depth", num(depth), "a depth > 0 m");
  LayeredOrgan o;
  o.outer = outer;
  o.inner = outer;
  std::vector<Vec3d> normal(outer.nodes.size(), Vec3d{});
  for (const Triangle& t : outer.faces) {
    const Vec3d n = cross(outer.nodes[t[1]] - outer.nodes[t[0]], outer.nodes[t[2]] - outer.nodes[t[0]]);  // 2 x area
    for (const Index v : t) normal[v] += n;
  }
  for (std::size_t i = 0; i < outer.nodes.size(); ++i) {
    const double len = norm(normal[i]);
    if (len > 0) o.inner.nodes[i] = outer.nodes[i] - normal[i] * (depth / len);
  }
  for (std::size_t f = 0; f < outer.faces.size(); ++f) {
    const Triangle& t = outer.faces[f];
    const auto& a = o.outer.nodes;
    const auto& b = o.inner.nodes;
    const Vec3d no = cross(a[t[1]] - a[t[0]], a[t[2]] - a[t[0]]), ni = cross(b[t[1]] - b[t[0]], b[t[2]] - b[t[0]]);
    if (!(dot(no, ni) > 0)) {
      const std::string why = "a depth that keeps every inner face the right way round (face " + std::to_string(f) +
                              " folds over: the surface is thinner than about twice the depth there or too sharply curved)";
      require(false, "inner_depth", num(depth), why.c_str());
    }
  }
  o.links.reserve(outer.nodes.size());
  for (std::size_t i = 0; i < outer.nodes.size(); ++i) o.links.emplace_back(static_cast<Index>(i), static_cast<Index>(i));
  return o;
}

}  // namespace hapticsim::mesh
