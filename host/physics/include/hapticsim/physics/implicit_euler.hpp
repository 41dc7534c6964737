// Backward Euler for stiff tissue: one linearised step per time step (Baraff and Witkin's form)
//     (M + dt C + dt^2 K) dv = dt (F(x, v) - dt K v),   v' = v + dv,   x' = x + dt v'
// over a set of free nodes (all nodes but the held ones in full-mesh mode, the active set in method
// 300); nodes outside the set are fixed boundary for the step. The sparse solve is Eigen's
// Jacobi-preconditioned conjugate gradient (the system is symmetric positive definite once the
// compressive geometric stiffness is clamped), with a fallback to SimplicialLDLT when CG does not
// converge; kAuto picks CG, the faster of the two on the project's meshes (bench_physics's linear-solver
// table prints both).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "hapticsim/physics/forces.hpp"

namespace hapticsim::physics {

enum class LinearSolver : std::uint8_t { kAuto = 0, kConjugateGradient = 1, kLdlt = 2 };

struct ImplicitStepInfo {
  int cg_iterations = 0;
  bool used_ldlt = false;
  bool ok = false;
};

class ImplicitEuler {
 public:
  explicit ImplicitEuler(LinearSolver solver = LinearSolver::kAuto, double cg_tolerance = 1e-10,
                         int cg_max_iterations = 400);
  ~ImplicitEuler();
  ImplicitEuler(ImplicitEuler&&) noexcept;
  ImplicitEuler& operator=(ImplicitEuler&&) noexcept;
  ImplicitEuler(const ImplicitEuler&) = delete;
  ImplicitEuler& operator=(const ImplicitEuler&) = delete;

  // Computes the step for `free_nodes` without applying it: afterwards new_position()[k],
  // new_velocity()[k] and force()[k] (the net force at the start of the step) belong to
  // free_nodes[k]. Returns false, with the outputs unusable, when the solve failed or was not finite.
  // Cost: assembly O(active springs), CG O(iterations * active springs); allocates the sparse matrix.
  bool solve(const SpringSystem& s, std::span<const std::uint32_t> free_nodes, double dt, DampingModel damping);

  [[nodiscard]] std::span<const Vec3d> new_position() const { return new_x_; }
  [[nodiscard]] std::span<const Vec3d> new_velocity() const { return new_v_; }
  [[nodiscard]] std::span<const Vec3d> force() const { return force_; }
  [[nodiscard]] const ImplicitStepInfo& info() const { return info_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<Vec3d> new_x_, new_v_, force_;
  ImplicitStepInfo info_;
};

}  // namespace hapticsim::physics
