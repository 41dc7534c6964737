// The one explicit step bound against the step at which the engine actually diverges, the load-time
// policy, and the run-time energy guard on both sides of the bound.
#include "hapticsim/physics/stability.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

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

double total_energy(const hp::SpringSystem& s) { return hp::potential_energy(s) + hp::kinetic_energy(s); }

bool all_finite(const hp::SpringSystem& s) {
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    if (!hapticsim::core::is_finite(s.position[i]) || !hapticsim::core::is_finite(s.velocity[i])) return false;
  }
  return true;
}

// Every node moved by a Gaussian of `amp` m from home, at rest: every mode is excited (a relative
// amplitude small enough that the springs act linearly).
void perturb(hp::SpringSystem& s, double amp, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, amp);
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    s.position[i] = s.home[i] + Vec3d{g(rng), g(rng), g(rng)};
    s.prev_position[i] = s.position[i];
    s.velocity[i] = Vec3d{};
  }
}

// Whole-mesh free motion with every node moving every step (no thresholds).
hp::PropagationConfig free_motion(hp::Integrator integ, double h) {
  hp::PropagationConfig cfg;
  cfg.integrator = integ;
  cfg.dt = h;
  cfg.mode = hp::PropagationMode::kFullMesh;
  cfg.groups[0].min_displacement = -1.0;
  cfg.groups[0].min_force = -1.0;
  return cfg;
}

std::vector<std::uint32_t> all_nodes(const hp::SpringSystem& s) {
  std::vector<std::uint32_t> n(s.node_count());
  for (std::uint32_t i = 0; i < n.size(); ++i) n[i] = i;
  return n;
}

struct PokeRun {
  double e0 = 0.0;    // energy right after the press
  double emax = 0.0;  // the largest energy after any step (NaN once it is not finite)
  hp::PropagationStats stats;
};

// Holds node c `depth` m below home and runs `steps` host steps.
PokeRun poke(hp::SpringSystem& s, const hp::PropagationConfig& cfg, std::uint32_t c, double depth, int steps) {
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {c};
  const Vec3d p[] = {s.home[c] + Vec3d{0, 0, -depth}};
  prop.displace(x, p);
  PokeRun r;
  r.e0 = total_energy(s);
  r.emax = r.e0;
  for (int i = 0; i < steps; ++i) {
    prop.step();
    const double e = total_energy(s);
    r.emax = std::isfinite(e) ? std::max(r.emax, e) : e;
  }
  r.stats = prop.stats();
  EXPECT_TRUE(hapticsim::core::is_finite(prop.held_force()) || cfg.energy_check_interval == 0);
  return r;
}

// The measured divergence threshold as a multiple of the bound (the library's bisection).
double measured_threshold(const hp::SpringSystem& s, hp::Integrator integ, double dt_max) {
  return hp::measured_divergence_step(s, integ, 0.5 * dt_max, 2.0 * dt_max) / dt_max;
}

}  // namespace

struct MeshCase {
  const char* name;
  std::function<hp::SpringSystem()> build;
  hp::Integrator integrator;
  double tight;  // the measured threshold is at most this multiple of the bound
};

hp::Material material(double m, double ks, double home_ks, double beta) {
  hp::Material mat;
  mat.node_mass = m;
  mat.edge_ks = ks;
  mat.home_ks = home_ks;
  mat.edge_kd = beta * ks;  // stiffness-proportional damping: the modes decouple
  mat.home_kd = beta * home_ks;
  return mat;
}

// Edge and home dampers as a scene gives them (not proportional to the stiffness: the modes couple).
hp::Material scene_material(double m, double ks, double kd, double home_ks, double home_kd) {
  hp::Material mat;
  mat.node_mass = m;
  mat.edge_ks = ks;
  mat.edge_kd = kd;
  mat.home_ks = home_ks;
  mat.home_kd = home_kd;
  return mat;
}

