// Mechanical energy of the spring system: the potential of each spring law (the integral of
// equation (1)'s elastic term) and the kinetic energy of the nodes. Used by the reference solver's line
// search, the run-time energy monitor and the tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

// Potential of one spring with extension e = L - L_R: k e^2 / 2 (Hooke) or k |e|^(p+1) / (p+1).
inline double spring_potential(double ks, double e, ForceLaw law, double power) {
  if (law == ForceLaw::kPower) return ks * std::pow(std::fabs(e), power + 1.0) / (power + 1.0);
  return 0.5 * ks * e * e;
}

// Whole-system potential and kinetic energy. O(N + E).
double potential_energy(const SpringSystem& s);
double kinetic_energy(const SpringSystem& s);

// Energy of the given nodes (kinetic + home springs) and of every spring with at least one end among
// them (counted once, via `mark`, a per-node scratch array of node_count() zeros which is left zeroed).
// Lets the run-time monitor watch a propagation region in O(region). Positions outside are constant.
double region_energy(const SpringSystem& s, std::span<const std::uint32_t> nodes, std::span<std::uint8_t> mark);

}  // namespace hapticsim::physics
