// Method 300 of Fig. 6: displacement propagation through the mesh, level by level.
//
//   block 310  displace():   new positions for the originally displaced set X (held there, [0050])
//   block 320  first step(): forces on Y = X + its level-one-connected nodes, all nodes assumed
//                            static in their block-310 positions ([0052]), so L(n-1) = L(n)
//   330 / 335                displacements of Y by the integrator (equation (3) or another) and apply
//   loop 301   each later iteration: forces on the active nodes (340), their displacements (350),
//                            per node the continue decision (360), apply the displacements of the
//                            nodes that continue (370), and the completion rule (380): propagation
//                            ends when the decision is NO for every node ([0066]).
//
// The decision of block 360 ([0060]-[0061]) is configurable per node group: a node continues while
// its level of connectedness to X is within the group's cap AND (its displacement in this iteration
// exceeds the displacement threshold OR its net force exceeds the force threshold); a disabled
// threshold (negative) takes no part, and with both disabled only the level counts.
//
// Data structure: an active set (the wavefront). Iteration k evaluates only the active nodes and
// their springs; the next active set is the nodes that moved plus their level-one neighbours ([0064]:
// after k iterations the level-(k+1)-connected nodes are reached). A node whose decision is NO is
// frozen (its displacement is not applied and its velocity is zeroed) until a moving neighbour wakes
// it. So one iteration costs O(active nodes + their springs), independent of the mesh size. Full-mesh
// mode evaluates and moves every node every iteration (the decision then only drives block 380).
//
// Run-time guards: every iteration checks that positions and velocities stay finite, and every
// energy_check_interval iterations the energy of the touched region without input is checked against
// what a stable run can reach (stability.hpp): the integrator's discrete energy L (the one a stable
// linear run never increases; the plain energy for equation (3) and implicit Euler) must not grow by
// more than energy_tolerance over its reference, and the plain energy H must stay below
// L_ref (1 + tolerance) / r, r = energy_ratio_floor at the step (the largest H a stable run with that
// L can reach, so a stable run's wobble never trips it). A step beyond the explicit bound has no such
// envelope: it is checked every iteration against H <= L_ref. A run that explodes between two energy
// checks is caught by the bounds: every iteration, whatever the check interval, a moved node outside
// the configured box (the scene's bounds) rolls the step back like a non-finite one, so no position
// the propagator leaves behind lies outside it. Every passing check
// (and every displace / release / activate) records the touched region's state; on a violation the
// region is rolled back to that last good state, and the engine switches to implicit Euler (or only
// records it, by configuration). Nothing it returns is NaN or Inf.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "hapticsim/physics/implicit_euler.hpp"
#include "hapticsim/physics/integrator.hpp"

