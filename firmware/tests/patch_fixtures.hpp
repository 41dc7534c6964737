// Test patches built in one place: flat triangulated grids (the boundary is the fixed level-two
// ring), optionally a second, stiffer grid below joined by mesh-connecting springs.
#pragma once

#include <cmath>

#include "core/patch.hpp"

namespace hapticsim::core::testing {

template <typename T>
using TestPatch = Patch<T, 128, 400, 200>;

template <typename T>
struct GridSpec {
  int n = 7;                 // nodes per side
  T spacing = T(0.01);       // m
  T z = T(0);
  T ks = T(100);             // edge spring constant (N/m)
  T kd = T(0);
  T home_ks = T(10);         // home spring (N/m)
  T mass = T(1e-3);          // kg
  bool zero_rest = false;    // zero rest length: linear, pre-tensioned membrane
  bool fix_boundary = true;  // boundary nodes are the fixed ring
  T friction = T(0);
};

// Node (i, j) has index base + j * n + i. Faces are counter-clockwise seen from +z (outward normal
// +z), two per grid cell, split along the (i, j) -> (i + 1, j + 1) diagonal.
template <class P>
inline int add_grid(P& p, const GridSpec<typename P::Scalar>& g) {
  using T = typename P::Scalar;
  const int base = p.node_count;
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.n; ++i) {
      NodeInit<T> ni;
      ni.position = {static_cast<T>(i) * g.spacing, static_cast<T>(j) * g.spacing, g.z};
      ni.home = ni.position;
      ni.mass = g.mass;
      ni.home_spring = {g.home_ks, T(0), T(0)};
      ni.fixed = g.fix_boundary && (i == 0 || j == 0 || i == g.n - 1 || j == g.n - 1);
      ni.id = base + j * g.n + i;
      (void)p.add_node(ni);
    }
  }
  auto idx = [&](int i, int j) { return base + j * g.n + i; };
  auto spring = [&](int a, int b) {
    const T rest = g.zero_rest ? T(0) : norm(p.pos[b] - p.pos[a]);
    (void)p.add_spring(a, b, {g.ks, g.kd, rest});
  };
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.n; ++i) {
      if (i + 1 < g.n) spring(idx(i, j), idx(i + 1, j));
      if (j + 1 < g.n) spring(idx(i, j), idx(i, j + 1));
      if (i + 1 < g.n && j + 1 < g.n) spring(idx(i, j), idx(i + 1, j + 1));
    }
  }
  for (int j = 0; j + 1 < g.n; ++j) {
    for (int i = 0; i + 1 < g.n; ++i) {
      (void)p.add_face(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), g.friction, p.face_count);
      (void)p.add_face(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1), g.friction, p.face_count);
    }
  }
  return base;
}

// Index of the face containing (x, y) in a grid added at node 0 (cell split as in add_grid).
template <typename T>
inline int grid_face_at(const GridSpec<T>& g, T x, T y) {
  const int i = static_cast<int>(std::floor(x / g.spacing));
  const int j = static_cast<int>(std::floor(y / g.spacing));
  const T fx = x / g.spacing - static_cast<T>(i), fy = y / g.spacing - static_cast<T>(j);
  const int cell = j * (g.n - 1) + i;
  return 2 * cell + (fx >= fy ? 0 : 1);
}

}  // namespace hapticsim::core::testing
