// The integrators against the analytic damped oscillator (frequency and decay), their order, the
// 1-DOF amplification analysis, and energy decay with no input on a mesh.
#include "hapticsim/physics/integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/oscillator_rig.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Trace {
  std::vector<double> t, x;
};

// One node on its home spring (k, c), released from x = A at rest, simulated for `periods`.
Trace simulate_oscillator(hp::Integrator integ, double k, double m, double zeta, double dt, double periods) {
  const auto rig = hp::make_oscillator(integ, k, m, zeta, dt);
  Trace tr;
  const double period = 2 * kPi / std::sqrt(k / m);
  const auto steps = static_cast<std::size_t>(periods * period / dt);
  for (std::size_t i = 0; i <= steps; ++i) {
    tr.t.push_back(static_cast<double>(i) * dt);
    tr.x.push_back(rig->x());
    rig->prop->iterate(dt);
  }
  return tr;
}

// Damped period from downward zero crossings, and the decay per period from successive maxima.
void measure(const Trace& tr, double& period, double& decay) {
  std::vector<double> crossings, peaks;
  for (std::size_t i = 1; i + 1 < tr.x.size(); ++i) {
    if (tr.x[i] > 0 && tr.x[i + 1] <= 0) {
      crossings.push_back(tr.t[i] + (tr.t[i + 1] - tr.t[i]) * tr.x[i] / (tr.x[i] - tr.x[i + 1]));
    }
    if (tr.x[i] > tr.x[i - 1] && tr.x[i] >= tr.x[i + 1] && tr.x[i] > 0) peaks.push_back(tr.x[i]);
  }
  ASSERT_GE(crossings.size(), 3u);
  ASSERT_GE(peaks.size(), 3u);
  period = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  decay = std::pow(peaks.back() / peaks.front(), 1.0 / static_cast<double>(peaks.size() - 1));
}

}  // namespace

class OscillatorTest : public ::testing::TestWithParam<hp::Integrator> {};

TEST_P(OscillatorTest, SingleSpringMatchesAnalyticFrequencyAndDecay) {
  const double k = 400.0, m = 0.01, zeta = 0.05;
  const double w = std::sqrt(k / m);
  const double wd = w * std::sqrt(1 - zeta * zeta);
  const double period = 2 * kPi / w;
  const Trace tr = simulate_oscillator(GetParam(), k, m, zeta, period / 4000.0, 6.0);
  double p = 0, decay = 0;
  measure(tr, p, decay);
  EXPECT_NEAR(p, 2 * kPi / wd, 2e-3 * p) << hp::to_string(GetParam());
  const double analytic_decay = std::exp(-zeta * w * 2 * kPi / wd);
  EXPECT_NEAR(decay, analytic_decay, 0.02 * analytic_decay) << hp::to_string(GetParam());
}

INSTANTIATE_TEST_SUITE_P(All, OscillatorTest, ::testing::ValuesIn(hp::kAllIntegrators),
                         [](const auto& param_info) { return std::string(hp::to_string(param_info.param)); });

TEST(Integrators, VelocityVerletIsSecondOrderSymplecticEulerFirst) {
  // Error of x at a fixed time, undamped, against cos(w t): halving dt divides the Verlet error by ~4.
  const double k = 100.0, m = 1.0, w = 10.0;
  auto err = [&](hp::Integrator integ, double dt) {
    const Trace tr = simulate_oscillator(integ, k, m, 0.0, dt, 1.0);
    double e = 0;
    for (std::size_t i = 0; i < tr.t.size(); ++i) e = std::max(e, std::fabs(tr.x[i] - 1e-3 * std::cos(w * tr.t[i])));
    return e;
  };
  const double v1 = err(hp::Integrator::kVelocityVerlet, 2e-3), v2 = err(hp::Integrator::kVelocityVerlet, 1e-3);
  const double s1 = err(hp::Integrator::kSymplecticEuler, 2e-3), s2 = err(hp::Integrator::kSymplecticEuler, 1e-3);
  EXPECT_GT(v1 / v2, 3.5);
  EXPECT_LT(s1 / s2, 2.5);
  EXPECT_LT(v2, s2);
}

