#include "hapticsim/physics/stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "hapticsim/physics/energy.hpp"

namespace hapticsim::physics {
namespace {

// One spring linearised at the current positions: stiffness ka along u, kt across it, damping kd along u.
struct SpringLin {
  Vec3d u;
  double ka = 0.0, kt = 0.0, kd = 0.0;
};

struct Linearised {
  std::vector<SpringLin> spring;
  std::vector<double> home_k, home_c;  // isotropic per node
  std::vector<double> inv_sqrt_m;
};

double tangent(const SpringSystem& s, double ks, double e, double ref_ext) {
  return s.law == ForceLaw::kPower ? ks * s.power * std::pow(std::max(std::fabs(e), ref_ext), s.power - 1.0) : ks;
}

// A zero-rest Hooke home spring is k_s in every direction; the power law's tangent bounds its transverse part.
double home_tangent(const SpringSystem& s, std::size_t i, double ref_ext) {
  return tangent(s, s.home_ks[i], core::norm(s.position[i] - s.home[i]), ref_ext);
}

SpringLin linearise_spring(const SpringSystem& s, std::size_t k, double ref_ext) {
  SpringLin sl;
  const Vec3d d = s.position[s.spring_j[k]] - s.position[s.spring_i[k]];
  const double len = core::norm(d);
  sl.kd = s.kd[k];
  if (!(len > 1e-12 * std::max(1.0, s.rest[k]))) {
    // No direction: bound it by the axial stiffness in every direction.
    sl.u = Vec3d{1.0, 0.0, 0.0};
    sl.ka = sl.kt = tangent(s, s.ks[k], s.rest[k], ref_ext);
    return sl;
  }
  sl.u = d * (1.0 / len);
  const double e = len - s.rest[k];
  sl.ka = tangent(s, s.ks[k], e, ref_ext);
  const double f = s.law == ForceLaw::kPower ? s.ks[k] * e * std::pow(std::fabs(e), s.power - 1.0) : s.ks[k] * e;
  sl.kt = std::max(0.0, f / len);  // geometric stiffness, clamped as the implicit solver does
  return sl;
}

Linearised linearise(const SpringSystem& s, double ref_ext) {
  Linearised l;
  const std::size_t n = s.node_count();
  l.home_k.assign(n, 0.0);
  l.home_c.assign(n, 0.0);
  l.inv_sqrt_m.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    l.home_k[i] = home_tangent(s, i, ref_ext);
    l.home_c[i] = s.home_kd[i];
    l.inv_sqrt_m[i] = 1.0 / std::sqrt(s.mass[i]);
  }
  l.spring.assign(s.spring_count(), SpringLin{});
  for (std::size_t k = 0; k < s.spring_count(); ++k) l.spring[k] = linearise_spring(s, k, ref_ext);
  return l;
}

// y = M^-1/2 K M^-1/2 z (or the same with C). w is scratch.
void apply(const SpringSystem& s, const Linearised& l, bool damping, const std::vector<Vec3d>& z, std::vector<Vec3d>& w,
           std::vector<Vec3d>& y) {
  const std::size_t n = s.node_count();
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = z[i] * l.inv_sqrt_m[i];
    y[i] = w[i] * (damping ? l.home_c[i] : l.home_k[i]);
  }
  for (std::size_t k = 0; k < s.spring_count(); ++k) {
    const std::uint32_t i = s.spring_i[k], j = s.spring_j[k];
    const SpringLin& sl = l.spring[k];
    const Vec3d d = w[j] - w[i];
    const double along = core::dot(sl.u, d);
    const Vec3d f = damping ? sl.u * (sl.kd * along) : sl.u * (sl.ka * along) + (d - sl.u * along) * sl.kt;
    y[i] -= f;
    y[j] += f;
  }
  for (std::size_t i = 0; i < n; ++i) y[i] *= l.inv_sqrt_m[i];
}

double dot(const std::vector<Vec3d>& a, const std::vector<Vec3d>& b) {
  double r = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) r += core::dot(a[i], b[i]);
  return r;
}

struct PowerResult {
  double theta = 0.0;            // Rayleigh quotient of the last iterate
  std::uint32_t peak_node = 0;   // where the last iterate is largest
};