namespace hapticsim::physics {

inline constexpr std::uint32_t kNoLevelCap = std::numeric_limits<std::uint32_t>::max();

// The block 360 condition of one node group.
struct ContinueRule {
  double min_displacement = 0.0;    // m; continue while |dp| > this. Negative: not used.
  double min_force = -1.0;          // N; continue while |F| > this. Negative: not used.
  std::uint32_t max_level = kNoLevelCap;  // nodes beyond this level of connectedness never move
};

enum class PropagationMode : std::uint8_t { kActiveSet = 0, kFullMesh = 1 };

// An axis-aligned box (m). The default holds every finite position.
struct Bounds {
  Vec3d lo{-std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(), -std::numeric_limits<double>::max()};
  Vec3d hi{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  // False for NaN coordinates too.
  [[nodiscard]] bool contains(const Vec3d& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
};

enum class GuardAction : std::uint8_t {
  kSwitchToImplicit = 0,  // roll back, zero velocities, continue with implicit Euler
  kRecordOnly = 1,        // roll back non-finite and out-of-bounds steps, but only count energy growth
};

struct PropagationConfig {
  Integrator integrator = Integrator::kSymplecticEuler;
  double dt = 1e-3;         // host step (s)
  int substeps = 1;         // iterations of loop 301 per step, each over dt / substeps
  PropagationMode mode = PropagationMode::kActiveSet;
  std::vector<ContinueRule> groups = std::vector<ContinueRule>(1);  // one rule for every node
  std::vector<std::uint8_t> node_group;  // empty: every node in group 0
  LinearSolver linear_solver = LinearSolver::kAuto;
  int energy_check_interval = 16;   // iterations between energy checks; 0 disables the check
  // Relative growth of the discrete energy allowed. L is conserved exactly by linear springs, so the
  // margin covers only the wobble the springs' nonlinearity adds (a press of one edge length near
  // the bound). Deformation stiffens a mesh (a stretched spring gains transverse stiffness up to
  // k_s (1 - L_R / L)), so a step within the bound at load can leave it under a deep press: that is
  // what this check catches.
  double energy_tolerance = 0.02;
  GuardAction guard = GuardAction::kSwitchToImplicit;
  // The explicit step bound's w (rad/s) and c (1/s) for the guard's envelope (stability.hpp;
  // apply_stability_policy fills them). 0: the propagator runs explicit_step_bound itself at
  // construction (O(N + E) times a few hundred) when an explicit integrator is checked.
  double bound_omega = 0.0;
  double bound_damping_rate = 0.0;
  // Where a free node may go (the scene's bounds, scene_bounds()): a step that moves one outside is an
  // exploding run, rolled back every iteration (and switched by `guard`), before the energy check sees it.
  Bounds bounds;
};

struct PropagationStats {
  std::uint64_t iterations = 0;          // iterations of loop 301 (block 320-335 counts as the first)
  std::uint64_t node_iterations = 0;     // sum over iterations of the nodes evaluated
  std::uint64_t spring_evaluations = 0;  // sum of spring-force evaluations (both ends counted)
  std::size_t active_nodes = 0;          // active after the last iteration
  std::size_t peak_active_nodes = 0;
  std::size_t moved_last = 0;            // nodes whose block 360 decision was YES last iteration
  std::uint32_t max_level_reached = 0;
  bool complete = false;                 // block 380 YES
  int non_finite_events = 0;
  int energy_growth_events = 0;
  int out_of_bounds_events = 0;          // steps that moved a node outside config.bounds (rolled back)
  bool switched_to_implicit = false;
  std::string last_event;                // human-readable description of the last guard event
};

class Propagator {
 public:
  // Validates the system and the configuration (throws PhysicsError naming the field and value).
  // Keeps a reference to `sys`, which must outlive the propagator. Allocates O(N) scratch once.
  Propagator(SpringSystem& sys, PropagationConfig config);

  // Block 310: the nodes of X get new positions and are held there (velocity 0, p(n-1) = p) until
  // the next displace() or release(). Restarts the propagation (levels are measured from this X).
  void displace(std::span<const std::uint32_t> nodes, std::span<const Vec3d> positions);

  // Frees the held nodes; they join the active set and relax.
  void release();

  // Starts propagation from the current state without a held set (e.g. initial velocities or
  // displacements set directly on the system): `nodes` become active at level 0.
  void activate(std::span<const std::uint32_t> nodes);

  // The system changed in place (a cut: nodes appended, springs added or retired; the same SpringSystem):
  // the propagator is as a new one on the changed system after activate(nodes): per-node scratch grown to
  // the node count, held set, active set, levels (those of nodes beyond a level cap included), guard state and
  // stats dropped, the configured integrator again. The explicit step bound of the guard is kept unless the
  // edit made a stiffer spot than the system had: when the largest block Gershgorin row of `changed` (the
  // nodes whose springs, masses or home springs the edit changed, the new ones among them) and of their
  // neighbours exceeds the largest row the bound was set against, w and c are raised by that ratio (w by its
  // square root), so a cut's light or stiff new nodes tighten the guard's envelope. The caller keeps inv_mass
  // of new nodes current.
  // O(touched + active + changed x degree), no O(N) work beyond the amortised growth of the scratch. Throws
  // PhysicsError as activate() and for a node_group configuration (one entry per node) that no longer fits.
  void restart(std::span<const std::uint32_t> nodes, std::span<const std::uint32_t> changed = {});

  // One host step: `substeps` iterations of loop 301. Returns true while propagation continues.
  bool step();
  // One iteration of loop 301 with step h.
  bool iterate(double h);

  // Net spring force on the held nodes (the restoring force the tool feels, [0056]) at the current
  // state. O(held springs).
  [[nodiscard]] Vec3d held_force() const;

  [[nodiscard]] const PropagationStats& stats() const { return stats_; }
  [[nodiscard]] const PropagationConfig& config() const { return config_; }
  [[nodiscard]] std::span<const std::uint32_t> active_nodes() const { return active_; }
  [[nodiscard]] std::span<const std::uint32_t> held_nodes() const { return held_; }
  // Every node the propagation has evaluated or may have moved since the last displace() or
  // activate() (the region it watches): a caller mirroring positions elsewhere copies these. O(1).
  [[nodiscard]] std::span<const std::uint32_t> touched_nodes() const { return touched_; }
  // Level of connectedness to X of node n as found by the propagation (kNoLevelCap if not reached).
  [[nodiscard]] std::uint32_t level(std::uint32_t n) const { return level_[n]; }
  // The explicit step bound the energy guard checks against (s; +inf when no explicit guard runs).
  [[nodiscard]] double step_bound() const { return bound_dt_; }
  void reset_stats() { stats_ = {}; }

 private:
  const ContinueRule& rule(std::uint32_t n) const;
  bool decide(std::uint32_t n, double disp, double force) const;
  void touch(std::uint32_t n);
  void forget_region();  // every touched node untouched, every level found dropped
  void add_next(std::uint32_t n, std::uint32_t from_level);
  [[nodiscard]] double discrete_correction(double h) const;  // L - H of the touched region
  [[nodiscard]] double energy_ratio(double h) const;
  void restart_energy_reference();
  void save_good_state();
  void save_good_node(std::uint32_t n);
  bool check_energy_growth(double h);  // true when it rolled back
  bool check_step(std::span<const std::uint32_t> moved);  // non-finite or outside the bounds: rolled back, true
  void rollback(std::string why);
  bool iterate_full(double h);
  bool iterate_active(double h);
  bool compute_candidates(std::span<const std::uint32_t> nodes, double h, Integrator integ);

  SpringSystem& sys_;
  PropagationConfig config_;
  Integrator integrator_;
  DampingModel damping_;
  ImplicitEuler implicit_;

  std::vector<std::uint32_t> level_;   // per node
  std::vector<std::uint8_t> held_flag_, in_next_, touched_flag_, mark_;
  std::vector<std::uint32_t> held_, active_, next_, touched_, free_, moved_;
  std::vector<std::uint32_t> levelled_;    // untouched nodes given a level (beyond a cap): reset with the region
  std::vector<std::uint32_t> bound_rows_;  // restart(): the rows of the changed nodes
  bool bulk_touch_ = false;  // displace() / activate(): touch() only marks, the region is measured after
  std::vector<Vec3d> force_, cand_x_, cand_v_, full_force_;  // local to free_ (full_force_ per node)
  double energy_ref_ = 0.0;  // L at the last reference (plus what newly touched nodes brought)
  std::uint64_t since_check_ = 0;
  bool ref_needs_correction_ = false;  // energy_ref_ holds H; L - H of the saved state is added at the first check
  double bound_omega_ = 0.0, bound_c_ = 0.0, bound_dt_ = std::numeric_limits<double>::infinity();
  double gersh_k_ = 0.0, gersh_c_ = 0.0;  // the largest Gershgorin rows (w^2, c) the bound was set against
  // The last good state of the touched region (positions, p(n-1), velocities) and the active set.
  std::vector<std::uint32_t> good_nodes_, good_active_;
  std::vector<Vec3d> good_x_, good_p_, good_v_;
  PropagationStats stats_;
};

}  // namespace hapticsim::physics
