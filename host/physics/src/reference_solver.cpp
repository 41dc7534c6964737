#include "hapticsim/physics/reference_solver.hpp"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/forces.hpp"
#include "sparse_stiffness.hpp"

namespace hapticsim::physics {
namespace {

double max_free_force(const SpringSystem& s, std::span<const std::uint32_t> free_nodes) {
  double r = 0.0;
  for (const std::uint32_t n : free_nodes) r = std::max(r, core::norm(elastic_node_force(s, n)));
  return r;
}

}  // namespace

ReferenceResult solve_static_equilibrium(const SpringSystem& sys, std::span<const std::uint32_t> held,
                                         std::span<const Vec3d> held_positions, double rel_tolerance,
                                         int max_iterations) {
  return solve_static_equilibrium_from(sys, held, held_positions, {}, rel_tolerance, max_iterations);
}

ReferenceResult solve_static_equilibrium_from(const SpringSystem& sys, std::span<const std::uint32_t> held,
                                              std::span<const Vec3d> held_positions, std::span<const Vec3d> start,
                                              double rel_tolerance, int max_iterations) {
  if (!start.empty() && start.size() != sys.node_count()) {
    throw PhysicsError("reference solver: start has " + std::to_string(start.size()) + " positions: expected " +
                       std::to_string(sys.node_count()) + " (one per node) or none");
  }
  if (held.size() != held_positions.size()) {
    throw PhysicsError("reference solver: " + std::to_string(held.size()) + " held nodes but " +
                       std::to_string(held_positions.size()) + " positions: expected one position per node");
  }
  const std::size_t n = sys.node_count();
  SpringSystem s = sys;  // a scratch copy: the solver moves nodes
  s.position = s.home;   // always from home, so the start (and the residual scale) is the poke load
  std::vector<std::uint8_t> is_held(n, 0);
  for (std::size_t k = 0; k < held.size(); ++k) {
    if (held[k] >= n) {
      throw PhysicsError("reference solver: held[" + std::to_string(k) + "] = " + std::to_string(held[k]) +
                         ": expected a node index < " + std::to_string(n));
    }
    is_held[held[k]] = 1;
    s.position[held[k]] = held_positions[k];
  }
  std::fill(s.velocity.begin(), s.velocity.end(), Vec3d{});
  std::vector<std::uint32_t> free_nodes;
  std::vector<std::int32_t> local(n, -1);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (is_held[i] == 0) {
      local[i] = static_cast<std::int32_t>(free_nodes.size());
      free_nodes.push_back(i);
    }
  }
  ReferenceResult out;
  const auto dim = static_cast<Eigen::Index>(3 * free_nodes.size());
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::SparseMatrix<double> hess(dim, dim);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
  Eigen::VectorXd g(dim), dx(dim);
  std::vector<Vec3d> saved(free_nodes.size());

  out.initial_residual = max_free_force(s, free_nodes);
  out.residual = out.initial_residual;
  const double target = rel_tolerance * std::max(out.initial_residual, 1e-300);
  if (!start.empty()) {  // warm start; the tolerance keeps the scale of the poke load measured above
    for (std::size_t i = 0; i < n; ++i) {
      if (!core::is_finite(start[i])) {
        throw PhysicsError("reference solver: start[" + std::to_string(i) + "] is not finite: expected finite coordinates");
      }
      if (is_held[i] == 0) s.position[i] = start[i];
    }
    out.residual = max_free_force(s, free_nodes);
  }
  for (int it = 0; it < max_iterations && out.residual > target && dim > 0; ++it) {
    out.iterations = it + 1;
    for (std::size_t k = 0; k < free_nodes.size(); ++k) {
      const Vec3d f = elastic_node_force(s, free_nodes[k]);
      g.segment<3>(static_cast<Eigen::Index>(3 * k)) = Eigen::Vector3d(f.x, f.y, f.z);
    }
    // Full Hessian first (quadratic convergence near a tensioned equilibrium); if it is not positive
    // definite (compressed springs), the clamped one; if that is singular (the power law has no
    // curvature at zero extension), the clamped one plus a growing multiple of the identity.
    bool solved = false;
    for (int attempt = 0; attempt < 8 && !solved; ++attempt) {
      triplets.clear();
      detail::assemble(s, free_nodes, local, 0.0, 0.0, 1.0, attempt > 0, triplets, nullptr);
      if (attempt >= 2) {
        double diag_max = 0.0;
        for (const auto& t : triplets) {
          if (t.row() == t.col()) diag_max = std::max(diag_max, std::fabs(t.value()));
        }
        const double mu = std::max(diag_max, 1e-300) * std::pow(10.0, -12.0 + 2.0 * (attempt - 2));
        for (Eigen::Index r = 0; r < dim; ++r) triplets.emplace_back(r, r, mu);
      }
      hess.setFromTriplets(triplets.begin(), triplets.end());
      // Jacobi-preconditioned CG first: with home springs the Hessian is well conditioned and CG is
      // much cheaper than a factorisation on 100k-node meshes. It must solve to far below the
      // Newton tolerance, else the exact factorisation decides (and detects indefiniteness).
      if (attempt == 0) {
        cg.setTolerance(1e-14);
        cg.setMaxIterations(2000);
        cg.compute(hess);
        dx = cg.solve(g);
        if (cg.info() == Eigen::Success && dx.allFinite() && g.dot(dx) > 0.0) {
          solved = true;
          break;
        }
      }
      ldlt.compute(hess);  // the pattern differs between the attempts
      if (ldlt.info() != Eigen::Success || (ldlt.vectorD().array() <= 0.0).any()) continue;
      dx = ldlt.solve(g);
      solved = ldlt.info() == Eigen::Success && dx.allFinite();
    }
    if (!solved) break;
    // Backtracking on the energy (Armijo); g is the negative gradient, so the slope is -g.dx.
    const double e0 = potential_energy(s);
    const double slope = -g.dot(dx);
    for (std::size_t k = 0; k < free_nodes.size(); ++k) saved[k] = s.position[free_nodes[k]];
    double alpha = 1.0;
    for (int ls = 0; ls < 40; ++ls) {
      for (std::size_t k = 0; k < free_nodes.size(); ++k) {
        const auto r = static_cast<Eigen::Index>(3 * k);
        s.position[free_nodes[k]] = saved[k] + Vec3d{dx[r], dx[r + 1], dx[r + 2]} * alpha;
      }
      const double e1 = potential_energy(s);
      if (e1 <= e0 + 1e-4 * alpha * slope || std::fabs(e1 - e0) <= 1e-14 * std::fabs(e0)) break;
      alpha *= 0.5;
    }
    out.residual = max_free_force(s, free_nodes);
  }
  out.converged = out.residual <= target;
  for (const std::uint32_t h : held) out.held_force += elastic_node_force(s, h);
  out.position = std::move(s.position);
  return out;
}

}  // namespace hapticsim::physics