// The default scene's disc (radius 5 cm) at `rings` rings with a scene material.
hp::SpringSystem scene_disc(int rings, const hp::Material& mat) {
  const hp::TriangleMesh m = hp::make_disc(0.05, 0.05 / rings);
  return hp::build_spring_system(m.positions, m.triangles, mat);
}

namespace {

std::vector<MeshCase> mesh_cases() {
  return {
      // The organ cases of the scenes: the default disc's material with nodes of 2e-4 kg (the light-node
      // scene), with 5000 N/m edge springs, and on a finer mesh (node mass scaled with the area). Their
      // dampers are not proportional to the springs and overdamp the top mode, where the bound is only
      // sufficient (stability.hpp): it is allowed a little more room.
      {"light_node_2e_4kg", [] { return scene_disc(12, scene_material(2e-4, 50.0, 0.1, 10.0, 0.05)); },
       hp::Integrator::kSymplecticEuler, 1.09},
      {"stiff_5000N_per_m", [] { return scene_disc(12, scene_material(1e-3, 5000.0, 0.1, 10.0, 0.05)); },
       hp::Integrator::kSymplecticEuler, 1.06},
      {"fine_mesh_18_rings", [] { return scene_disc(18, scene_material(1e-3 * (12.0 / 18.0) * (12.0 / 18.0), 50.0, 0.1, 10.0, 0.05)); },
       hp::Integrator::kSymplecticEuler, 1.09},
      {"stiff_undamped", [] { return hp::testing::grid_system(10, 10, material(1e-4, 1e5, 1e3, 0.0)); },
       hp::Integrator::kSymplecticEuler, 1.06},
      // Light nodes, top-mode damping ratio about 0.3.
      {"light_nodes_damped", [] { return hp::testing::grid_system(9, 9, material(2e-6, 100.0, 20.0, 3e-5)); },
       hp::Integrator::kSymplecticEuler, 1.06},
      // Damping ratio about 1 at the top mode: the bound is a third of 2/w.
      {"heavily_damped", [] { return hp::testing::grid_system(8, 8, material(1e-4, 100.0, 20.0, 1e-3)); },
       hp::Integrator::kSymplecticEuler, 1.06},
      // One node 100 times lighter than the rest: its local mode is the top one.
      {"disc_one_light_node", [] {
         const hp::TriangleMesh m = hp::make_disc(0.006, 1e-3);
         hp::SpringSystem s = hp::build_spring_system(m.positions, m.triangles, material(1e-4, 100.0, 20.0, 0.0));
         s.mass[s.node_count() / 2] = 1e-6;
         return s;
       }, hp::Integrator::kSymplecticEuler, 1.06},
      {"verlet_undamped", [] { return hp::testing::grid_system(9, 9, material(1e-4, 1e3, 20.0, 0.0)); },
       hp::Integrator::kVelocityVerlet, 1.06},
  };
}

}  // namespace

class BoundAgainstDivergence : public ::testing::TestWithParam<MeshCase> {};

// The bound is safe (the engine does not diverge below it) and tight (it diverges a few percent above).
TEST_P(BoundAgainstDivergence, BoundIsBelowTheMeasuredThresholdAndWithinAFewPercent) {
  const MeshCase& mc = GetParam();
  const hp::SpringSystem s = mc.build();
  const hp::StepBound b = hp::explicit_step_bound(s, mc.integrator);
  EXPECT_LE(b.omega_estimate, b.omega);
  EXPECT_LE(b.omega, b.omega_gershgorin * (1 + 1e-12));
  const double f = measured_threshold(s, mc.integrator, b.dt_max);
  std::printf("[bound] %-20s dt_max %.4g s, w %.4g rad/s (estimate %.4g, Gershgorin %.4g), z %.3g; diverges from %.4f x dt_max\n",
              mc.name, b.dt_max, b.omega, b.omega_estimate, b.omega_gershgorin, b.zeta, f);
  EXPECT_GE(f, 1.0) << b.describe();
  EXPECT_LE(f, mc.tight) << b.describe();
}

