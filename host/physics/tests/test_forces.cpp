// Force laws: equations (1)-(2) of [0055], home springs, mesh-connecting springs, the [0130] power
// law, and the tetrahedron of Fig. 5 against a hand computation.
#include "hapticsim/physics/forces.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

TEST(Forces, TetrahedronFig5FirstBlock320ForcesMatchHandComputation) {
  // Fig. 5: V0 displaced to V0'. Block 320 treats every node as static ([0052]), so the damping
  // term of equation (1) is zero and each spring gives k_s (L - L_R) along the unit vector.
  const double a = 1.0, ks = 7.0, kh = 3.0;
  const hp::TriangleMesh tet = hp::make_tetrahedron(a);
  hp::Material mat;
  mat.edge_ks = ks;
  mat.edge_kd = 0.5;
  mat.home_ks = kh;
  mat.home_kd = 0.25;
  hp::SpringSystem s = hp::build_spring_system(tet.positions, tet.triangles, mat);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kPatentEq3;
  cfg.dt = 1e-3;
  hp::Propagator prop(s, cfg);
  const Vec3d v0p{0.1, -0.05, tet.positions[0].z + 0.3};
  const std::uint32_t x[] = {0};
  const Vec3d p[] = {v0p};
  prop.displace(x, p);

  // Hand computation, written out without the library: F = k_s (L - L_R) (Vt - Vi) / |Vt - Vi|.
  auto hand = [&](const Vec3d& vi, const Vec3d& vt, double k, double rest) {
    const double dx = vt.x - vi.x, dy = vt.y - vi.y, dz = vt.z - vi.z;
    const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double f = k * (len - rest);
    return Vec3d{f * dx / len, f * dy / len, f * dz / len};
  };
  Vec3d f0 = hand(v0p, tet.positions[0], kh, 0.0);  // home spring of V0', L_R = 0
  for (int j = 1; j <= 3; ++j) f0 += hand(v0p, tet.positions[static_cast<std::size_t>(j)], ks, a);
  const Vec3d got0 = hp::node_force(s, 0, cfg.dt, hp::DampingModel::kLengthHistory);
  EXPECT_NEAR(got0.x, f0.x, 1e-12);
  EXPECT_NEAR(got0.y, f0.y, 1e-12);
  EXPECT_NEAR(got0.z, f0.z, 1e-12);
  for (std::uint32_t j = 1; j <= 3; ++j) {
    // V1..V3 are at home (zero home force) and their base edges are at rest length.
    const Vec3d fj = hand(tet.positions[j], v0p, ks, a);
    const Vec3d got = hp::node_force(s, j, cfg.dt, hp::DampingModel::kLengthHistory);
    EXPECT_NEAR(got.x, fj.x, 1e-12) << "V" << j;
    EXPECT_NEAR(got.y, fj.y, 1e-12) << "V" << j;
    EXPECT_NEAR(got.z, fj.z, 1e-12) << "V" << j;
  }
  // The held force the tool feels is the V0' net force.
  EXPECT_NEAR(prop.held_force().z, f0.z, 1e-12);
}

TEST(Forces, GatherAndSpringSweepAgreeOnEveryNode) {
  hp::Material mat;
  mat.rest_ratio = 0.8;
  hp::SpringSystem s = hp::testing::grid_system(9, 8, mat);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3e-4, 3e-4);
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    s.prev_position[i] = s.position[i];
    s.position[i] += Vec3d{u(rng), u(rng), u(rng)};
    s.velocity[i] = Vec3d{u(rng), u(rng), u(rng)} * 100.0;
  }
  std::vector<Vec3d> all(s.node_count());
  for (const hp::DampingModel dm : {hp::DampingModel::kLengthHistory, hp::DampingModel::kVelocity}) {
    hp::all_forces(s, 1e-3, dm, all);
    for (std::uint32_t i = 0; i < s.node_count(); ++i) {
      const Vec3d g = hp::node_force(s, i, 1e-3, dm);
      EXPECT_NEAR(g.x, all[i].x, 1e-12);
      EXPECT_NEAR(g.y, all[i].y, 1e-12);
      EXPECT_NEAR(g.z, all[i].z, 1e-12);
    }
  }
}

