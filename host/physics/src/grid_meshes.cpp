#include "hapticsim/physics/grid_meshes.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <utility>

namespace hapticsim::physics {

TriangleMesh make_grid(std::uint32_t nx, std::uint32_t ny, double edge) {
  if (nx < 2 || ny < 2) throw PhysicsError("make_grid: nx = " + std::to_string(nx) + ", ny = " + std::to_string(ny) +
                                           ": expected at least 2 nodes per side");
  if (!(edge > 0.0) || !std::isfinite(edge)) throw PhysicsError("make_grid: edge must be finite and > 0");
  TriangleMesh m;
  m.positions.reserve(std::size_t{nx} * ny);
  // Centred on the origin so a poke at (0, 0) hits the middle.
  const double x0 = -0.5 * edge * (nx - 1);
  const double y0 = -0.5 * edge * (ny - 1);
  for (std::uint32_t iy = 0; iy < ny; ++iy) {
    for (std::uint32_t ix = 0; ix < nx; ++ix) m.positions.push_back({x0 + edge * ix, y0 + edge * iy, 0.0});
  }
  m.triangles.reserve(std::size_t{2} * (nx - 1) * (ny - 1));
  for (std::uint32_t iy = 0; iy + 1 < ny; ++iy) {
    for (std::uint32_t ix = 0; ix + 1 < nx; ++ix) {
      const std::uint32_t a = iy * nx + ix;
      const std::uint32_t b = a + 1;
      const std::uint32_t c = a + nx;
      const std::uint32_t d = c + 1;
      if (((ix + iy) & 1U) == 0U) {
        m.triangles.push_back({a, b, d});
        m.triangles.push_back({a, d, c});
      } else {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({b, d, c});
      }
    }
  }
  return m;
}

TriangleMesh make_disc(double radius, double edge) {
  if (!(edge > 0.0) || !(radius >= edge) || !std::isfinite(radius)) {
    throw PhysicsError("make_disc: radius = " + std::to_string(radius) + ", edge = " + std::to_string(edge) +
                       ": expected finite radius >= edge > 0");
  }
  // Lattice point (a, b) sits at a*e1 + b*e2 with e1 = (1, 0), e2 = (1/2, sqrt(3)/2) times `edge`.
  const double h = std::sqrt(3.0) / 2.0;
  const int r = static_cast<int>(std::ceil(radius / (edge * h))) + 1;
  const double r2 = radius * radius * (1.0 + 1e-12);
  auto pos = [&](int a, int b) { return Vec3d{edge * (a + 0.5 * b), edge * h * b, 0.0}; };
  auto inside = [&](int a, int b) { return core::norm_squared(pos(a, b)) <= r2; };
  TriangleMesh m;
  std::map<std::pair<int, int>, std::uint32_t> index;
  m.positions.push_back(pos(0, 0));
  index[{0, 0}] = 0;
  for (int b = -r; b <= r; ++b) {
    for (int a = -2 * r; a <= 2 * r; ++a) {
      if ((a == 0 && b == 0) || !inside(a, b)) continue;
      index[{a, b}] = static_cast<std::uint32_t>(m.positions.size());
      m.positions.push_back(pos(a, b));
    }
  }
  auto id = [&](int a, int b) -> std::int64_t {
    const auto it = index.find({a, b});
    return it == index.end() ? -1 : static_cast<std::int64_t>(it->second);
  };
  for (int b = -r; b <= r; ++b) {
    for (int a = -2 * r; a <= 2 * r; ++a) {
      const std::int64_t p00 = id(a, b), p10 = id(a + 1, b), p01 = id(a, b + 1), p11 = id(a + 1, b + 1);
      if (p00 >= 0 && p10 >= 0 && p01 >= 0) {
        m.triangles.push_back({static_cast<std::uint32_t>(p00), static_cast<std::uint32_t>(p10),
                               static_cast<std::uint32_t>(p01)});
      }
      if (p10 >= 0 && p11 >= 0 && p01 >= 0) {
        m.triangles.push_back({static_cast<std::uint32_t>(p10), static_cast<std::uint32_t>(p11),
                               static_cast<std::uint32_t>(p01)});
      }
    }
  }
  return m;
}

TriangleMesh make_grid_with_nodes(std::size_t nodes, double edge) {
  const auto side = static_cast<std::uint32_t>(std::lround(std::sqrt(static_cast<double>(nodes))));
  return make_grid(side < 2 ? 2 : side, side < 2 ? 2 : side, edge);
}

TriangleMesh make_disc_with_nodes(std::size_t nodes, double edge) {
  // A triangular lattice has 2/sqrt(3) nodes per edge^2 of area.
  const double area = static_cast<double>(nodes) * edge * edge * std::sqrt(3.0) / 2.0;
  const double radius = std::sqrt(area / 3.14159265358979323846);
  return make_disc(radius < edge ? edge : radius, edge);
}

TriangleMesh make_tetrahedron(double edge) {
  const double h = std::sqrt(2.0 / 3.0) * edge;
  const double rc = edge / std::sqrt(3.0);  // circumradius of the base
  TriangleMesh m;
  m.positions = {{0.0, 0.0, h},
                 {rc, 0.0, 0.0},
                 {-0.5 * rc, 0.5 * edge, 0.0},
                 {-0.5 * rc, -0.5 * edge, 0.0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {1, 3, 2}};
  return m;
}

std::uint32_t nearest_node(const TriangleMesh& mesh, const Vec3d& p) {
  std::uint32_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const double d = core::norm_squared(mesh.positions[i] - p);
    if (d < best_d) {
      best_d = d;
      best = static_cast<std::uint32_t>(i);
    }
  }
  return best;
}

}  // namespace hapticsim::physics