PowerResult power_iteration(const SpringSystem& s, const Linearised& l, bool damping, int iterations, std::uint64_t seed) {
  const std::size_t n = s.node_count();
  std::vector<Vec3d> z(n), w(n), y(n);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (Vec3d& v : z) v = Vec3d{g(rng), g(rng), g(rng)};
  double nz = std::sqrt(dot(z, z));
  for (Vec3d& v : z) v *= 1.0 / nz;
  PowerResult r;
  for (int it = 0; it < iterations; ++it) {
    apply(s, l, damping, z, w, y);
    r.theta = std::max(r.theta, dot(z, y));  // every iterate's quotient is a lower bound
    const double ny = std::sqrt(dot(y, y));
    if (!std::isfinite(ny)) {
      r.theta = std::numeric_limits<double>::infinity();  // overflowed: only Gershgorin is left
      break;
    }
    if (!(ny > 0.0)) break;
    for (std::size_t i = 0; i < n; ++i) z[i] = y[i] * (1.0 / ny);
  }
  double peak = -1.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = core::norm_squared(z[i]);
    if (a > peak) {
      peak = a;
      r.peak_node = static_cast<std::uint32_t>(i);
    }
  }
  return r;
}

// Block Gershgorin: lambda_max <= max_i [lambda_max(A_ii) + sum_j ||A_ij||].
double gershgorin(const SpringSystem& s, const Linearised& l, bool damping) {
  const std::size_t n = s.node_count();
  std::vector<double> diag(n), off(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) diag[i] = damping ? l.home_c[i] : l.home_k[i];
  for (std::size_t k = 0; k < s.spring_count(); ++k) {
    const std::uint32_t i = s.spring_i[k], j = s.spring_j[k];
    const double b = damping ? l.spring[k].kd : std::max(l.spring[k].ka, l.spring[k].kt);
    diag[i] += b;
    diag[j] += b;
    const double o = b * l.inv_sqrt_m[i] * l.inv_sqrt_m[j];
    off[i] += o;
    off[j] += o;
  }
  double g = 0.0;
  for (std::size_t i = 0; i < n; ++i) g = std::max(g, diag[i] * l.inv_sqrt_m[i] * l.inv_sqrt_m[i] + off[i]);
  return g;
}

}  // namespace

double gershgorin_rows(const SpringSystem& s, std::span<const std::uint32_t> nodes, bool damping, double reference_extension) {
  double g = 0.0;
  for (const std::uint32_t i : nodes) {
    if (i >= s.node_count()) continue;
    const double inv_i = 1.0 / std::sqrt(s.mass[i]);
    double diag = damping ? s.home_kd[i] : home_tangent(s, i, reference_extension), off = 0.0;
    for (std::uint32_t a = s.adj_begin[i]; a < s.adj_end[i]; ++a) {
      const SpringLin sl = linearise_spring(s, s.adj_spring[a], reference_extension);
      const double b = damping ? sl.kd : std::max(sl.ka, sl.kt);
      diag += b;
      off += b * inv_i / std::sqrt(s.mass[s.adj_node[a]]);
    }
    g = std::max(g, diag * inv_i * inv_i + off);
  }
  return g;
}

double gershgorin_bound(const SpringSystem& s, bool damping, double reference_extension) {
  return gershgorin(s, linearise(s, reference_extension), damping);
}

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

}  // namespace

double step_bound_at(Integrator integrator, double omega, double damping_rate) {
  if (!is_explicit(integrator)) return std::numeric_limits<double>::infinity();
  if (!(omega > 0.0)) {
    // No stiffness: only the damping limits symplectic Euler (det = 1 - h c).
    return damping_rate > 0.0 ? 2.0 / damping_rate : std::numeric_limits<double>::infinity();
  }
  if (integrator == Integrator::kSymplecticEuler) return symplectic_dt_bound(omega, damping_rate / (2.0 * omega));
  if (integrator == Integrator::kVelocityVerlet) {
    // Its per-mode bound can grow with damping, and a mode of the top frequency may have any damping
    // up to c: take the smallest over [0, c].
    double b = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 8; ++k) b = std::min(b, stable_dt_bound(integrator, omega, damping_rate * k / 8.0 / (2.0 * omega)));
    return b;
  }
  // Equation (3) is unstable undamped at every step; the top mode's own damping is taken as c.
  return stable_dt_bound(integrator, omega, damping_rate / (2.0 * omega));
}

double energy_ratio_floor(Integrator integrator, double omega, double damping_rate, double h) {
  switch (integrator) {
    case Integrator::kSymplecticEuler: {
      const double hc = h * damping_rate, hw = h * omega;
      return 1.0 - 0.25 * hc - 0.5 * std::sqrt(0.25 * hc * hc + hw * hw);
    }
    case Integrator::kVelocityVerlet: return 1.0 - 0.25 * h * h * omega * omega;
    case Integrator::kPatentEq3:
    case Integrator::kImplicitEuler: return 1.0;
  }
  return 1.0;
}