TEST(Forces, SpringForceOnMatchesTheCoreLaw) {
  const hapticsim::core::SpringParams<double> p{40.0, 0.3, 0.5};
  const Vec3d xi{0.1, 0.2, 0.3}, xt{0.9, -0.4, 1.0}, pi{0.1, 0.25, 0.3}, pt{0.85, -0.4, 0.95};
  double len = 0.0;
  const Vec3d core_f =
      hapticsim::core::spring_force(xi, xt, p, hapticsim::core::norm(pt - pi), 1e-3, &len, hp::ForceLaw::kHooke, 2.0);
  const Vec3d mine = hp::detail::spring_force_on(xi, xt, {}, pt - pi, p, 1e-3, hp::DampingModel::kLengthHistory,
                                                 hp::ForceLaw::kHooke, 2.0);
  EXPECT_NEAR(mine.x, core_f.x, 1e-12);
  EXPECT_NEAR(mine.y, core_f.y, 1e-12);
  EXPECT_NEAR(mine.z, core_f.z, 1e-12);
}

TEST(Forces, ZeroLengthSpringsGiveZeroNeverNaN) {
  // Two coincident nodes joined by a connecting spring, both exactly at home.
  const std::vector<Vec3d> pos = {{0, 0, 0}, {0, 0, 0}};
  const hp::ExtraSpring e[] = {{0, 1, 1e7, 10.0, 0.0}};
  hp::SpringSystem s = hp::build_spring_system(pos, {}, {}, e);
  for (const hp::DampingModel dm : {hp::DampingModel::kLengthHistory, hp::DampingModel::kVelocity}) {
    const Vec3d f = hp::node_force(s, 0, 1e-4, dm);
    EXPECT_TRUE(hapticsim::core::is_finite(f));
    EXPECT_EQ(f, Vec3d{});
  }
  s.position[1].x = std::numeric_limits<double>::denorm_min();
  EXPECT_TRUE(hapticsim::core::is_finite(hp::node_force(s, 0, 1e-4, hp::DampingModel::kVelocity)));
  EXPECT_TRUE(hapticsim::core::is_finite(hp::node_force(s, 1, 1e-4, hp::DampingModel::kLengthHistory)));
}

TEST(Forces, PowerLawIsSelectableAndItsEnergyIsItsIntegral) {
  hp::Material mat;
  mat.law = hp::ForceLaw::kPower;
  mat.power = 2.0;
  mat.edge_ks = 5.0;
  mat.home_ks = 0.0;
  const std::vector<Vec3d> pos = {{0, 0, 0}, {1, 0, 0}};
  const hp::ExtraSpring e[] = {{0, 1, 5.0, 0.0, 1.0}};
  hp::SpringSystem s = hp::build_spring_system(pos, {}, mat, e);
  s.position[1].x = 1.4;  // extension 0.4
  const Vec3d f = hp::elastic_node_force(s, 0);
  EXPECT_NEAR(f.x, 5.0 * 0.4 * 0.4, 1e-12);  // k e |e|, towards the other node
  // dE/dx of the potential equals minus the force on node 1 (central difference).
  const double h = 1e-6;
  s.position[1].x = 1.4 + h;
  const double ep = hp::potential_energy(s);
  s.position[1].x = 1.4 - h;
  const double em = hp::potential_energy(s);
  EXPECT_NEAR((ep - em) / (2 * h), 5.0 * 0.4 * 0.4, 1e-6);
}

TEST(Forces, DampingOpposesRelativeMotionInBothModels) {
  const std::vector<Vec3d> pos = {{0, 0, 0}, {1, 0, 0}};
  const hp::ExtraSpring e[] = {{0, 1, 0.0, 2.0, 1.0}};
  hp::Material mat;
  mat.home_ks = 0.0;
  mat.home_kd = 0.0;
  hp::SpringSystem s = hp::build_spring_system(pos, {}, mat, e);
  s.velocity[1] = {0.5, 0, 0};        // node 1 moving away
  s.prev_position[1] = {1.0 - 0.5 * 1e-3, 0, 0};
  const Vec3d fv = hp::node_force(s, 1, 1e-3, hp::DampingModel::kVelocity);
  const Vec3d fh = hp::node_force(s, 1, 1e-3, hp::DampingModel::kLengthHistory);
  EXPECT_NEAR(fv.x, -1.0, 1e-12);  // -k_d * dL/dt
  EXPECT_NEAR(fh.x, -1.0, 1e-9);
}
