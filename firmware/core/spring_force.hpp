// The force one spring exerts on one of its nodes: patent equations (1) and (2) of [0055], and the
// higher-power alternative of [0130] (second bullet). Written once here and used by the firmware on
// its patch and by the host on the whole mesh.
//
// Sign convention. Equation (2) points the force along the unit vector from the node Vi to the
// spring's terminal Vt, so a positive scalar F pulls Vi towards Vt (a stretched spring). Taken
// literally with that direction, the "- k_d [L(n) - L(n-1)] / dt" term of equation (1) would push
// harder apart while the spring is lengthening, i.e. it would inject energy. We therefore read the
// damping term as opposing the change of length, which is what a viscous damper does:
//     F(n) = k_s [L(n) - L_R] + k_d [L(n) - L(n-1)] / dt            (force towards Vt)
// which is equation (1) with the force expressed as the restoring force on Vt's side. Energy-decay
// tests pin this choice.
//
// A spring of zero current length has no direction: its force is zero, never NaN ([0044] home
// springs at rest are the common case).
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>

#include "core/vec3.hpp"

namespace hapticsim::core {

enum class ForceLaw : unsigned char {
  kHooke = 0,       // equation (1): linear in the extension
  kPower = 1,       // [0130]: F = k_s * e * |e|^(p-1) with extension e = L - L_R (k_s in N/m^p)
};

template <typename T>
struct SpringParams {
  T ks{};          // spring constant (N/m, or N/m^p for the power law)
  T kd{};          // damping constant (N s/m)
  T rest{};        // rest length L_R (m); zero for home springs
};

// Scalar magnitude F(n) of equation (1), positive when the spring pulls the node towards its terminal.
// `dt` must be positive; `prev_length` is L(n-1).
template <typename T>
constexpr T spring_scalar(const SpringParams<T>& s, T length, T prev_length, T dt,
                          ForceLaw law = ForceLaw::kHooke, T power = T(2)) {
  const T e = length - s.rest;
  T elastic = s.ks * e;
  if (law == ForceLaw::kPower) {
    elastic = s.ks * e * std::pow(std::fabs(e), power - T(1));
  }
  return elastic + s.kd * (length - prev_length) / dt;
}

// Vector force on node `xi` from a spring whose other end is `xt` (equation (2)).
// Writes the current length to *length_out (for use as L(n-1) next step) when it is not null.
template <typename T>
inline Vec3<T> spring_force(const Vec3<T>& xi, const Vec3<T>& xt, const SpringParams<T>& s, T prev_length, T dt,
                            std::type_identity_t<T>* length_out = nullptr, ForceLaw law = ForceLaw::kHooke,
                            T power = T(2)) {
  const Vec3<T> d = xt - xi;
  const T length = norm(d);
  if (length_out != nullptr) *length_out = length;
  // Below the smallest normal number the direction is meaningless (and 1/L may overflow).
  if (!(length > std::numeric_limits<T>::min())) return Vec3<T>{};
  const T f = spring_scalar(s, length, prev_length, dt, law, power);
  return d * (f / length);
}

}  // namespace hapticsim::core
