// Load-time stability bound and policies, and the run-time guards.
#include "hapticsim/physics/stability.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "hapticsim/physics/energy.hpp"
#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

namespace {

std::string message_of(const auto& fn) {
  try {
    fn();
  } catch (const hp::PhysicsError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(Stability, UndampedNodeBoundIsTwoSqrtMassOverSpringSum) {
  hp::Material mat;
  mat.edge_kd = 0.0;
  mat.home_kd = 0.0;
  hp::SpringSystem s = hp::testing::grid_system(6, 6, mat);
  s.mass[14] = 1e-7;  // one light node becomes the worst
  const hp::StabilityReport r = hp::analyze_stability(s, hp::Integrator::kSymplecticEuler, 1e-3, 3);
  ASSERT_EQ(r.worst.size(), 3u);
  EXPECT_EQ(r.worst[0].node, 14u);
  const double ksum = mat.home_ks + mat.edge_ks * s.degree(14);
  EXPECT_NEAR(r.worst[0].k_sum, ksum, 1e-12);
  EXPECT_NEAR(r.worst[0].dt_bound, 2.0 * std::sqrt(1e-7 / ksum), 1e-9 * r.worst[0].dt_bound);
  EXPECT_GT(r.unstable_nodes, 0u);
  const std::string d = r.describe();
  EXPECT_NE(d.find("node 14: m = 1e-07 kg"), std::string::npos) << d;
}

TEST(Stability, DampingLowersTheBound) {
  hp::SpringSystem a = hp::testing::grid_system(4, 4);
  hp::Material heavy;
  heavy.edge_kd = 1.0;
  hp::SpringSystem b = hp::testing::grid_system(4, 4, heavy);
  const auto ra = hp::analyze_stability(a, hp::Integrator::kSymplecticEuler, 1e-6);
  const auto rb = hp::analyze_stability(b, hp::Integrator::kSymplecticEuler, 1e-6);
  EXPECT_GT(rb.worst[0].zeta, ra.worst[0].zeta);
  EXPECT_LT(rb.min_bound, ra.min_bound);
  EXPECT_TRUE(std::isinf(hp::analyze_stability(a, hp::Integrator::kImplicitEuler, 1.0).min_bound));
}

TEST(Stability, PoliciesSubstepSwitchOrRefuse) {
  hp::Material stiff;
  stiff.edge_ks = 1e5;
  stiff.edge_kd = 1.0;
  hp::SpringSystem s = hp::testing::grid_system(9, 9, stiff);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-3;

  const hp::StabilityDecision sub = hp::enforce_stability(s, cfg, hp::StabilityPolicy::kSubstep, 1000, "poke.toml");
  EXPECT_TRUE(sub.changed);
  EXPECT_EQ(sub.config.integrator, hp::Integrator::kSymplecticEuler);
  EXPECT_GT(sub.config.substeps, 1);
  EXPECT_TRUE(hp::analyze_stability(s, sub.config.integrator, cfg.dt / sub.config.substeps).stable());
  EXPECT_NE(sub.message.find("policy substep"), std::string::npos);

  const hp::StabilityDecision few = hp::enforce_stability(s, cfg, hp::StabilityPolicy::kSubstep, 2);
  EXPECT_EQ(few.config.integrator, hp::Integrator::kImplicitEuler);
  const hp::StabilityDecision sw = hp::enforce_stability(s, cfg, hp::StabilityPolicy::kSwitchIntegrator);
  EXPECT_EQ(sw.config.integrator, hp::Integrator::kImplicitEuler);

  const std::string refused = message_of([&] { (void)hp::enforce_stability(s, cfg, hp::StabilityPolicy::kRefuse, 64, "poke.toml"); });
  EXPECT_NE(refused.find("poke.toml: unstable"), std::string::npos) << refused;
  EXPECT_NE(refused.find("node "), std::string::npos);
  EXPECT_NE(refused.find("bound = "), std::string::npos);

  // Both fixed configurations actually run without blowing up.
  for (const hp::PropagationConfig& c : {sub.config, sw.config}) {
    hp::SpringSystem t = s;
    hp::Propagator prop(t, c);
    const std::uint32_t x[] = {40};
    const Vec3d p[] = {t.home[40] + Vec3d{0, 0, -1e-3}};
    prop.displace(x, p);
    for (int i = 0; i < 40; ++i) prop.step();
    EXPECT_EQ(prop.stats().non_finite_events, 0);
    EXPECT_EQ(prop.stats().energy_growth_events, 0);
    for (const Vec3d& q : t.position) EXPECT_TRUE(hapticsim::core::is_finite(q));
  }
  EXPECT_EQ(hp::parse_stability_policy("refuse", "x"), hp::StabilityPolicy::kRefuse);
  EXPECT_NE(message_of([] { (void)hp::parse_stability_policy("explode", "scene.toml: physics.stability"); })
                .find("scene.toml: physics.stability = \"explode\": expected one of substep, switch_integrator, refuse"),
            std::string::npos);
}

TEST(Stability, RunTimeGuardCatchesAnUnstableStepAndNeverReturnsNaN) {
  // Far above the explicit bound, undamped: symplectic Euler diverges; the guard rolls back and
  // switches to implicit Euler, so the state stays finite and the energy bounded.
  hp::Material mat;
  mat.edge_ks = 1e6;
  mat.edge_kd = 0.0;
  mat.home_kd = 0.0;
  mat.node_mass = 1e-6;
  hp::SpringSystem s = hp::testing::grid_system(7, 7, mat);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-3;
  cfg.energy_check_interval = 1;
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {24};
  const Vec3d p[] = {s.home[24] + Vec3d{0, 0, -1e-3}};
  prop.displace(x, p);
  const double e0 = hp::potential_energy(s);
  for (int i = 0; i < 100; ++i) prop.step();
  EXPECT_TRUE(prop.stats().switched_to_implicit);
  EXPECT_GT(prop.stats().energy_growth_events + prop.stats().non_finite_events, 0);
  EXPECT_FALSE(prop.stats().last_event.empty());
  for (const Vec3d& q : s.position) EXPECT_TRUE(hapticsim::core::is_finite(q));
  EXPECT_LE(hp::potential_energy(s) + hp::kinetic_energy(s), e0 * 1.05);
  EXPECT_TRUE(hapticsim::core::is_finite(prop.held_force()));
}

TEST(Stability, NonFiniteStepIsRolledBack) {
  // So stiff and light that one explicit step overflows to Inf: the step must be undone.
  hp::Material mat;
  mat.edge_ks = 1e300;
  mat.node_mass = 1e-300;
  mat.home_kd = 0.0;
  mat.edge_kd = 0.0;
  hp::SpringSystem s = hp::testing::grid_system(5, 5, mat);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kPatentEq3;
  cfg.dt = 1.0;
  cfg.guard = hp::GuardAction::kRecordOnly;
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {12};
  const Vec3d p[] = {s.home[12] + Vec3d{0, 0, -1.0}};
  prop.displace(x, p);
  for (int i = 0; i < 10; ++i) prop.step();
  EXPECT_GT(prop.stats().non_finite_events, 0);
  for (const Vec3d& q : s.position) EXPECT_TRUE(hapticsim::core::is_finite(q));
  for (const Vec3d& v : s.velocity) EXPECT_TRUE(hapticsim::core::is_finite(v));
}