// Just inside: a poke at 0.99 of the bound runs 20,000 steps with the guard on, no guard event, the
// energy inside the stable envelope. Just outside (1 % above the measured threshold): the policy
// refuses or substeps it, and run as given the guard catches it before the energy is 1 % above the
// start, and rolls back.
TEST_P(BoundAgainstDivergence, JustInsideStaysStableJustOutsideIsCaughtBeforeOnePercent) {
  const MeshCase& mc = GetParam();
  const hp::SpringSystem s0 = mc.build();
  const hp::StepBound b = hp::explicit_step_bound(s0, mc.integrator);
  {
    hp::SpringSystem s = s0;
    const hp::PropagationConfig cfg = free_motion(mc.integrator, 0.99 * b.dt_max);
    const PokeRun r = poke(s, cfg, static_cast<std::uint32_t>(s.node_count() / 2), 1e-4, 20000);
    const double envelope = (1 + cfg.energy_tolerance) / hp::energy_ratio_floor(mc.integrator, b.omega, b.damping_rate, cfg.dt);
    EXPECT_EQ(r.stats.energy_growth_events + r.stats.non_finite_events, 0) << r.stats.last_event;
    EXPECT_FALSE(r.stats.switched_to_implicit);
    EXPECT_TRUE(all_finite(s));
    EXPECT_LE(r.emax, envelope * r.e0);
    std::printf("[inside] %-20s 0.99 x dt_max: 20000 steps, peak energy %.3g x the start (envelope %.3g x)\n", mc.name, r.emax / r.e0,
                envelope);
  }
  const double h_out = 1.01 * measured_threshold(s0, mc.integrator, b.dt_max) * b.dt_max;
  hp::PropagationConfig out = free_motion(mc.integrator, h_out);
  EXPECT_EQ(hp::apply_stability_policy(s0, out, hp::StabilityPolicy::kRefuse).action, hp::StabilityAction::kRefused);
  const hp::StabilityDecision fixed = hp::apply_stability_policy(s0, out, hp::StabilityPolicy::kSubstep);
  EXPECT_EQ(fixed.action, hp::StabilityAction::kSubstepped);
  EXPECT_EQ(fixed.config.substeps, 2);
  for (const hp::PropagationConfig& cfg : {out, fixed.config}) {
    hp::SpringSystem s = s0;
    perturb(s, 1e-9);
    hp::Propagator prop(s, cfg);
    prop.activate(all_nodes(s));
    const double e0 = total_energy(s);
    double emax = e0;
    int caught_at = -1;
    // Caught: 200 more (implicit) steps show it stays put.
    for (int i = 0; i < 4000 && (caught_at < 0 || i < caught_at + 200); ++i) {
      prop.step();
      emax = std::max(emax, total_energy(s));
      if (caught_at < 0 && prop.stats().energy_growth_events > 0) caught_at = i;
    }
    EXPECT_TRUE(all_finite(s));
    if (cfg.substeps == 1) {
      // Run as given: caught and rolled back; the energy never left 1 % above the start.
      EXPECT_GT(prop.stats().energy_growth_events, 0);
      EXPECT_TRUE(prop.stats().switched_to_implicit);
      EXPECT_LE(emax, 1.01 * e0) << prop.stats().last_event;
      std::printf("[outside] %-20s %.4g s: caught at step %d, peak energy %.5f x the start\n", mc.name, h_out, caught_at, emax / e0);
    } else {
      EXPECT_EQ(prop.stats().energy_growth_events + prop.stats().non_finite_events, 0) << prop.stats().last_event;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Meshes, BoundAgainstDivergence, ::testing::ValuesIn(mesh_cases()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(StepBound, OneNodeOnAHomeSpringIsExactlyTwoSqrtMOverK) {
  const Vec3d p[] = {{0, 0, 0}};
  hp::Material mat = material(2e-4, 1.0, 50.0, 0.0);
  const hp::SpringSystem s = hp::build_spring_system(p, {}, mat);
  const hp::StepBound b = hp::explicit_step_bound(s, hp::Integrator::kSymplecticEuler);
  EXPECT_NEAR(b.dt_max, 2.0 * std::sqrt(2e-4 / 50.0), 1e-12 * b.dt_max);  // Gershgorin is exact here
  // With damping c = k_d / m: (2/w)(sqrt(1 + z^2) - z).
  mat.home_kd = 0.05;
  const hp::StepBound d = hp::explicit_step_bound(hp::build_spring_system(p, {}, mat), hp::Integrator::kSymplecticEuler);
  const double w = std::sqrt(50.0 / 2e-4), z = 0.05 / 2e-4 / (2 * w);
  EXPECT_NEAR(d.dt_max, 2.0 / w * (std::sqrt(1 + z * z) - z), 1e-9 * d.dt_max);
  EXPECT_LT(d.dt_max, b.dt_max);
  EXPECT_TRUE(std::isinf(hp::explicit_step_bound(s, hp::Integrator::kImplicitEuler).dt_max));
  EXPECT_EQ(hp::explicit_step_bound(s, hp::Integrator::kPatentEq3).dt_max, 0.0);  // eq. (3) undamped: no step
}

// The estimate lies between the power iteration's own Rayleigh quotient and the Gershgorin bound,
// and the safety it adds is a few percent.
TEST(StepBound, LiesBetweenThePowerIterationAndGershgorin) {
  const hp::SpringSystem s = hp::testing::grid_system(12, 12, material(1e-4, 100.0, 20.0, 0.0));
  const hp::StepBound b = hp::explicit_step_bound(s, hp::Integrator::kSymplecticEuler);
  EXPECT_LE(b.dt_max, 2.0 / b.omega_estimate);
  EXPECT_GE(b.dt_max, 2.0 / b.omega_gershgorin);
  EXPECT_GT(b.eps, 0.0);
  EXPECT_LT(b.eps, 0.06);
  // More iterations: a smaller eps, a bound at least as large (closer to the truth).
  hp::StepBoundOptions more;
  more.iterations = 1200;
  const hp::StepBound c = hp::explicit_step_bound(s, hp::Integrator::kSymplecticEuler, more);
  EXPECT_LT(c.eps, b.eps);
  EXPECT_GE(c.dt_max, b.dt_max);
  EXPECT_NE(b.describe().find("power iteration"), std::string::npos);
  EXPECT_NE(b.describe().find("Gershgorin"), std::string::npos);
}

TEST(StabilityPolicy, KeepsSubstepsSwitchesOrRefusesAtTheBound) {
  const hp::SpringSystem s = hp::testing::grid_system(9, 9, material(1e-4, 1e4, 20.0, 1e-5));
  const hp::StepBound b = hp::explicit_step_bound(s, hp::Integrator::kSymplecticEuler);
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;

  // Within the bound: kept as given (never halved), and the guard gets the bound's w and c.
  cfg.dt = 0.8 * b.dt_max;
  for (const hp::StabilityPolicy p : {hp::StabilityPolicy::kSubstep, hp::StabilityPolicy::kSwitchIntegrator, hp::StabilityPolicy::kRefuse}) {
    const hp::StabilityDecision d = hp::apply_stability_policy(s, cfg, p, hp::kMaxPolicySubsteps, "grid.toml");
    EXPECT_EQ(d.action, hp::StabilityAction::kKept);
    EXPECT_FALSE(d.changed);
    EXPECT_EQ(d.config.substeps, 1);
    EXPECT_EQ(d.config.bound_omega, b.omega);
    EXPECT_NE(d.message.find("grid.toml: step"), std::string::npos) << d.message;
    EXPECT_NE(d.message.find("kept"), std::string::npos) << d.message;
    EXPECT_EQ(d.message.find('\n'), std::string::npos);
  }
  // Exactly on the bound is outside (the bound is strict): two substeps.
  cfg.dt = b.dt_max;
  EXPECT_EQ(hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kSubstep).config.substeps, 2);
  // 7.5 x the bound: 8 substeps, the smallest count within it.
  cfg.dt = 7.5 * b.dt_max;
  const hp::StabilityDecision sub = hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kSubstep);
  EXPECT_EQ(sub.action, hp::StabilityAction::kSubstepped);
  EXPECT_EQ(sub.config.substeps, 8);
  EXPECT_NE(sub.message.find("policy substep: 8 substeps"), std::string::npos) << sub.message;
  // More than max_substeps needed: implicit Euler.
  EXPECT_EQ(hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kSubstep, 7).action, hp::StabilityAction::kSwitchedToImplicit);
  const hp::StabilityDecision sw = hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kSwitchIntegrator);
  EXPECT_EQ(sw.action, hp::StabilityAction::kSwitchedToImplicit);
  EXPECT_EQ(sw.config.integrator, hp::Integrator::kImplicitEuler);
  const hp::StabilityDecision no = hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kRefuse, 1000, "grid.toml");
  EXPECT_EQ(no.action, hp::StabilityAction::kRefused);
  EXPECT_EQ(no.config.substeps, 1);
  const std::string refused = message_of([&] { (void)hp::enforce_stability(s, cfg, hp::StabilityPolicy::kRefuse, 1000, "grid.toml"); });
  EXPECT_NE(refused.find("grid.toml: step"), std::string::npos) << refused;
  EXPECT_NE(refused.find("exceeds the symplectic_euler explicit bound"), std::string::npos) << refused;
  EXPECT_NE(refused.find("refused (lower dt, raise substeps to 8"), std::string::npos) << refused;
  // An implicit configuration is never bound.
  cfg.integrator = hp::Integrator::kImplicitEuler;
  EXPECT_EQ(hp::apply_stability_policy(s, cfg, hp::StabilityPolicy::kRefuse).action, hp::StabilityAction::kKept);

  EXPECT_EQ(hp::parse_stability_policy("refuse", "x"), hp::StabilityPolicy::kRefuse);
  EXPECT_NE(message_of([] { (void)hp::parse_stability_policy("explode", "scene.toml: solver.policy"); })
                .find("scene.toml: solver.policy = \"explode\": expected one of substep, switch_integrator, refuse"),
            std::string::npos);
}