StepBound explicit_step_bound(const SpringSystem& sys, Integrator integrator, const StepBoundOptions& opt) {
  StepBound b;
  b.integrator = integrator;
  b.unknowns = 3 * sys.node_count();
  if (!is_explicit(integrator) || sys.node_count() == 0) {
    b.dt_max = std::numeric_limits<double>::infinity();
    return b;
  }
  if (opt.iterations < 2) throw PhysicsError("explicit_step_bound: iterations = " + std::to_string(opt.iterations) + ": expected >= 2");
  if (!(opt.failure_probability > 0.0 && opt.failure_probability < 1.0)) {
    throw PhysicsError("explicit_step_bound: failure_probability = " + num(opt.failure_probability) + ": expected 0 < p < 1");
  }
  b.iterations = opt.iterations;
  const double root_n = std::sqrt(static_cast<double>(b.unknowns));
  b.eps = opt.failure_probability >= root_n
              ? 0.0
              : 1.0 - std::pow(opt.failure_probability / root_n, 1.0 / static_cast<double>(opt.iterations - 1));
  const Linearised l = linearise(sys, opt.reference_extension);

  const PowerResult pk = power_iteration(sys, l, false, opt.iterations, opt.seed);
  const double gk = gershgorin(sys, l, false);
  b.omega_estimate = std::sqrt(std::max(0.0, pk.theta));
  b.omega_gershgorin = std::sqrt(gk);
  b.omega = std::sqrt(std::min(pk.theta / (1.0 - b.eps), gk));
  b.stiffest_node = pk.peak_node;
  b.stiffest_mass = sys.mass[pk.peak_node];

  bool damped = false;
  for (const double c : sys.kd) damped = damped || c > 0.0;
  for (const double c : sys.home_kd) damped = damped || c > 0.0;
  if (damped) {
    const PowerResult pc = power_iteration(sys, l, true, opt.iterations, opt.seed + 1);
    b.damping_rate = std::min(pc.theta / (1.0 - b.eps), gershgorin(sys, l, true));
  }
  b.zeta = b.omega > 0.0 ? b.damping_rate / (2.0 * b.omega) : 0.0;
  b.dt_max = step_bound_at(integrator, b.omega, b.damping_rate);
  return b;
}

std::string StepBound::describe() const {
  if (!is_explicit(integrator)) return std::string(to_string(integrator)) + ": unconditionally stable, no explicit bound";
  std::string s = std::string(to_string(integrator)) + " explicit bound dt_max " + num(dt_max) + " s";
  s += integrator == Integrator::kSymplecticEuler ? " = (2/w)(sqrt(1+z^2)-z)" : " (its per-mode bound at w, z)";
  s += " with w " + num(omega) + " rad/s (power iteration " + num(omega_estimate) + " rad/s over " + std::to_string(iterations) +
       " steps, +" + num(100.0 * (omega / std::max(omega_estimate, 1e-300) - 1.0)) + " % safety; Gershgorin " + num(omega_gershgorin) +
       " rad/s), z " + num(zeta) + " (c " + num(damping_rate) + " 1/s); stiffest mode at node " + std::to_string(stiffest_node) +
       " (m " + num(stiffest_mass) + " kg)";
  return s;
}

bool diverges(const SpringSystem& sys, Integrator integrator, double h, const DivergenceProbe& probe) {
  // The total energy, not the perturbation's alone: a start that is not an equilibrium (a pre-tensioned scene
  // that is not settled) moves by itself, and two nearby runs of it drift apart without any instability. An
  // unstable mode grows geometrically and passes any factor within the steps; a stable run stays within the
  // integrator's envelope of its start.
  SpringSystem s = sys;
  std::mt19937 rng(probe.seed);
  std::normal_distribution<double> g(0.0, probe.perturbation);
  std::vector<std::uint32_t> all(s.node_count());
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    s.position[i] += Vec3d{g(rng), g(rng), g(rng)};
    s.prev_position[i] = s.position[i];
    s.velocity[i] = Vec3d{};
    all[i] = static_cast<std::uint32_t>(i);
  }
  const auto energy = [&] { return potential_energy(s) + kinetic_energy(s); };
  const double e0 = energy();
  PropagationConfig cfg;
  cfg.integrator = integrator;
  cfg.dt = h;
  cfg.mode = PropagationMode::kFullMesh;
  cfg.groups[0].min_displacement = -1.0;
  cfg.groups[0].min_force = -1.0;
  cfg.energy_check_interval = 0;
  cfg.guard = GuardAction::kRecordOnly;
  Propagator prop(s, cfg);
  prop.activate(all);
  for (int i = 0; i < probe.steps; ++i) {
    prop.step();
    if (!(energy() <= probe.growth * e0) || prop.stats().non_finite_events > 0) return true;
  }
  return false;
}

