// Force magnitude clamp at the actuator boundary.
// The clamp scales the whole vector rather than saturating each axis, so when it engages the user still
// feels the force in the direction the tissue pushes (a per-axis clamp would bend it towards a diagonal).
#pragma once

#include <cmath>

#include "core/scalar.hpp"
#include "core/vec3.hpp"

namespace hapticsim::fw {

using Vec3f = core::Vec3<float>;

// Largest absolute component; used to pre-scale so that |f|^2 cannot overflow for huge forces.
// core::max_of (a compare and a conditional move) rather than std::fmax, which is an out-of-line newlib call
// classifying both arguments on the Cortex-M4F (~40 instructions, four per tick here: ~1/4 of the safety
// layer's cost under QEMU, fw_report.py). Only the NaN case differs, and it gives no other result: the callers
// pass finite vectors (the output stage's finite guard runs first), and a NaN component makes the scaled
// vector below NaN either way, which the final finite guard zeroes.
inline float max_abs_component(const Vec3f& f) {
  return core::max_of(std::fabs(f.x), core::max_of(std::fabs(f.y), std::fabs(f.z)));
}

// Returns f when |f| <= max_n, else f scaled to length max_n. Requires finite f (the finite guard runs
// first); a non-positive or non-finite limit yields zero, the safe reading of a broken limit.
inline Vec3f clamp_magnitude(const Vec3f& f, float max_n) {
  if (!(max_n > 0.0f) || !std::isfinite(max_n)) return Vec3f{};
  const float a = max_abs_component(f);
  if (!(a > 0.0f)) return Vec3f{};
  // Pre-scaled by the largest component so forces near FLT_MAX keep their direction.
  const Vec3f u = f / a;
  const float nu = core::norm(u);  // in [1, sqrt(3)]
  if (a <= max_n / nu) return f;
  return u * (max_n / nu);
}

}  // namespace hapticsim::fw