// A configuration that claims a bound it does not have (the guard's w is half the truth): the guard
// still catches the blow-up from the envelope and restores the last good state, not the blown-up one.
TEST(EnergyGuard, RollsBackToTheLastGoodStateWhenTheClaimedBoundIsWrong) {
  const hp::SpringSystem s0 = hp::testing::grid_system(10, 10, material(1e-4, 1e5, 1e3, 0.0));
  const hp::StepBound b = hp::explicit_step_bound(s0, hp::Integrator::kSymplecticEuler);
  hp::SpringSystem s = s0;
  perturb(s, 1e-9);
  hp::PropagationConfig cfg = free_motion(hp::Integrator::kSymplecticEuler, 1.3 * b.dt_max);
  cfg.bound_omega = 0.5 * b.omega;
  hp::Propagator prop(s, cfg);
  prop.activate(all_nodes(s));
  const double e0 = total_energy(s);
  const double envelope = e0 * (1 + cfg.energy_tolerance) / hp::energy_ratio_floor(cfg.integrator, cfg.bound_omega, 0.0, cfg.dt);
  // Between two checks the energy leaves the envelope; the check that sees it restores the state of
  // the check before.
  bool left = false;
  for (int i = 0; i < 2000 && prop.stats().energy_growth_events == 0; ++i) {
    prop.step();
    left = left || total_energy(s) > envelope;
  }
  EXPECT_TRUE(left);
  EXPECT_LE(total_energy(s), envelope);
  for (int i = 0; i < 2000; ++i) prop.step();
  EXPECT_GT(prop.stats().energy_growth_events, 0);
  EXPECT_TRUE(prop.stats().switched_to_implicit);
  EXPECT_NE(prop.stats().last_event.find("rolled back to the last good state"), std::string::npos) << prop.stats().last_event;
  double dmax = 0.0;
  for (std::size_t i = 0; i < s.node_count(); ++i) dmax = std::max(dmax, hapticsim::core::norm(s.position[i] - s.home[i]));
  EXPECT_LT(dmax, 1e-7);  // the perturbation was 1e-9 m per coordinate: nothing kept from the blow-up
}

