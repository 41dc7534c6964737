// The one explicit-step stability bound of the engine (DESIGN.md "Numerics"), and the policy that
// obeys it. scene-info, enforce_stability, the host application and the run-time energy guard all
// read it from explicit_step_bound().
//
// The bound. Linearised at the given state, the free motion is M x'' + C x' + K x = 0 (K = -dF/dx,
// C = -dF/dv, both symmetric positive semi-definite; held nodes only remove rows, which lowers the
// spectrum by Cauchy interlacing, so the bound of the unconstrained system covers every held set).
// Symplectic Euler (v += h M^-1 F(x, v); x += h v) is the central-difference scheme with the damping
// force lagged half a step (Belytschko, Liu & Moran, "Nonlinear Finite Elements for Continua and
// Structures", 2000, section 6.2.2): per mode (w, c = 2 z w) its amplification matrix has
// det = 1 - h c and trace = 2 - h c - h^2 w^2, and the Jury conditions give the stable steps
//     h^2 w^2 + 2 h c < 4,  i.e.  h < (2/w)(sqrt(1 + z^2) - z)          (2/w undamped).
// For non-proportional damping the same inequality with w^2 = lambda_max(M^-1 K) and c =
// lambda_max(M^-1 C) is sufficient: the discrete energy
//     L = 1/2 v'(M - h C/2) v + U(x) + (h/2) v'F_el(x)
// (F_el the elastic force, v the velocity after the step) obeys L(n+1) - L(n) = -(h/4) s'C s <= 0,
// s the sum of the two velocities, and it is positive definite exactly when M - h^2 K/4 - h C/2 > 0,
// which lambda_max(A + B) <= lambda_max(A) + lambda_max(B) reduces to the inequality above. Velocity
// Verlet uses its per-mode bound (stable_dt_bound) at w minimised over dampings in [0, c] (it is not
// monotone in the damping); equation (3), unstable undamped at every step, at the top mode's (w, c).
//
// The estimate. w^2 and c come from power iteration on M^-1/2 K M^-1/2 and M^-1/2 C M^-1/2 from a
// Gaussian start (matrix-free, O(iterations (N + E))). Its Rayleigh quotient t never exceeds the
// largest eigenvalue, and for a start uniform on the sphere the probability that after k steps
// t < (1 - eps) lambda_max decays like sqrt(n) (1 - eps)^k for n unknowns, whatever the spectrum
// (Kuczynski & Wozniakowski, SIAM J. Matrix Anal. Appl. 13(4), 1992). The bound divides t by
// (1 - eps) with eps solving sqrt(n) (1 - eps)^(k - 1) = 1e-3 (a few percent at 300 steps), and caps
// the result by the block Gershgorin bound, which always holds.
//
// The linearisation is at the system's current positions: Hooke springs contribute k_s along the
// spring and the (clamped) geometric stiffness f/L across it, home springs k_s in every direction;
// power-law springs their tangent at `reference_extension`; dampers k_d along the spring (home
// dampers in every direction, an upper bound since their direction is the home offset's).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "hapticsim/physics/propagation.hpp"

