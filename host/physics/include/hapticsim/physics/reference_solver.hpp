// The reference the error figures are measured against: the static equilibrium of the mesh with
// some nodes held at given positions, found by Newton's method on the total spring energy with a
// sparse Eigen LDLT factorisation and a backtracking line search. Converged when the largest
// free-node force is below rel_tolerance times the largest at the start (default 1e-10). Where the
// Hessian is indefinite or singular it falls back to the clamped, then the regularised one.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

struct ReferenceResult {
  std::vector<Vec3d> position;  // every node; held nodes at their given positions
  Vec3d held_force{};           // net elastic force on the held nodes at equilibrium (what the tool feels)
  int iterations = 0;
  double initial_residual = 0.0;  // N, largest free-node force at the start
  double residual = 0.0;          // N, at the end
  bool converged = false;
};

// Starts from the home positions of `sys` with the held nodes at `held_positions` (so the initial
// residual, the scale of the tolerance, is the load of the poke itself). Does not
// modify `sys`. Time per iteration: one sparse factorisation of the free nodes' 3N x 3N Hessian.
// Throws PhysicsError on mismatched spans or out-of-range indices.
ReferenceResult solve_static_equilibrium(const SpringSystem& sys, std::span<const std::uint32_t> held,
                                         std::span<const Vec3d> held_positions, double rel_tolerance = 1e-10,
                                         int max_iterations = 60);

// The same, starting from `start` (one position per node, e.g. the previous sample's equilibrium along a
// trajectory) instead of home. The tolerance is still relative to the load of the poke at home, so the
// answer is the same equilibrium to the same accuracy, in fewer iterations when the start is close (a
// quasi-static trajectory also stays on the branch it is on). Throws PhysicsError if start.size() differs
// from the node count.
ReferenceResult solve_static_equilibrium_from(const SpringSystem& sys, std::span<const std::uint32_t> held,
                                              std::span<const Vec3d> held_positions, std::span<const Vec3d> start,
                                              double rel_tolerance = 1e-10, int max_iterations = 60);

}  // namespace hapticsim::physics
