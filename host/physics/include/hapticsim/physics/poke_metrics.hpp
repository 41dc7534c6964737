// Error of a simulated deformation against the reference equilibrium, as the error-vs-run-time
// report measures it.
//
// RMS is taken over the nodes that take part in the deformation: those whose reference or simulated
// displacement from home is at least `significance` times the poke depth (an RMS over all nodes of a
// 100k mesh would be diluted by the many nodes that never move). The maximum is over all nodes.
#pragma once

#include <cstddef>
#include <span>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

struct DisplacementError {
  double rms = 0.0;      // m
  double max = 0.0;      // m
  std::size_t counted = 0;  // nodes in the RMS
};

// O(N). `simulated`, `reference` and `home` have one entry per node.
DisplacementError displacement_error(std::span<const Vec3d> simulated, std::span<const Vec3d> reference,
                                     std::span<const Vec3d> home, double depth, double significance = 1e-3);

}  // namespace hapticsim::physics
