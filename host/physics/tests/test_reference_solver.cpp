// The Newton reference: converged residual, an analytic equilibrium, agreement with a long dynamic
// relaxation, and the power law.
#include "hapticsim/physics/reference_solver.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "hapticsim/physics/forces.hpp"
#include "hapticsim/physics/poke_metrics.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

TEST(ReferenceSolver, TwoNodeChainMatchesTheAnalyticEquilibrium) {
  const std::vector<Vec3d> pos = {{0, 0, 0}, {1, 0, 0}};
  const double kh = 3.0, ke = 5.0, d = 0.4;
  hp::Material mat;
  mat.home_ks = kh;
  const hp::ExtraSpring e[] = {{0, 1, ke, 0.1, 1.0}};
  const hp::SpringSystem s = hp::build_spring_system(pos, {}, mat, e);
  const std::uint32_t held[] = {0};
  const Vec3d hp0[] = {{-d, 0, 0}};
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, held, hp0);
  ASSERT_TRUE(r.converged);
  const double x1 = (kh + ke * (1 - d)) / (kh + ke);
  EXPECT_NEAR(r.position[1].x, x1, 1e-12);
  EXPECT_NEAR(r.held_force.x, ke * (x1 + d - 1) + kh * d, 1e-10);  // edge pulls towards node 1, home towards 0
}

TEST(ReferenceSolver, GridPokeConvergesToTheRelativeResidual) {
  hp::Material mat;
  mat.rest_ratio = 0.95;  // a surface under tension ([0041])
  hp::SpringSystem s = hp::testing::grid_system(15, 15, mat);
  const std::uint32_t c = hp::testing::centre(15, 15);
  const std::uint32_t held[] = {c};
  const Vec3d target[] = {s.home[c] + Vec3d{0, 0, -3e-3}};
  // Under tension the border nodes are pulled inwards even without the poke; solve from home.
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, held, target);
  ASSERT_TRUE(r.converged) << r.residual << " after " << r.iterations;
  EXPECT_LE(r.residual, 1e-10 * r.initial_residual);
  EXPECT_LT(r.iterations, 30);
  hp::SpringSystem t = s;
  t.position = r.position;
  for (std::uint32_t n = 0; n < t.node_count(); ++n) {
    if (n != c) {
      EXPECT_LE(hapticsim::core::norm(hp::elastic_node_force(t, n)), 1e-9 * r.initial_residual);
    }
  }
  EXPECT_GT(r.held_force.z, 0.0);
}

TEST(ReferenceSolver, AgreesWithLongImplicitRelaxation) {
  hp::SpringSystem s = hp::testing::grid_system(11, 11);
  const std::uint32_t c = hp::testing::centre(11, 11);
  const std::uint32_t held[] = {c};
  const Vec3d target[] = {s.home[c] + Vec3d{0, 0, -1e-3}};
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, held, target);
  ASSERT_TRUE(r.converged);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kImplicitEuler;
  cfg.dt = 1e-3;
  cfg.mode = hp::PropagationMode::kFullMesh;
  cfg.groups[0].min_displacement = 1e-15;
  hp::Propagator prop(s, cfg);
  prop.displace(held, target);
  for (int i = 0; i < 400 && prop.step(); ++i) {
  }
  const hp::DisplacementError e = hp::displacement_error(s.position, r.position, s.home, 1e-3);
  EXPECT_LT(e.max, 1e-9);
  EXPECT_NEAR(prop.held_force().z, r.held_force.z, 1e-6 * std::fabs(r.held_force.z));
}

TEST(ReferenceSolver, PowerLawAndDeepPokeConverge) {
  hp::Material mat;
  mat.law = hp::ForceLaw::kPower;
  mat.power = 2.0;
  mat.edge_ks = 1e5;  // N/m^2
  mat.home_ks = 20.0;
  hp::SpringSystem s = hp::testing::grid_system(9, 9, mat);
  const std::uint32_t c = hp::testing::centre(9, 9);
  const std::uint32_t held[] = {c};
  const Vec3d target[] = {s.home[c] + Vec3d{0, 0, -10e-3}};  // ten edge lengths
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, held, target);
  EXPECT_TRUE(r.converged) << r.residual / r.initial_residual;
  for (const Vec3d& p : r.position) EXPECT_TRUE(hapticsim::core::is_finite(p));
}

TEST(ReferenceSolver, MismatchedInputIsReported) {
  const hp::SpringSystem s = hp::testing::grid_system(3, 3);
  const std::uint32_t held[] = {1, 2};
  const Vec3d target[] = {{0, 0, 0}};
  EXPECT_THROW((void)hp::solve_static_equilibrium(s, held, target), hp::PhysicsError);
}

// A warm start (the previous sample's equilibrium along a trajectory) reaches the same equilibrium,
// to the same tolerance (still relative to the poke load at home), in fewer iterations.
TEST(ReferenceSolver, WarmStartReachesTheSameEquilibriumFaster) {
  hp::SpringSystem s = hp::testing::grid_system(15, 15);
  const std::uint32_t c = hp::testing::centre(15, 15);
  const std::uint32_t held[] = {c};
  const Vec3d first[] = {s.home[c] + Vec3d{0, 0, -3e-3}};
  const Vec3d second[] = {s.home[c] + Vec3d{1e-4, 0, -3.1e-3}};
  const hp::ReferenceResult a = hp::solve_static_equilibrium(s, held, first, 1e-12);
  const hp::ReferenceResult cold = hp::solve_static_equilibrium(s, held, second, 1e-12);
  const hp::ReferenceResult warm = hp::solve_static_equilibrium_from(s, held, second, a.position, 1e-12);
  ASSERT_TRUE(cold.converged);
  ASSERT_TRUE(warm.converged);
  EXPECT_LE(warm.iterations, cold.iterations);
  EXPECT_EQ(warm.initial_residual, cold.initial_residual);  // same scale of the tolerance
  double worst = 0;
  for (std::size_t i = 0; i < s.node_count(); ++i) worst = std::max(worst, hapticsim::core::norm(warm.position[i] - cold.position[i]));
  EXPECT_LT(worst, 1e-10);
  EXPECT_NEAR(warm.held_force.z, cold.held_force.z, 1e-9 * std::fabs(cold.held_force.z));
  std::vector<Vec3d> bad = a.position;
  bad.pop_back();
  EXPECT_THROW((void)hp::solve_static_equilibrium_from(s, held, second, bad), hp::PhysicsError);
  bad = a.position;
  bad[3].y = std::nan("");
  EXPECT_THROW((void)hp::solve_static_equilibrium_from(s, held, second, bad), hp::PhysicsError);
}