namespace hapticsim::physics {

struct StepBoundOptions {
  int iterations = 300;                // power-iteration steps per operator
  double failure_probability = 1e-3;   // of the estimate falling short by more than eps
  double reference_extension = 1e-3;   // m, where the power law's tangent stiffness is taken
  std::uint64_t seed = 0x5eedULL;      // of the Gaussian start vector (deterministic)
};

struct StepBound {
  Integrator integrator = Integrator::kSymplecticEuler;
  std::size_t unknowns = 0;        // 3 N
  int iterations = 0;
  double eps = 0.0;                // relative safety on the eigenvalue estimates (see above)
  double omega_estimate = 0.0;     // rad/s, sqrt of the Rayleigh quotient (never above the truth)
  double omega_gershgorin = 0.0;   // rad/s, a rigorous upper bound
  double omega = 0.0;              // rad/s, what the bound uses: min(estimate / sqrt(1 - eps), Gershgorin)
  double damping_rate = 0.0;       // 1/s, c: lambda_max(M^-1 C) the same way
  double zeta = 0.0;               // c / (2 omega)
  double dt_max = 0.0;             // s; steps h < dt_max are stable; +inf for implicit Euler, 0 if none is
  std::uint32_t stiffest_node = 0;  // the node whose Gershgorin row is largest (where w_max lives)
  double stiffest_mass = 0.0;       // kg, its mass
  [[nodiscard]] bool admits(double h) const { return h < dt_max; }
  [[nodiscard]] std::string describe() const;  // one line with the numbers
};

// The bound of one integrator at (omega, c) as described above. O(1) (a few thousand 1-DOF
// evaluations for Verlet and equation (3)).
double step_bound_at(Integrator integrator, double omega, double damping_rate);

// The explicit step bound of `sys` for `integrator`. O(iterations (N + E)), O(N + E) memory.
// Implicit Euler is unconditionally stable: dt_max = +inf without iterating.
StepBound explicit_step_bound(const SpringSystem& sys, Integrator integrator, const StepBoundOptions& options = {});

// The block Gershgorin row bounds over the rows of `nodes` only (explicit_step_bound caps its estimate by
// their maximum over every node), the largest of them: w^2 (rad^2/s^2) of M^-1/2 K M^-1/2, or with `damping`
// c (1/s) of M^-1/2 C M^-1/2, linearised at the current positions. For a local edit's changed rows.
// O(nodes x degree).
double gershgorin_rows(const SpringSystem& sys, std::span<const std::uint32_t> nodes, bool damping,
                       double reference_extension = 1e-3);
// The same over every row: the Gershgorin cap of explicit_step_bound (w^2, or c with `damping`). O(N + E).
double gershgorin_bound(const SpringSystem& sys, bool damping, double reference_extension = 1e-3);

// The smallest ratio L / H (discrete energy over energy) of any state of a stable linear run at step
// h, for the run-time guard: H <= L / ratio. Symplectic Euler: 1 - h c/4 - sqrt((h c/2)^2 + (h w)^2)/2;
// velocity Verlet: 1 - (h w / 2)^2; 1 for the others. <= 0 when h is beyond the bound. O(1).
double energy_ratio_floor(Integrator integrator, double omega, double damping_rate, double h);

// The measured limit the bound is checked against (tests, hapticsim-stability-table): the system run as given,
// whole mesh, no thresholds and no guard, from rest at its current positions moved by a Gaussian perturbation
// (every mode excited, small enough for the springs to act linearly); it diverges when its energy grows by
// `growth` or anything turns non-finite.
struct DivergenceProbe {
  int steps = 4000;            // a run that has not grown by `growth` after this many steps is stable
  double perturbation = 1e-9;  // m, per coordinate
  double growth = 1e6;         // energy factor that counts as divergence
  double rel_tol = 1e-3;       // bisection stops when (hi - lo) <= rel_tol * lo
  unsigned seed = 7;
};
// Whether that run diverges at step h. O(steps (N + E)).
bool diverges(const SpringSystem& sys, Integrator integrator, double h, const DivergenceProbe& probe = {});
// The step where it starts to diverge, by bisection on [lo, hi]; throws PhysicsError when lo diverges or
// hi does not (the limit is not in the bracket). O(log(hi / lo / rel_tol) steps (N + E)).
double measured_divergence_step(const SpringSystem& sys, Integrator integrator, double lo, double hi,
                                const DivergenceProbe& probe = {});

enum class StabilityPolicy : std::uint8_t {
  kSubstep = 0,           // raise substeps until dt/substeps is within the bound (up to max_substeps), else switch
  kSwitchIntegrator = 1,  // use implicit Euler
  kRefuse = 2,            // do not run the scene
};

// "substep", "switch_integrator", "refuse"; throws PhysicsError naming `where` otherwise.
StabilityPolicy parse_stability_policy(std::string_view text, std::string_view where);
std::string_view to_string(StabilityPolicy p);

enum class StabilityAction : std::uint8_t {
  kKept = 0,              // within the bound (or implicit): the configuration as given
  kSubstepped = 1,
  kSwitchedToImplicit = 2,
  kRefused = 3,
};
std::string_view to_string(StabilityAction a);

inline constexpr int kMaxPolicySubsteps = 1000;  // the scene schema's substeps range

struct StabilityDecision {
  PropagationConfig config;  // what to run: more substeps or another integrator; carries the bound's w and c
  StepBound bound;           // for the configuration's integrator as given
  StabilityAction action = StabilityAction::kKept;
  bool changed = false;      // config differs from the one given
  std::string message;       // one line: the step, the bound, the numbers and what was decided
};

// The load-time policy: keeps the configuration when dt / substeps is within the bound, otherwise
// applies `policy` (kRefused: config unchanged, the caller must not run it). `source` starts the
// message (e.g. the scene file). Does not throw for an unstable configuration.
StabilityDecision apply_stability_policy(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                         int max_substeps = kMaxPolicySubsteps, std::string_view source = "scene",
                                         const StepBoundOptions& options = {});

// apply_stability_policy, throwing PhysicsError with its message when the decision is kRefused.
StabilityDecision enforce_stability(const SpringSystem& sys, const PropagationConfig& config, StabilityPolicy policy,
                                    int max_substeps = kMaxPolicySubsteps, std::string_view source = "scene",
                                    const StepBoundOptions& options = {});

}  // namespace hapticsim::physics
