// The single-node damped oscillator the integrator tests and the stability-map report both drive: one
// node of mass m on its home spring (k, c = 2 zeta sqrt(k m)), started at rest a distance x0 along x
// from home, stepped by a Propagator in full-mesh mode with the energy check off (the raw integrator;
// `guard` still decides what a non-finite step does). One setup, so the tests check exactly what the
// report maps.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

struct OscillatorRig {
  SpringSystem sys;
  std::unique_ptr<Propagator> prop;  // refers to sys: the rig is not copied or moved (held by unique_ptr)

  OscillatorRig() = default;
  OscillatorRig(const OscillatorRig&) = delete;
  OscillatorRig& operator=(const OscillatorRig&) = delete;

  [[nodiscard]] double x() const { return sys.position[0].x; }
};

inline std::unique_ptr<OscillatorRig> make_oscillator(Integrator integ, double k, double m, double zeta, double dt,
                                                      double x0 = 1e-3,
                                                      GuardAction guard = GuardAction::kSwitchToImplicit) {
  auto rig = std::make_unique<OscillatorRig>();
  const std::vector<Vec3d> pos = {{0, 0, 0}};
  Material mat;
  mat.node_mass = m;
  mat.home_ks = k;
  mat.home_kd = 2.0 * zeta * std::sqrt(k * m);
  rig->sys = build_spring_system(pos, {}, mat);
  rig->sys.position[0] = {x0, 0, 0};
  rig->sys.prev_position[0] = rig->sys.position[0];
  PropagationConfig cfg;
  cfg.integrator = integ;
  cfg.dt = dt;
  cfg.mode = PropagationMode::kFullMesh;
  cfg.energy_check_interval = 0;
  cfg.guard = guard;
  rig->prop = std::make_unique<Propagator>(rig->sys, cfg);
  const std::uint32_t all[] = {0};
  rig->prop->activate(all);
  return rig;
}

}  // namespace hapticsim::physics
