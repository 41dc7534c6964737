// Assembly of the sparse linearisation of the spring forces for a set of free nodes (private to the
// library): the stiffness K = -dF/dx and the damping matrix C = -dF/dv, 3x3 blocks per spring, in
// the local numbering local[node] (-1: not free, treated as fixed).
#pragma once

#include <Eigen/Sparse>
#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics::detail {

struct Block {
  Eigen::Matrix3d k;  // dF_i/dx_t of a spring from node i to terminal t (K contribution is -this)
  Eigen::Matrix3d c;  // damping part, dF_i/dv_t
};

// The 3x3 Jacobian blocks of one spring (elastic part f(L) u and viscous part k_d (u.dv) u).
// `clamp_geometric` drops the negative transverse stiffness of a compressed spring so K stays
// positive semi-definite (needed by CG and by the Newton fallback).
Block spring_block(const Vec3d& xi, const Vec3d& xt, const core::SpringParams<double>& p, ForceLaw law, double power,
                   bool clamp_geometric);

// Appends the triplets of A = a_m M + a_c C + a_k K over the free nodes to `out`, and, when
// kv != nullptr, accumulates (K v) for the free nodes (v of the free nodes only) into *kv.
void assemble(const SpringSystem& s, std::span<const std::uint32_t> free_nodes, std::span<const std::int32_t> local,
              double a_m, double a_c, double a_k, bool clamp_geometric, std::vector<Eigen::Triplet<double>>& out,
              Eigen::VectorXd* kv);

}  // namespace hapticsim::physics::detail
