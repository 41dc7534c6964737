#include "hapticsim/physics/implicit_euler.hpp"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <algorithm>

#include "sparse_stiffness.hpp"

namespace hapticsim::physics {

struct ImplicitEuler::Impl {
  LinearSolver solver;
  double tolerance;
  int max_iterations;
  std::vector<std::int32_t> local;  // node -> local index, -1 outside; reset after each solve
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::SparseMatrix<double> a;
  Eigen::VectorXd rhs, kv, dv;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

ImplicitEuler::ImplicitEuler(LinearSolver solver, double cg_tolerance, int cg_max_iterations)
    : impl_(std::make_unique<Impl>()) {
  impl_->solver = solver;
  impl_->tolerance = cg_tolerance;
  impl_->max_iterations = cg_max_iterations;
}
ImplicitEuler::~ImplicitEuler() = default;
ImplicitEuler::ImplicitEuler(ImplicitEuler&&) noexcept = default;
ImplicitEuler& ImplicitEuler::operator=(ImplicitEuler&&) noexcept = default;

bool ImplicitEuler::solve(const SpringSystem& s, std::span<const std::uint32_t> free_nodes, double dt,
                          DampingModel damping) {
  Impl& m = *impl_;
  info_ = {};
  const std::size_t nf = free_nodes.size();
  new_x_.resize(nf);
  new_v_.resize(nf);
  force_.resize(nf);
  if (nf == 0) {
    info_.ok = true;
    return true;
  }
  if (m.local.size() != s.node_count()) m.local.assign(s.node_count(), -1);
  for (std::size_t k = 0; k < nf; ++k) m.local[free_nodes[k]] = static_cast<std::int32_t>(k);

  const auto dim = static_cast<Eigen::Index>(3 * nf);
  m.triplets.clear();
  m.kv.setZero(dim);
  // A = M + dt C + dt^2 K.
  detail::assemble(s, free_nodes, m.local, 1.0, dt, dt * dt, true, m.triplets, &m.kv);
  m.a.resize(dim, dim);
  m.a.setFromTriplets(m.triplets.begin(), m.triplets.end());
  m.rhs.resize(dim);
  for (std::size_t k = 0; k < nf; ++k) {
    force_[k] = node_force(s, free_nodes[k], dt, damping);
    const auto r = static_cast<Eigen::Index>(3 * k);
    m.rhs[r] = dt * (force_[k].x - dt * m.kv[r]);
    m.rhs[r + 1] = dt * (force_[k].y - dt * m.kv[r + 1]);
    m.rhs[r + 2] = dt * (force_[k].z - dt * m.kv[r + 2]);
  }
  for (std::size_t k = 0; k < nf; ++k) m.local[free_nodes[k]] = -1;

  bool solved = false;
  if (m.solver != LinearSolver::kLdlt) {
    m.cg.setTolerance(m.tolerance);
    m.cg.setMaxIterations(m.max_iterations);
    m.cg.compute(m.a);
    m.dv = m.cg.solve(m.rhs);
    info_.cg_iterations = static_cast<int>(m.cg.iterations());
    solved = m.cg.info() == Eigen::Success && m.dv.allFinite();
  }
  if (!solved && m.solver != LinearSolver::kConjugateGradient) {
    m.ldlt.compute(m.a);
    if (m.ldlt.info() == Eigen::Success) {
      m.dv = m.ldlt.solve(m.rhs);
      info_.used_ldlt = true;
      solved = m.ldlt.info() == Eigen::Success && m.dv.allFinite();
    }
  }
  if (!solved) return false;
  for (std::size_t k = 0; k < nf; ++k) {
    const std::uint32_t n = free_nodes[k];
    const auto r = static_cast<Eigen::Index>(3 * k);
    new_v_[k] = s.velocity[n] + Vec3d{m.dv[r], m.dv[r + 1], m.dv[r + 2]};
    new_x_[k] = s.position[n] + new_v_[k] * dt;
    if (!core::is_finite(new_v_[k]) || !core::is_finite(new_x_[k])) return false;
  }
  info_.ok = true;
  return true;
}

}  // namespace hapticsim::physics
