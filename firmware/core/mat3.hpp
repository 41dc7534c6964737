// A symmetric 3x3 block (the stiffness of one node against its own motion) and its solve by
// Cholesky factorisation. Fixed size, no allocation; about 30 flops. The solve refuses (returns
// false) when the block is not clearly positive definite, so callers can fall back to a step that
// needs no inverse (compressed springs can make a node's block indefinite: buckling).
#pragma once

#include <cmath>

#include "core/vec3.hpp"

namespace hapticsim::core {

template <typename T>
struct Sym3 {
  T xx{}, xy{}, xz{}, yy{}, yz{}, zz{};

  // this += a * I + b * u u^T
  constexpr void add_iso_axial(T a, T b, const Vec3<T>& u) {
    xx += a + b * u.x * u.x;
    yy += a + b * u.y * u.y;
    zz += a + b * u.z * u.z;
    xy += b * u.x * u.y;
    xz += b * u.x * u.z;
    yz += b * u.y * u.z;
  }
};

// Solves K x = b for symmetric positive definite K. Returns false (x untouched) when a pivot is not
// above `rel_eps` times the largest diagonal entry or the input is not finite.
template <typename T>
inline bool solve_spd3(const Sym3<T>& k, const Vec3<T>& b, Vec3<T>& x, T rel_eps = T(1e-6)) {
  const T scale = std::fmax(std::fabs(k.xx), std::fmax(std::fabs(k.yy), std::fabs(k.zz)));
  if (!(scale > T(0)) || !std::isfinite(scale)) return false;
  const T floor = rel_eps * scale;
  const T d0 = k.xx;
  if (!(d0 > floor)) return false;
  const T l00 = std::sqrt(d0);
  const T l10 = k.xy / l00, l20 = k.xz / l00;
  const T d1 = k.yy - l10 * l10;
  if (!(d1 > floor)) return false;
  const T l11 = std::sqrt(d1);
  const T l21 = (k.yz - l20 * l10) / l11;
  const T d2 = k.zz - l20 * l20 - l21 * l21;
  if (!(d2 > floor)) return false;
  const T l22 = std::sqrt(d2);
  // Forward then back substitution.
  const T y0 = b.x / l00;
  const T y1 = (b.y - l10 * y0) / l11;
  const T y2 = (b.z - l20 * y0 - l21 * y1) / l22;
  const T x2 = y2 / l22;
  const T x1 = (y1 - l21 * x2) / l11;
  const T x0 = (y0 - l10 * x1 - l20 * x2) / l00;
  const Vec3<T> r{x0, x1, x2};
  if (!is_finite(r)) return false;
  x = r;
  return true;
}

}  // namespace hapticsim::core