TEST(Integrators, AmplificationAnalysis) {
  const double w = 1000.0;
  // Equation (3) as written gains energy undamped at any step: |lambda|^2 = 1 + (w dt)^2 / 2.
  EXPECT_NEAR(hp::amplification(hp::Integrator::kPatentEq3, w, 0.0, 1e-4), std::sqrt(1 + 0.01 / 2), 1e-9);
  EXPECT_EQ(hp::stable_dt_bound(hp::Integrator::kPatentEq3, w, 0.0), 0.0);
  EXPECT_GT(hp::stable_dt_bound(hp::Integrator::kPatentEq3, w, 0.5), 0.0);
  // Symplectic Euler: |lambda| = 1 below the bound, the bound is the closed form.
  EXPECT_NEAR(hp::amplification(hp::Integrator::kSymplecticEuler, w, 0.0, 1.9 / w), 1.0, 1e-9);
  EXPECT_GT(hp::amplification(hp::Integrator::kSymplecticEuler, w, 0.0, 2.1 / w), 1.0);
  for (const double z : {0.0, 0.3, 1.0, 2.0}) {
    EXPECT_NEAR(hp::stable_dt_bound(hp::Integrator::kSymplecticEuler, w, z), hp::symplectic_dt_bound(w, z),
                1e-6 * hp::symplectic_dt_bound(w, z))
        << "zeta " << z;
  }
  EXPECT_NEAR(hp::symplectic_dt_bound(w, 0.0), 2.0 / w, 1e-15);
  EXPECT_TRUE(std::isinf(hp::stable_dt_bound(hp::Integrator::kImplicitEuler, w, 0.0)));
  EXPECT_LT(hp::amplification(hp::Integrator::kImplicitEuler, w, 0.0, 1.0), 1.0);
}

TEST(Integrators, ParseNamesAndRejectOthers) {
  for (const hp::Integrator i : hp::kAllIntegrators) EXPECT_EQ(hp::parse_integrator(hp::to_string(i), "x"), i);
  try {
    (void)hp::parse_integrator("rk4", "scene.toml: physics.integrator");
    FAIL();
  } catch (const hp::PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.toml: physics.integrator = \"rk4\": expected one of"), std::string::npos);
  }
}

class EnergyDecayTest : public ::testing::TestWithParam<hp::Integrator> {};

TEST_P(EnergyDecayTest, EnergyDecaysWithNoInput) {
  // An overdamped-ish mesh (claim 9) given an initial deformation, then left alone.
  hp::Material mat;
  mat.edge_kd = 0.02;
  mat.home_kd = 0.01;
  hp::SpringSystem s = hp::testing::grid_system(11, 11, mat);
  const std::uint32_t c = hp::testing::centre(11, 11);
  hp::PropagationConfig cfg;
  cfg.integrator = GetParam();
  const int scale = GetParam() == hp::Integrator::kImplicitEuler ? 10 : 1;  // implicit: 10x the step
  cfg.dt = 1e-4 * scale;
  cfg.mode = hp::PropagationMode::kFullMesh;
  cfg.guard = hp::GuardAction::kRecordOnly;
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {c};
  const Vec3d p[] = {s.home[c] + Vec3d{0, 0, -1e-3}};
  prop.displace(x, p);
  for (int i = 0; i < 200 / scale; ++i) prop.step();  // reach a deformed state
  prop.release();
  const double e0 = hp::potential_energy(s) + hp::kinetic_energy(s);
  double emax = e0;
  for (int i = 0; i < 3000 / scale; ++i) {
    prop.step();
    emax = std::max(emax, hp::potential_energy(s) + hp::kinetic_energy(s));
  }
  const double e1 = hp::potential_energy(s) + hp::kinetic_energy(s);
  EXPECT_LE(emax, e0 * 1.02) << hp::to_string(GetParam());
  EXPECT_LT(e1, 0.05 * e0) << hp::to_string(GetParam());
  EXPECT_EQ(prop.stats().non_finite_events, 0);
}

INSTANTIATE_TEST_SUITE_P(All, EnergyDecayTest, ::testing::ValuesIn(hp::kAllIntegrators),
                         [](const auto& param_info) { return std::string(hp::to_string(param_info.param)); });
