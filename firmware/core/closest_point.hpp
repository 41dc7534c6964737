// The point of a triangle nearest to a point, as barycentric weights (the region test of Ericson,
// "Real-Time Collision Detection", 5.1.5): inside, on an edge or at a vertex, always weights >= 0
// summing to 1. The board renders on it when the tool has left every face of its patch, so the
// weights go on from where the tool crossed the face's border. A degenerate face gives finite weights (a
// vertex, or a point of its one non-degenerate edge).
#pragma once

#include "core/vec3.hpp"

namespace hapticsim::core {

template <typename T>
inline void closest_point_weights(const Vec3<T>& p, const Vec3<T>& a, const Vec3<T>& b, const Vec3<T>& c, T (&w)[3]) {
  auto set = [&](T wa, T wb, T wc) {
    w[0] = wa;
    w[1] = wb;
    w[2] = wc;
  };
  const Vec3<T> ab = b - a, ac = c - a, ap = p - a;
  const T d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= T(0) && d2 <= T(0)) return set(T(1), T(0), T(0));
  const Vec3<T> bp = p - b;
  const T d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= T(0) && d4 <= d3) return set(T(0), T(1), T(0));
  const T vc = d1 * d4 - d3 * d2;
  if (vc <= T(0) && d1 >= T(0) && d3 <= T(0) && d1 - d3 > T(0)) {
    const T v = d1 / (d1 - d3);
    return set(T(1) - v, v, T(0));
  }
  const Vec3<T> cp = p - c;
  const T d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= T(0) && d5 <= d6) return set(T(0), T(0), T(1));
  const T vb = d5 * d2 - d1 * d6;
  if (vb <= T(0) && d2 >= T(0) && d6 <= T(0) && d2 - d6 > T(0)) {
    const T v = d2 / (d2 - d6);
    return set(T(1) - v, T(0), v);
  }
  const T va = d3 * d6 - d5 * d4;
  if (va <= T(0) && (d4 - d3) >= T(0) && (d5 - d6) >= T(0) && (d4 - d3) + (d5 - d6) > T(0)) {
    const T v = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return set(T(0), T(1) - v, v);
  }
  const T sum = va + vb + vc;
  if (!(sum > T(0))) return set(T(1), T(0), T(0));
  const T v = vb / sum, u = vc / sum;
  set(T(1) - v - u, v, u);
}

}  // namespace hapticsim::core
