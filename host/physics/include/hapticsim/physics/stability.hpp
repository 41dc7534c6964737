// Stability of the explicit integrators, checked when a scene is loaded (DESIGN.md "Numerics").
//
// Per node: w^2 = (sum of its spring constants) / m and damping ratio z = (sum of its damping
// constants) / (2 sqrt(m * sum k)); the explicit step is stable for dt below the integrator's bound
// for (w, z) (for symplectic Euler (2/w)(sqrt(1 + z^2) - z), i.e. dt < 2 sqrt(m / sum k) undamped).
// The neighbours move too: the highest mode of a node and its neighbours in antiphase has up to
// (k_home + 2 sum k_edge) / m, so the policy applies a safety factor of 1/sqrt(2) on top (the
// Gershgorin bound; the "node bound" is reported as the formula says).
// For the power law the constants are the tangent stiffness p k_s |e|^(p-1) at a reference extension.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hapticsim/physics/propagation.hpp"

namespace hapticsim::physics {

struct NodeStability {
  std::uint32_t node = 0;
  double mass = 0.0;
  double k_sum = 0.0;   // N/m
  double c_sum = 0.0;   // N s/m
  double omega = 0.0;   // rad/s
  double zeta = 0.0;
  double dt_bound = 0.0;  // s, the integrator's explicit bound for this node
};

struct StabilityReport {
  Integrator integrator = Integrator::kSymplecticEuler;
  double dt = 0.0;                      // the step actually taken per iteration (dt / substeps)
  double min_bound = 0.0;               // s, smallest node bound (times the safety factor)
  std::size_t unstable_nodes = 0;       // nodes whose safe bound is below dt
  std::vector<NodeStability> worst;     // the nodes with the smallest bounds, smallest first
  [[nodiscard]] bool stable() const { return unstable_nodes == 0; }
  [[nodiscard]] std::string describe() const;  // one line per worst node, with the numbers
};

inline constexpr double kStabilitySafety = 0.70710678118654752;  // 1/sqrt(2), see above

// O(N + E) plus O(distinct (w, z) pairs) bound evaluations (cached per node values). For the power
// law, `reference_extension` (m) sets the tangent stiffness.
StabilityReport analyze_stability(const SpringSystem& sys, Integrator integrator, double step_dt,
                                  std::size_t worst_count = 5, double reference_extension = 1e-3);

enum class StabilityPolicy : std::uint8_t {
  kSubstep = 0,           // raise substeps until dt/substeps is stable (up to max_substeps), else switch
  kSwitchIntegrator = 1,  // use implicit Euler
  kRefuse = 2,            // throw PhysicsError naming the nodes and the numbers
};

// "substep", "switch_integrator", "refuse"; throws PhysicsError naming `where` otherwise.
StabilityPolicy parse_stability_policy(std::string_view text, std::string_view where);
std::string_view to_string(StabilityPolicy p);

struct StabilityDecision {
  PropagationConfig config;  // possibly with more substeps or another integrator
  StabilityReport report;    // for the configuration as given
  bool changed = false;
  std::string message;       // what was found and done
};

// The load-time check: applies `policy` when the configuration is unstable. Throws PhysicsError
// (kRefuse) with the worst nodes and their bounds.
StabilityDecision enforce_stability(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                    int max_substeps = 64, std::string_view source = "scene");

}  // namespace hapticsim::physics