// Undamped and within the bound, the energy wobbles by up to 1 / energy_ratio_floor; the guard checks
// the discrete energy, which a stable run does not raise, so it never fires, in either propagation
// mode: a press of one edge length up to 0.9 of the bound, a press of a tenth of it at 0.99.
TEST(EnergyGuard, DoesNotFireOnAStableUndampedRunsWobble) {
  const hp::Material mat = material(1e-4, 100.0, 20.0, 0.0);
  struct Case {
    double frac, depth;
  };
  for (const Case k : {Case{0.3, 1e-3}, Case{0.7, 1e-3}, Case{0.9, 1e-3}, Case{0.99, 1e-4}}) {
    for (const hp::PropagationMode mode : {hp::PropagationMode::kActiveSet, hp::PropagationMode::kFullMesh}) {
      hp::SpringSystem s = hp::testing::grid_system(11, 11, mat);
      const hp::StepBound b = hp::explicit_step_bound(s, hp::Integrator::kSymplecticEuler);
      hp::PropagationConfig cfg;
      cfg.integrator = hp::Integrator::kSymplecticEuler;
      cfg.dt = k.frac * b.dt_max;
      cfg.mode = mode;
      cfg.energy_check_interval = 1;
      cfg.groups[0].min_displacement = 1e-12;
      const PokeRun r = poke(s, cfg, hp::testing::centre(11, 11), k.depth, 5000);
      EXPECT_EQ(r.stats.energy_growth_events, 0) << k.frac << " x dt_max, mode " << static_cast<int>(mode) << ": " << r.stats.last_event;
      EXPECT_FALSE(r.stats.switched_to_implicit);
      if (mode == hp::PropagationMode::kFullMesh && k.frac >= 0.9) {
        EXPECT_GT(r.emax, 1.02 * r.e0);  // the wobble is there, above the tolerance
      }
    }
  }
}

