// Block 520 of method 500 (Fig. 10A): the bounding box around the tool point whose shape follows the
// movement history ([0080]): longer in the direction of motion, larger when the tool moves fast.
// Also bounds the search range between two ticks ([0081]). O(1), no state beyond MotionHistory.
#pragma once

#include <cmath>

#include "core/vec3.hpp"

namespace hapticsim::core {

template <typename T>
struct Aabb {
  Vec3<T> lo{}, hi{};
  constexpr bool contains(const Vec3<T>& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
};

// A velocity estimate filtered over the last ticks. The filter (first order, weight `smoothing` on
// the old value) keeps encoder quantisation from making the box flicker.
template <typename T>
struct MotionHistory {
  Vec3<T> last{};
  Vec3<T> velocity{};
  bool primed = false;

  void update(const Vec3<T>& p, T dt, T smoothing = T(0.5)) {
    if (primed && dt > T(0)) {
      const Vec3<T> v = (p - last) / dt;
      velocity = velocity * smoothing + v * (T(1) - smoothing);
    }
    last = p;
    primed = true;
  }
};

template <typename T>
struct MotionBoxParams {
  T base_half_extent = T(0.005);  // m: at rest; at least the longest edge of the mesh near the tool
  T lookahead = T(0.01);          // s: how far ahead along the motion the box reaches
  T speed_gain = T(0.005);        // s: extra half-extent in every direction per m/s of speed
};

// The box: the base cube, grown by speed_gain*|v| on all sides, then stretched forward by
// v*lookahead (only on the side the tool is moving to).
template <typename T>
inline Aabb<T> motion_box(const Vec3<T>& p, const Vec3<T>& velocity, const MotionBoxParams<T>& prm) {
  const T speed = is_finite(velocity) ? norm(velocity) : T(0);
  const T r = prm.base_half_extent + prm.speed_gain * speed;
  Aabb<T> b{p - Vec3<T>{r, r, r}, p + Vec3<T>{r, r, r}};
  if (speed > T(0)) {
    const Vec3<T> ahead = velocity * prm.lookahead;
    b.lo.x += std::fmin(ahead.x, T(0));
    b.lo.y += std::fmin(ahead.y, T(0));
    b.lo.z += std::fmin(ahead.z, T(0));
    b.hi.x += std::fmax(ahead.x, T(0));
    b.hi.y += std::fmax(ahead.y, T(0));
    b.hi.z += std::fmax(ahead.z, T(0));
  }
  return b;
}

}  // namespace hapticsim::core
