// Net spring forces on nodes ([0053]-[0056]): the edge springs to the level-one-connected nodes plus
// the node's home spring, each by equations (1)-(2) of [0055] through core/spring_force.hpp.
//
// L(n-1) of equation (1) comes from one of two damping models:
//  - kLengthHistory: the length at the previous positions p(n-1), exactly as equation (1) is written
//    (the baseline integrator of equation (3) uses it);
//  - kVelocity: L(n-1) = L(n) - dt dL/dt with dL/dt from the node velocities, i.e. the same viscous
//    term evaluated at the current state, which the other integrators need (their velocities are not
//    the position difference over dt, and the implicit integrator linearises it).
#pragma once

#include <cstdint>
#include <limits>
#include <span>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

enum class DampingModel : std::uint8_t { kLengthHistory = 0, kVelocity = 1 };

namespace detail {

// Force on the node at `xi` from a spring ending at `xt`: equation (2) with the scalar of equation (1)
// from core::spring_scalar, and the same zero-length guard as core::spring_force (no direction, so
// zero force, never NaN). `rel_v` = v_t - v_i, `prev_d` = p_t(n-1) - p_i(n-1).
inline Vec3d spring_force_on(const Vec3d& xi, const Vec3d& xt, const Vec3d& rel_v, const Vec3d& prev_d,
                             const core::SpringParams<double>& p, double dt, DampingModel model, ForceLaw law,
                             double power) {
  const Vec3d d = xt - xi;
  const double length = core::norm(d);
  if (!(length > std::numeric_limits<double>::min())) return Vec3d{};
  double prev_length = 0.0;
  if (model == DampingModel::kLengthHistory) {
    prev_length = core::norm(prev_d);
  } else {
    prev_length = length - dt * core::dot(d, rel_v) / length;
  }
  const double f = core::spring_scalar(p, length, prev_length, dt, law, power);
  return d * (f / length);
}

}  // namespace detail

// Net force on node n (gather over its CSR slice + home spring). O(degree).
inline Vec3d node_force(const SpringSystem& s, std::uint32_t n, double dt, DampingModel model) {
  const Vec3d xi = s.position[n];
  const Vec3d vi = s.velocity[n];
  const Vec3d pi = s.prev_position[n];
  Vec3d f = detail::spring_force_on(xi, s.home[n], -vi, s.home[n] - pi, s.home_params(n), dt, model, s.law, s.power);
  for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
    const std::uint32_t j = s.adj_node[k];
    const std::uint32_t sp = s.adj_spring[k];
    f += detail::spring_force_on(xi, s.position[j], s.velocity[j] - vi, s.prev_position[j] - pi, s.spring_params(sp),
                                 dt, model, s.law, s.power);
  }
  return f;
}

// Net force on every node, spring by spring (each spring evaluated once, its force added to both
// ends): the full-mesh sweep. `out` must have node_count() elements. O(N + E), no allocation.
void all_forces(const SpringSystem& s, double dt, DampingModel model, std::span<Vec3d> out);

// Elastic (damping-free) net force on node n at the current positions: the static residual. O(degree).
Vec3d elastic_node_force(const SpringSystem& s, std::uint32_t n);

}  // namespace hapticsim::physics
