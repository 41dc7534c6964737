// The NaN/Inf guard at the actuator boundary: no non-finite value ever reaches a motor.
// The build uses -fno-math-errno but never -ffinite-math-only, so std::isfinite is a real test.
#pragma once

#include <cmath>

#include "core/vec3.hpp"

namespace hapticsim::fw {

inline bool all_finite(const core::Vec3<float>& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace hapticsim::fw
