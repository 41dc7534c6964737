// Test surfaces built in one place: bumpy jittered grids (height field, so every vertical line
// crosses once) and closed spheres (a line crosses twice).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "hapticsim/contact/spring_mesh.hpp"

namespace hapticsim::contact::testing {

struct Surface {
  std::vector<Vec3> p;
  std::vector<Triangle> t;
};

inline Surface bumpy_grid(int n, double h, double jitter, unsigned seed) {
  Surface s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = i * h + (i > 0 && i < n ? u(rng) * jitter * h : 0);
      const double y = j * h + (j > 0 && j < n ? u(rng) * jitter * h : 0);
      const double z = 0.3 * h * std::sin(0.7 * i) * std::cos(0.5 * j) + u(rng) * jitter * h;
      s.p.push_back({x, y, z});
    }
  auto id = [n](int i, int j) { return static_cast<std::int32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if ((i * 7 + j * 3) % 5 < 2) {
        s.t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        s.t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      } else {
        s.t.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
        s.t.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
      }
    }
  return s;
}

// UV sphere of radius r (outward, counter-clockwise faces).
inline Surface uv_sphere(double r, int rings, int sectors) {
  Surface s;
  s.p.push_back({0, 0, r});
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int k = 0; k < sectors; ++k) {
      const double ph = 2 * M_PI * k / sectors;
      s.p.push_back({r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th)});
    }
  }
  s.p.push_back({0, 0, -r});
  const auto south = static_cast<std::int32_t>(s.p.size() - 1);
  auto id = [sectors](int ring, int k) { return static_cast<std::int32_t>(1 + (ring - 1) * sectors + (k % sectors)); };
  for (int k = 0; k < sectors; ++k) s.t.push_back({0, id(1, k), id(1, k + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int k = 0; k < sectors; ++k) {
      s.t.push_back({id(i, k), id(i + 1, k), id(i + 1, k + 1)});
      s.t.push_back({id(i, k), id(i + 1, k + 1), id(i, k + 1)});
    }
  for (int k = 0; k < sectors; ++k) s.t.push_back({south, id(rings - 1, k + 1), id(rings - 1, k)});
  return s;
}

}  // namespace hapticsim::contact::testing
