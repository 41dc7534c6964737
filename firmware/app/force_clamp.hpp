// Force magnitude clamp at the actuator boundary.
// The clamp scales the whole vector rather than saturating each axis, so when it engages the user still
// feels the force in the direction the tissue pushes (a per-axis clamp would bend it towards a diagonal).
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

#include "core/scalar.hpp"
#include "core/vec3.hpp"

namespace hapticsim::fw {

using Vec3f = core::Vec3<float>;

// Largest absolute component; used to pre-scale so that |f|^2 cannot overflow for huge forces.
// core::max_of (a compare and a conditional move) rather than std::fmax, which is an out-of-line newlib call
// classifying both arguments on the Cortex-M4F (four per tick here). Only the NaN case differs, and it gives
// no other result: the callers pass finite vectors (the output stage's finite guard runs first), and a NaN
// component makes the scaled vector below NaN either way, which the final finite guard zeroes.
inline float max_abs_component(const Vec3f& f) {
  return core::max_of(std::fabs(f.x), core::max_of(std::fabs(f.y), std::fabs(f.z)));
}

// A magnitude limit with the checks that depend on the limit alone done once, when it is set (the output
// stage's configure), not in every tick's clamp: whether it is usable (positive and finite) and its square.
// clamp_magnitude(f, MagnitudeLimit::of(m)) is clamp_magnitude(f, m) for every f and m, bit for bit.
struct MagnitudeLimit {
  float max_n = 0.0f;
  float max_n2 = 0.0f;  // max_n * max_n (+inf for max_n > ~1.8e19, which is right: see clamp_magnitude)
  bool usable = false;  // max_n > 0 and finite; a broken limit clamps everything to zero

  static MagnitudeLimit of(float max_n) {
    MagnitudeLimit l;
    l.max_n = max_n;
    l.usable = max_n > 0.0f && std::isfinite(max_n);
    l.max_n2 = l.usable ? max_n * max_n : 0.0f;
    return l;
  }
};

// Returns f when |f| <= max_n, else f scaled to length max_n. Requires finite f (the finite guard runs
// first); a non-positive or non-finite limit yields zero, the safe reading of a broken limit.
// Runs twice per tick (the clamp and the slew limiter), so the common case costs no divide and no root: with
// the largest component in [2^-60, 2^60], |f|^2 can neither overflow nor lose its value to underflow, and an
// unclamped f is the comparison |f|^2 <= max_n^2 alone (max_n^2 overflowing to +inf passes every such f, which
// is right: |f| < 2^61 < max_n then). Only a clamped f pays one root and one divide. Outside that range the
// vector is pre-scaled by its largest component first, so forces near FLT_MAX keep their direction.
// a in (2^-60, 2^60) for a = max_abs_component(f): one unsigned compare of the bit pattern (an abs value's bits
// order as its value; +0 and NaN fall outside) instead of two float compares against literal-pool constants.
inline bool in_fast_clamp_range(float a) {
  constexpr std::uint32_t lo = std::bit_cast<std::uint32_t>(0x1p-60f);
  constexpr std::uint32_t hi = std::bit_cast<std::uint32_t>(0x1p60f);
  return std::bit_cast<std::uint32_t>(a) - lo - 1u < hi - lo - 1u;
}

inline Vec3f clamp_magnitude(const Vec3f& f, const MagnitudeLimit& lim) {
  if (!lim.usable) return Vec3f{};
  const float a = max_abs_component(f);
  if (in_fast_clamp_range(a)) {  // (a > 0 here)
    const float n2 = core::norm_squared(f);
    if (n2 <= lim.max_n2) return f;
    return f * (lim.max_n / std::sqrt(n2));
  }
  if (!(a > 0.0f)) return Vec3f{};
  const Vec3f u = f / a;  // (not f * (1 / a): 1 / a overflows for subnormal a)
  const float nu = core::norm(u);  // in [1, sqrt(3)]
  if (a <= lim.max_n / nu) return f;
  return u * (lim.max_n / nu);
}

inline Vec3f clamp_magnitude(const Vec3f& f, float max_n) { return clamp_magnitude(f, MagnitudeLimit::of(max_n)); }

}  // namespace hapticsim::fw
