#include "hapticsim/physics/stability.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <utility>

namespace hapticsim::physics {
namespace {

double tangent(const SpringSystem& s, double ks, double ref_ext) {
  if (s.law == ForceLaw::kPower) return ks * s.power * std::pow(ref_ext, s.power - 1.0);
  return ks;
}

}  // namespace

std::string StabilityReport::describe() const {
  std::ostringstream os;
  os.precision(4);
  os << to_string(integrator) << " at dt = " << dt << " s: " << unstable_nodes << " node(s) above the explicit bound";
  if (!worst.empty()) os << "; smallest safe bound " << min_bound << " s";
  for (const NodeStability& w : worst) {
    os << "\n  node " << w.node << ": m = " << w.mass << " kg, sum k = " << w.k_sum << " N/m, sum c = " << w.c_sum
       << " N s/m, w = " << w.omega << " rad/s, zeta = " << w.zeta << ", bound = " << w.dt_bound
       << " s (safe " << w.dt_bound * kStabilitySafety << " s)";
  }
  return os.str();
}

StabilityReport analyze_stability(const SpringSystem& sys, Integrator integrator, double step_dt,
                                  std::size_t worst_count, double reference_extension) {
  StabilityReport rep;
  rep.integrator = integrator;
  rep.dt = step_dt;
  const std::size_t n = sys.node_count();
  std::vector<NodeStability> all(n);
  // Meshes have few distinct (w, z) pairs: cache the bound search (which costs ~1e3 eigen solves).
  std::map<std::pair<double, double>, double> cache;
  for (std::uint32_t i = 0; i < n; ++i) {
    NodeStability& ns = all[i];
    ns.node = i;
    ns.mass = sys.mass[i];
    ns.k_sum = tangent(sys, sys.home_ks[i], reference_extension);
    ns.c_sum = sys.home_kd[i];
    for (std::uint32_t k = sys.adj_offset[i]; k < sys.adj_offset[i + 1]; ++k) {
      ns.k_sum += tangent(sys, sys.ks[sys.adj_spring[k]], reference_extension);
      ns.c_sum += sys.kd[sys.adj_spring[k]];
    }
    ns.omega = std::sqrt(ns.k_sum / ns.mass);
    ns.zeta = ns.k_sum > 0.0 ? ns.c_sum / (2.0 * std::sqrt(ns.mass * ns.k_sum)) : 0.0;
    if (!is_explicit(integrator) || !(ns.omega > 0.0)) {
      ns.dt_bound = std::numeric_limits<double>::infinity();
    } else {
      const auto key = std::make_pair(ns.omega, ns.zeta);
      auto it = cache.find(key);
      if (it == cache.end()) it = cache.emplace(key, stable_dt_bound(integrator, ns.omega, ns.zeta)).first;
      ns.dt_bound = it->second;
    }
    if (!(step_dt < ns.dt_bound * kStabilitySafety)) ++rep.unstable_nodes;
  }
  const std::size_t w = std::min(worst_count, n);
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(w), all.end(),
                    [](const NodeStability& a, const NodeStability& b) { return a.dt_bound < b.dt_bound; });
  rep.worst.assign(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(w));
  rep.min_bound = w > 0 ? rep.worst.front().dt_bound * kStabilitySafety : std::numeric_limits<double>::infinity();
  return rep;
}

StabilityPolicy parse_stability_policy(std::string_view text, std::string_view where) {
  for (const StabilityPolicy p : {StabilityPolicy::kSubstep, StabilityPolicy::kSwitchIntegrator, StabilityPolicy::kRefuse}) {
    if (text == to_string(p)) return p;
  }
  throw PhysicsError(std::string(where) + " = \"" + std::string(text) +
                     "\": expected one of substep, switch_integrator, refuse");
}

std::string_view to_string(StabilityPolicy p) {
  switch (p) {
    case StabilityPolicy::kSubstep: return "substep";
    case StabilityPolicy::kSwitchIntegrator: return "switch_integrator";
    case StabilityPolicy::kRefuse: return "refuse";
  }
  return "unknown";
}

StabilityDecision enforce_stability(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                    int max_substeps, std::string_view source) {
  StabilityDecision d;
  d.config = config;
  d.report = analyze_stability(sys, config.integrator, config.dt / config.substeps);
  if (d.report.stable()) {
    d.message = std::string(source) + ": stable, " + d.report.describe();
    return d;
  }
  const std::string found = std::string(source) + ": unstable, " + d.report.describe();
  if (policy == StabilityPolicy::kRefuse) {
    throw PhysicsError(found + "\n  policy refuse: lower dt, raise the masses, soften the springs or choose another policy");
  }
  if (policy == StabilityPolicy::kSubstep && d.report.min_bound > 0.0) {
    const double need = std::ceil(config.dt / d.report.min_bound * (1.0 + 1e-12));
    if (need <= static_cast<double>(max_substeps)) {
      d.config.substeps = std::max(config.substeps, static_cast<int>(need));
      // The bound is strict; one more substep if dt / substeps lands exactly on it.
      if (!(config.dt / d.config.substeps < d.report.min_bound)) ++d.config.substeps;
      d.changed = true;
      d.message = found + "\n  policy substep: " + std::to_string(d.config.substeps) + " substeps of " +
                  std::to_string(config.dt / d.config.substeps) + " s";
      return d;
    }
  }
  d.config.integrator = Integrator::kImplicitEuler;
  d.changed = true;
  d.message = found + "\n  policy " + std::string(to_string(policy)) + ": switched to implicit_euler" +
              (policy == StabilityPolicy::kSubstep ? " (more than " + std::to_string(max_substeps) + " substeps needed)" : "");
  return d;
}

}  // namespace hapticsim::physics
