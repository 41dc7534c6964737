// Small versions of the extreme cases of the report: stiffness and mass extremes, deep pokes, a node
// dragged through its neighbours, inverted triangles, nearly coincident nodes, long runs. In every
// case: no NaN or Inf, and bounded energy without input.
#include <gtest/gtest.h>

#include <cmath>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "hapticsim/physics/stability.hpp"
#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

namespace {

bool all_finite(const hp::SpringSystem& s) {
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    if (!hapticsim::core::is_finite(s.position[i]) || !hapticsim::core::is_finite(s.velocity[i])) return false;
  }
  return true;
}

double energy(const hp::SpringSystem& s) { return hp::potential_energy(s) + hp::kinetic_energy(s); }

}  // namespace

struct StiffMass {
  double ks;
  double m;
};

class StiffnessMassExtremes : public ::testing::TestWithParam<StiffMass> {};

TEST_P(StiffnessMassExtremes, LoadPolicyKeepsThePokeFiniteAndBounded) {
  hp::Material mat;
  mat.edge_ks = GetParam().ks;
  mat.home_ks = GetParam().ks * 0.2;
  mat.node_mass = GetParam().m;
  // Critically damped per node (claim 9 asks for an overdamped response).
  const double ksum = mat.home_ks + 6 * mat.edge_ks;
  mat.edge_kd = 2.0 * std::sqrt(ksum * mat.node_mass) / 7.0;
  mat.home_kd = mat.edge_kd;
  hp::SpringSystem s = hp::testing::grid_system(9, 9, mat);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-3;
  cfg.groups[0].min_displacement = 1e-12;
  const hp::StabilityDecision d = hp::enforce_stability(s, cfg, hp::StabilityPolicy::kSubstep, 64);
  hp::Propagator prop(s, d.config);
  const std::uint32_t x[] = {40};
  const Vec3d p[] = {s.home[40] + Vec3d{0, 0, -1e-3}};
  prop.displace(x, p);
  const double e0 = energy(s);
  double emax = e0;
  for (int i = 0; i < 400 && prop.step(); ++i) emax = std::max(emax, energy(s));
  EXPECT_TRUE(all_finite(s)) << d.message;
  EXPECT_TRUE(hapticsim::core::is_finite(prop.held_force()));
  EXPECT_LE(emax, e0 * 1.05) << d.message;
  EXPECT_EQ(prop.stats().non_finite_events, 0) << prop.stats().last_event;
}

INSTANTIATE_TEST_SUITE_P(Corners, StiffnessMassExtremes,
                         ::testing::Values(StiffMass{1e-2, 1e-6}, StiffMass{1e-2, 1.0}, StiffMass{1e7, 1e-6},
                                           StiffMass{1e7, 1.0}, StiffMass{1e3, 1e-3}));

TEST(Extremes, PokeTenEdgesDeep) {
  hp::SpringSystem s = hp::testing::grid_system(13, 13);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kImplicitEuler;
  cfg.dt = 1e-3;
  cfg.groups[0].min_displacement = 1e-10;
  hp::Propagator prop(s, cfg);
  const std::uint32_t c = hp::testing::centre(13, 13);
  const std::uint32_t x[] = {c};
  const Vec3d p[] = {s.home[c] + Vec3d{0, 0, -10e-3}};
  prop.displace(x, p);
  for (int i = 0; i < 300 && prop.step(); ++i) {
  }
  EXPECT_TRUE(all_finite(s));
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, x, p);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(prop.held_force().z, r.held_force.z, 1e-3 * std::fabs(r.held_force.z));
}

TEST(Extremes, NodeDraggedThroughItsNeighbours) {
  hp::SpringSystem s = hp::testing::grid_system(15, 15);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-4;
  hp::Propagator prop(s, cfg);
  const std::uint32_t c = hp::testing::centre(15, 15);
  const std::uint32_t x[] = {c};
  // In the surface plane, through the neighbour at +x and the one after (springs pass zero length).
  for (int i = 0; i <= 300; ++i) {
    const Vec3d p[] = {s.home[c] + Vec3d{3e-3 * i / 300.0, 0, 0}};
    prop.displace(x, p);
    prop.step();
    ASSERT_TRUE(all_finite(s)) << "step " << i;
  }
  prop.release();
  const double e0 = energy(s);
  for (int i = 0; i < 3000 && prop.step(); ++i) ASSERT_LE(energy(s), e0 * 1.05);
  EXPECT_TRUE(all_finite(s));
}

TEST(Extremes, InvertedTrianglesAndNearlyCoincidentNodes) {
  hp::TriangleMesh m = hp::make_grid(7, 7, 1e-3);
  std::swap(m.triangles[10][1], m.triangles[10][2]);  // an inverted (flipped) triangle
  m.positions[24] = m.positions[25] + Vec3d{1e-13, 0, 0};  // nearly coincident with its neighbour
  hp::SpringSystem s = hp::build_spring_system(m.positions, m.triangles, {});
  // Start from a state with a node pushed through the opposite edge of its triangles.
  s.position[17] = s.home[17] + Vec3d{0, 2e-3, 0};
  s.prev_position[17] = s.position[17];
  for (const hp::Integrator integ : hp::kAllIntegrators) {
    hp::SpringSystem t = s;
    hp::PropagationConfig cfg;
    cfg.integrator = integ;
    cfg.dt = 1e-4;
    cfg.mode = hp::PropagationMode::kFullMesh;
    hp::Propagator prop(t, cfg);
    const std::uint32_t a[] = {17, 24};
    prop.activate(a);
    const double e0 = energy(t);
    for (int i = 0; i < (integ == hp::Integrator::kImplicitEuler ? 200 : 2000); ++i) {
      prop.step();
      ASSERT_LE(energy(t), e0 * 1.05) << hp::to_string(integ) << " step " << i;
    }
    EXPECT_TRUE(all_finite(t)) << hp::to_string(integ);
  }
}

TEST(Extremes, LongRunWithoutInputStaysAtRest) {
  // 1e5 steps (the report runs 1e6) of a released poke on a small mesh.
  hp::SpringSystem s = hp::testing::grid_system(6, 6);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-4;
  cfg.mode = hp::PropagationMode::kFullMesh;
  cfg.energy_check_interval = 64;
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {14};
  const Vec3d p[] = {s.home[14] + Vec3d{0, 0, 1e-3}};
  prop.displace(x, p);
  prop.release();
  const double e0 = energy(s);
  double emax = 0;
  for (int i = 0; i < 100000; ++i) {
    prop.step();
    if (i % 1000 == 0) emax = std::max(emax, energy(s));
  }
  EXPECT_TRUE(all_finite(s));
  EXPECT_LE(emax, e0 * 1.05);
  // Equation (1) damps along the spring only: a node circling its home keeps L constant, so that mode
  // decays only through the edge dampers. Bounded and decaying is the requirement.
  EXPECT_LT(energy(s), 1e-3 * e0);
  EXPECT_EQ(prop.stats().energy_growth_events + prop.stats().non_finite_events, 0) << prop.stats().last_event;
}