// A press of two edge lengths stiffens the mesh beyond its bound at rest: at 0.99 of that bound the
// unguarded run diverges; the guard catches it, rolls back and switches, and the energy stays bounded.
TEST(EnergyGuard, CatchesTheInstabilityADeepPressBrings) {
  const hp::SpringSystem s0 = hp::testing::grid_system(11, 11, material(1e-4, 100.0, 20.0, 0.0));
  const hp::StepBound b = hp::explicit_step_bound(s0, hp::Integrator::kSymplecticEuler);
  for (const bool guarded : {false, true}) {
    hp::SpringSystem s = s0;
    hp::PropagationConfig cfg;
    cfg.dt = 0.99 * b.dt_max;
    cfg.groups[0].min_displacement = 1e-12;
    cfg.energy_check_interval = guarded ? 16 : 0;
    const PokeRun r = poke(s, cfg, hp::testing::centre(11, 11), 2e-3, 20000);
    if (!guarded) {
      EXPECT_FALSE(r.emax < 1e3 * r.e0) << "unguarded, the press diverges";
      continue;
    }
    EXPECT_GT(r.stats.energy_growth_events, 0);
    EXPECT_TRUE(r.stats.switched_to_implicit);
    EXPECT_TRUE(all_finite(s));
    EXPECT_LT(r.emax, 100.0 * r.e0) << r.stats.last_event;
    std::printf("[deep press] 0.99 x dt_max, 2 edge lengths: %s; peak energy %.3g x the start\n", r.stats.last_event.c_str(),
                r.emax / r.e0);
  }
}

