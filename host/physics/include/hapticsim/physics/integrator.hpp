// The time integrators of the deformation engine ([0057]-[0058] block 330, and the stable ones the
// project adds, see DESIGN.md "Numerics").
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "hapticsim/physics/forces.hpp"

namespace hapticsim::physics {

enum class Integrator : std::uint8_t {
  // Equation (3) of [0057] as written: p(n) = p(n-1) + v(n-1) dt + F/(2m) dt^2, with v advanced by
  // the same F (v(n) = v(n-1) + F/m dt) and damping from the length history of equation (1).
  // Undamped it gains energy at every dt (its amplification is sqrt(1 + (w dt)^2 / 2) > 1); damping
  // makes it usable in a window of dt. Kept as the baseline.
  kPatentEq3 = 0,
  // Semi-implicit (symplectic) Euler: v += F/m dt, then p += v dt. Stable for
  // dt < (2/w)(sqrt(1 + z^2) - z); conserves a shadow energy when undamped.
  kSymplecticEuler = 1,
  // Velocity Verlet (kick-drift-kick), second order; the damping force of the closing kick uses the
  // half-step velocity. Two force evaluations per step.
  kVelocityVerlet = 2,
  // Backward Euler, one Newton step per time step on a sparse (M + dt C + dt^2 K) system
  // (Baraff-Witkin); unconditionally stable, dissipative: for stiff tissue and long steps.
  kImplicitEuler = 3,
};

inline constexpr Integrator kAllIntegrators[] = {Integrator::kPatentEq3, Integrator::kSymplecticEuler,
                                                  Integrator::kVelocityVerlet, Integrator::kImplicitEuler};

std::string_view to_string(Integrator integrator);
// Accepts "eq3", "symplectic_euler", "velocity_verlet", "implicit_euler"; throws PhysicsError naming
// `where` (e.g. "scene.toml: physics.integrator") and the accepted values otherwise.
Integrator parse_integrator(std::string_view text, std::string_view where);

constexpr bool is_explicit(Integrator i) { return i != Integrator::kImplicitEuler; }

// The damping model each integrator is written for (see forces.hpp).
constexpr DampingModel default_damping(Integrator i) {
  return i == Integrator::kPatentEq3 ? DampingModel::kLengthHistory : DampingModel::kVelocity;
}

// Spectral radius of one step of the integrator on the linear one-degree-of-freedom oscillator
// x'' = -w^2 x - 2 z w x' (natural frequency w = sqrt(k/m), damping ratio z = c / (2 sqrt(k m))),
// step dt, with the integrator's own damping model. Above 1 the step amplifies. O(1).
double amplification(Integrator integrator, double omega, double zeta, double dt);

// The largest dt for which amplification() <= 1 (found on a log grid, then by bisection), or
// +infinity for the implicit integrator, or 0 when no dt is stable (eq. (3) without damping). O(1).
double stable_dt_bound(Integrator integrator, double omega, double zeta);

// The closed form for symplectic Euler with velocity damping: (2/w)(sqrt(1 + z^2) - z);
// 2 sqrt(m/k) without damping.
double symplectic_dt_bound(double omega, double zeta);

}  // namespace hapticsim::physics