double measured_divergence_step(const SpringSystem& sys, Integrator integrator, double lo, double hi, const DivergenceProbe& probe) {
  if (!(lo > 0.0 && hi > lo)) throw PhysicsError("measured_divergence_step: bracket [" + num(lo) + ", " + num(hi) + "] s: expected 0 < lo < hi");
  if (diverges(sys, integrator, lo, probe)) throw PhysicsError("measured_divergence_step: diverges already at lo = " + num(lo) + " s");
  if (!diverges(sys, integrator, hi, probe)) throw PhysicsError("measured_divergence_step: still stable at hi = " + num(hi) + " s");
  while (hi - lo > probe.rel_tol * lo) {
    const double mid = 0.5 * (lo + hi);
    (diverges(sys, integrator, mid, probe) ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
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

std::string_view to_string(StabilityAction a) {
  switch (a) {
    case StabilityAction::kKept: return "kept";
    case StabilityAction::kSubstepped: return "substepped";
    case StabilityAction::kSwitchedToImplicit: return "switched to implicit_euler";
    case StabilityAction::kRefused: return "refused";
  }
  return "unknown";
}

StabilityDecision apply_stability_policy(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                         int max_substeps, std::string_view source, const StepBoundOptions& options) {
  if (!(config.dt > 0.0) || config.substeps < 1) {
    throw PhysicsError(std::string(source) + ": dt = " + num(config.dt) + " s, substeps = " + std::to_string(config.substeps) +
                       ": expected dt > 0 and substeps >= 1");
  }
  StabilityDecision d;
  d.config = config;
  d.bound = explicit_step_bound(sys, config.integrator, options);
  d.config.bound_omega = d.bound.omega;
  d.config.bound_damping_rate = d.bound.damping_rate;
  const double h = config.dt / config.substeps;
  const std::string step = "step " + num(h) + " s (dt " + num(config.dt) + " s / " + std::to_string(config.substeps) + ")";
  if (!is_explicit(config.integrator)) {
    d.message = std::string(source) + ": " + step + ", " + d.bound.describe() + ": kept";
    return d;
  }
  const bool within = d.bound.admits(h);
  std::string msg = std::string(source) + ": " + step + (within ? " within the " : " exceeds the ") + d.bound.describe();
  if (within) {
    d.message = msg + ": kept (margin x" + num(d.bound.dt_max / h) + ")";
    return d;
  }
  msg += "; policy " + std::string(to_string(policy)) + ": ";
  if (policy == StabilityPolicy::kRefuse) {
    d.action = StabilityAction::kRefused;
    d.message = msg + "refused (lower dt, raise substeps to " +
                (d.bound.dt_max > 0.0 ? std::to_string(static_cast<long long>(std::floor(config.dt / d.bound.dt_max)) + 1) : std::string("?")) +
                ", raise the masses, soften the springs or choose another policy)";
    return d;
  }
  if (policy == StabilityPolicy::kSubstep && d.bound.dt_max > 0.0) {
    const double need = std::floor(config.dt / d.bound.dt_max) + 1.0;  // smallest s with dt / s < dt_max
    if (need <= static_cast<double>(max_substeps)) {
      d.config.substeps = std::max(config.substeps, static_cast<int>(need));
      if (!d.bound.admits(config.dt / d.config.substeps)) ++d.config.substeps;  // rounding at the boundary
      d.action = StabilityAction::kSubstepped;
      d.changed = true;
      d.message = msg + std::to_string(d.config.substeps) + " substeps of " + num(config.dt / d.config.substeps) + " s";
      return d;
    }
  }
  d.config.integrator = Integrator::kImplicitEuler;
  d.action = StabilityAction::kSwitchedToImplicit;
  d.changed = true;
  d.message = msg + "switched to implicit_euler" +
              (policy == StabilityPolicy::kSubstep ? " (more than " + std::to_string(max_substeps) + " substeps needed)" : "");
  return d;
}

StabilityDecision enforce_stability(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                    int max_substeps, std::string_view source, const StepBoundOptions& options) {
  StabilityDecision d = apply_stability_policy(sys, config, policy, max_substeps, source, options);
  if (d.action == StabilityAction::kRefused) throw PhysicsError(d.message);
  return d;
}

}  // namespace hapticsim::physics