// Far above the bound, undamped: caught at once, never NaN, the energy bounded.
TEST(EnergyGuard, FarAboveTheBoundIsCaughtAndNeverReturnsNaN) {
  hp::SpringSystem s = hp::testing::grid_system(7, 7, material(1e-6, 1e6, 1e6 * 0.2, 0.0));
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kSymplecticEuler;
  cfg.dt = 1e-3;
  const PokeRun r = poke(s, cfg, 24, 1e-3, 100);
  EXPECT_TRUE(r.stats.switched_to_implicit);
  EXPECT_GT(r.stats.energy_growth_events + r.stats.non_finite_events, 0);
  EXPECT_NE(r.stats.last_event.find("beyond the explicit bound"), std::string::npos) << r.stats.last_event;
  EXPECT_TRUE(all_finite(s));
  EXPECT_LE(r.emax, r.e0 * 1.01);
}

// An explosion between two energy checks (here no energy check at all) is caught by the bounds: every
// iteration rolls back a step that moved a node outside them, so after any step every position is inside;
// without the bounds the same run leaves the box.
TEST(EnergyGuard, AnExplosionNeverLeavesTheBounds) {
  const hp::SpringSystem s0 = hp::testing::grid_system(11, 11, material(1e-4, 100.0, 20.0, 0.0));
  const hp::StepBound b = hp::explicit_step_bound(s0, hp::Integrator::kSymplecticEuler);
  hp::Bounds box;  // the 1 cm grid's box grown by 1 cm on every side
  box.lo = Vec3d{-0.01, -0.01, -0.01};
  box.hi = Vec3d{0.02, 0.02, 0.01};
  for (const hp::PropagationMode mode : {hp::PropagationMode::kActiveSet, hp::PropagationMode::kFullMesh}) {
    for (const bool bounded : {false, true}) {
      hp::SpringSystem s = s0;
      hp::PropagationConfig cfg;
      cfg.dt = 1.5 * b.dt_max;
      cfg.mode = mode;
      cfg.groups[0].min_displacement = 1e-12;
      cfg.energy_check_interval = 0;
      if (bounded) cfg.bounds = box;
      hp::Propagator prop(s, cfg);
      const std::uint32_t x[] = {hp::testing::centre(11, 11)};
      const Vec3d p[] = {s.home[x[0]] + Vec3d{0, 0, -1e-3}};
      prop.displace(x, p);
      bool left = false;
      for (int i = 0; i < 400 && !left; ++i) {
        prop.step();
        for (std::size_t n = 0; n < s.node_count(); ++n) left = left || !box.contains(s.position[n]);
      }
      if (!bounded) {
        EXPECT_TRUE(left) << "unbounded, the run leaves the box";
        continue;
      }
      EXPECT_FALSE(left) << prop.stats().last_event;
      EXPECT_GT(prop.stats().out_of_bounds_events, 0);
      EXPECT_TRUE(prop.stats().switched_to_implicit);
      EXPECT_NE(prop.stats().last_event.find("left the bounds"), std::string::npos) << prop.stats().last_event;
      EXPECT_TRUE(all_finite(s));
    }
  }
  hp::PropagationConfig bad;
  bad.bounds.lo = Vec3d{1, 0, 0};
  bad.bounds.hi = Vec3d{0, 1, 1};
  hp::SpringSystem s = s0;
  EXPECT_NE(message_of([&] { hp::Propagator p(s, bad); }).find("propagation config: bounds (1, 0, 0) .. (0, 1, 1): expected lo <= hi"),
            std::string::npos);
}

TEST(EnergyGuard, NonFiniteStepIsRolledBack) {
  // So stiff and light that one explicit step overflows to Inf: the step must be undone.
  hp::Material mat = material(1e-300, 1e300, 20.0, 0.0);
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
  EXPECT_TRUE(all_finite(s));
}
