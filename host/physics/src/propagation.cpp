#include "hapticsim/physics/propagation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::physics {
namespace {

[[noreturn]] void bad_config(const std::string& what) { throw PhysicsError("propagation config: " + what); }

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

}  // namespace

Propagator::Propagator(SpringSystem& sys, PropagationConfig config)
    : sys_(sys), config_(std::move(config)), integrator_(config_.integrator),
      damping_(default_damping(config_.integrator)), implicit_(config_.linear_solver) {
  validate(sys_, "propagator: spring system");
  const std::size_t n = sys_.node_count();
  if (!(config_.dt > 0.0) || !std::isfinite(config_.dt)) bad_config("dt = " + num(config_.dt) + ": expected a finite dt > 0 s");
  if (config_.substeps < 1 || config_.substeps > 1000000) {
    bad_config("substeps = " + std::to_string(config_.substeps) + ": expected 1 .. 1000000");
  }
  if (config_.groups.empty()) bad_config("groups is empty: expected at least one continue rule");
  if (config_.groups.size() > 256) bad_config("groups has " + std::to_string(config_.groups.size()) + " rules: expected at most 256");
  for (std::size_t g = 0; g < config_.groups.size(); ++g) {
    const ContinueRule& r = config_.groups[g];
    if (std::isnan(r.min_displacement) || std::isnan(r.min_force)) {
      bad_config("groups[" + std::to_string(g) + "]: thresholds must not be NaN (negative disables one)");
    }
  }
  if (!config_.node_group.empty()) {
    if (config_.node_group.size() != n) {
      bad_config("node_group has " + std::to_string(config_.node_group.size()) + " entries: expected " + std::to_string(n) +
                 " (one per node) or none");
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (config_.node_group[i] >= config_.groups.size()) {
        bad_config("node_group[" + std::to_string(i) + "] = " + std::to_string(config_.node_group[i]) +
                   ": expected a group index < " + std::to_string(config_.groups.size()));
      }
    }
  }
  if (config_.energy_check_interval < 0) bad_config("energy_check_interval must be >= 0");
  if (!(config_.energy_tolerance >= 0.0)) bad_config("energy_tolerance = " + num(config_.energy_tolerance) + ": expected >= 0");
  if (!(config_.bound_omega >= 0.0) || !std::isfinite(config_.bound_omega) || !(config_.bound_damping_rate >= 0.0) ||
      !std::isfinite(config_.bound_damping_rate)) {
    bad_config("bound_omega = " + num(config_.bound_omega) + ", bound_damping_rate = " + num(config_.bound_damping_rate) +
               ": expected finite values >= 0 (0: computed here)");
  }
  {
    const Bounds& b = config_.bounds;
    if (!(b.lo.x <= b.hi.x && b.lo.y <= b.hi.y && b.lo.z <= b.hi.z)) {
      bad_config("bounds (" + num(b.lo.x) + ", " + num(b.lo.y) + ", " + num(b.lo.z) + ") .. (" + num(b.hi.x) + ", " + num(b.hi.y) +
                 ", " + num(b.hi.z) + "): expected lo <= hi in every coordinate");
    }
  }
  for (std::size_t i = 0; i < n; ++i) sys_.inv_mass[i] = 1.0 / sys_.mass[i];
  if (is_explicit(integrator_) && config_.energy_check_interval > 0) {
    if (config_.bound_omega > 0.0) {
      bound_omega_ = config_.bound_omega;
      bound_c_ = config_.bound_damping_rate;
    } else {
      const StepBound b = explicit_step_bound(sys_, integrator_);
      bound_omega_ = b.omega;
      bound_c_ = b.damping_rate;
    }
    bound_dt_ = step_bound_at(integrator_, bound_omega_, bound_c_);
    gersh_k_ = gershgorin_bound(sys_, false);
    gersh_c_ = gershgorin_bound(sys_, true);
  }

  // Room for the nodes a cut appends (restart()), so that the first cuts do not copy every array.
  const std::size_t room = n + n / 8 + 256;
  level_.reserve(room);
  held_flag_.reserve(room);
  in_next_.reserve(room);
  touched_flag_.reserve(room);
  mark_.reserve(room);
  level_.assign(n, kNoLevelCap);
  held_flag_.assign(n, 0);
  in_next_.assign(n, 0);
  touched_flag_.assign(n, 0);
  mark_.assign(n, 0);
  active_.reserve(n);
  next_.reserve(n);
  touched_.reserve(n);
  free_.reserve(n);
  moved_.reserve(n);
  force_.reserve(n);
  cand_x_.reserve(n);
  cand_v_.reserve(n);
  if (config_.mode == PropagationMode::kFullMesh) full_force_.assign(n, Vec3d{});
}

const ContinueRule& Propagator::rule(std::uint32_t n) const {
  return config_.groups[config_.node_group.empty() ? 0 : config_.node_group[n]];
}

bool Propagator::decide(std::uint32_t n, double disp, double force) const {
  const ContinueRule& r = rule(n);
  if (config_.mode == PropagationMode::kActiveSet && level_[n] > r.max_level) return false;
  const bool use_d = r.min_displacement >= 0.0;
  const bool use_f = r.min_force >= 0.0;
  if (!use_d && !use_f) return true;
  return (use_d && disp > r.min_displacement) || (use_f && force > r.min_force);
}

void Propagator::touch(std::uint32_t n) {
  if (touched_flag_[n] != 0) return;
  if (bulk_touch_) {
    // displace() / activate(): restart_energy_reference() measures the whole region and saves its state next.
    touched_flag_[n] = 1;
    touched_.push_back(n);
    return;
  }
  // The node is not moving yet: what it adds to the watched region (its home spring, its kinetic
  // energy, its springs to untouched nodes) was constant until now, so it moves into the reference.
  double e = 0.5 * sys_.mass[n] * core::norm_squared(sys_.velocity[n]) +
             spring_potential(sys_.home_ks[n], core::norm(sys_.position[n] - sys_.home[n]), sys_.law, sys_.power);
  for (std::uint32_t k = sys_.adj_begin[n]; k < sys_.adj_end[n]; ++k) {
    const std::uint32_t j = sys_.adj_node[k];
    if (touched_flag_[j] != 0) continue;
    const std::uint32_t sp = sys_.adj_spring[k];
    e += spring_potential(sys_.ks[sp], core::norm(sys_.position[j] - sys_.position[n]) - sys_.rest[sp], sys_.law,
                          sys_.power);
  }
  energy_ref_ += e;
  touched_flag_[n] = 1;
  touched_.push_back(n);
  save_good_node(n);  // untouched nodes do not move: its state now is its state at the last good check
}

void Propagator::add_next(std::uint32_t n, std::uint32_t lvl) {
  if (held_flag_[n] != 0) return;
  const std::uint32_t cap = rule(n).max_level;
  if (lvl < level_[n]) {
    if (level_[n] == kNoLevelCap && lvl > cap) levelled_.push_back(n);  // a level on a node never touched
    level_[n] = lvl;
  }
  if (level_[n] > cap) return;  // beyond the cap: never evaluated, never moved
  if (in_next_[n] == 0) {
    in_next_[n] = 1;
    next_.push_back(n);
    touch(n);
  }
}

void Propagator::restart_energy_reference() {
  energy_ref_ = region_energy(sys_, touched_, mark_);
  ref_needs_correction_ = integrator_ == Integrator::kSymplecticEuler || integrator_ == Integrator::kVelocityVerlet;
  since_check_ = 0;
  save_good_state();
}

void Propagator::save_good_state() {
  good_nodes_.clear();
  good_x_.clear();
  good_p_.clear();
  good_v_.clear();
  for (const std::uint32_t n : touched_) save_good_node(n);
  good_active_.assign(active_.begin(), active_.end());
}

void Propagator::save_good_node(std::uint32_t n) {
  good_nodes_.push_back(n);
  good_x_.push_back(sys_.position[n]);
  good_p_.push_back(sys_.prev_position[n]);
  good_v_.push_back(sys_.velocity[n]);
}

// L - H over the touched free nodes (stability.hpp): symplectic Euler (h/2) v.F_el - (h/4) v'C v (the
// damping force is F - F_el); velocity Verlet -(h^2/8) |F_el|^2 / m; zero for the others.
double Propagator::discrete_correction(double h) const {
  double c = 0.0;
  if (integrator_ == Integrator::kSymplecticEuler) {
    for (const std::uint32_t n : touched_) {
      const Vec3d v = sys_.velocity[n];
      if (held_flag_[n] != 0 || v == Vec3d{}) continue;
      const Vec3d fe = elastic_node_force(sys_, n);
      const Vec3d fd = node_force(sys_, n, h, damping_) - fe;
      c += core::dot(v, fe * (0.5 * h) + fd * (0.25 * h));
    }
  } else if (integrator_ == Integrator::kVelocityVerlet) {
    for (const std::uint32_t n : touched_) {
      if (held_flag_[n] != 0) continue;
      c -= 0.125 * h * h * core::norm_squared(elastic_node_force(sys_, n)) * sys_.inv_mass[n];
    }
  }
  return c;
}

double Propagator::energy_ratio(double h) const {
  if (!is_explicit(integrator_)) return 1.0;
  if (!(h < bound_dt_)) return 0.0;
  return energy_ratio_floor(integrator_, bound_omega_, bound_c_, h);
}

void Propagator::displace(std::span<const std::uint32_t> nodes, std::span<const Vec3d> positions) {
  const std::size_t n = sys_.node_count();
  if (nodes.size() != positions.size()) {
    throw PhysicsError("displace: " + std::to_string(nodes.size()) + " nodes but " + std::to_string(positions.size()) +
                       " positions: expected one position per node");
  }
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k] >= n) {
      throw PhysicsError("displace: nodes[" + std::to_string(k) + "] = " + std::to_string(nodes[k]) +
                         ": expected a node index < " + std::to_string(n));
    }
    if (!core::is_finite(positions[k])) {
      throw PhysicsError("displace: positions[" + std::to_string(k) + "] is not finite: expected finite coordinates");
    }
  }
  forget_region();
  for (const std::uint32_t h : held_) held_flag_[h] = 0;
  std::vector<std::uint32_t> old_held;
  old_held.swap(held_);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const std::uint32_t x = nodes[k];
    sys_.position[x] = positions[k];
    sys_.prev_position[x] = positions[k];  // [0052]: static in the block 310 position
    sys_.velocity[x] = Vec3d{};
    if (held_flag_[x] == 0) held_.push_back(x);
    held_flag_[x] = 1;
    level_[x] = 0;
  }
  bulk_touch_ = true;
  for (const std::uint32_t x : held_) touch(x);

  next_.clear();
  if (config_.mode == PropagationMode::kFullMesh) {
    for (std::uint32_t i = 0; i < n; ++i) {
      if (held_flag_[i] == 0) next_.push_back(i);
    }
    for (const std::uint32_t i : next_) touch(i);
  } else {
    // Still-moving nodes stay active (they get levels from the new X as the front reaches them);
    // previously held nodes are free now; then Y = X + level-one nodes of X (block 320).
    for (const std::uint32_t a : active_) add_next(a, kNoLevelCap);
    for (const std::uint32_t h : old_held) add_next(h, kNoLevelCap);
    for (const std::uint32_t x : held_) {
      for (std::uint32_t k = sys_.adj_begin[x]; k < sys_.adj_end[x]; ++k) add_next(sys_.adj_node[k], 1);
    }
    for (const std::uint32_t i : next_) in_next_[i] = 0;
  }
  bulk_touch_ = false;
  active_.swap(next_);
  restart_energy_reference();
  stats_.complete = active_.empty();
  stats_.active_nodes = active_.size();
}

void Propagator::release() {
  next_.clear();
  for (const std::uint32_t a : active_) {
    in_next_[a] = 1;
    next_.push_back(a);
  }
  for (const std::uint32_t h : held_) {
    held_flag_[h] = 0;
    level_[h] = 0;
    if (in_next_[h] == 0) {
      in_next_[h] = 1;
      next_.push_back(h);
    }
  }
  for (const std::uint32_t i : next_) in_next_[i] = 0;
  held_.clear();
  active_.swap(next_);
  restart_energy_reference();
  stats_.complete = active_.empty();
}

void Propagator::activate(std::span<const std::uint32_t> nodes) {
  const std::size_t n = sys_.node_count();
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k] >= n) {
      throw PhysicsError("activate: nodes[" + std::to_string(k) + "] = " + std::to_string(nodes[k]) +
                         ": expected a node index < " + std::to_string(n));
    }
  }
  forget_region();
  bulk_touch_ = true;
  for (const std::uint32_t h : held_) touch(h);
  next_.clear();
  if (config_.mode == PropagationMode::kFullMesh) {
    for (std::uint32_t i = 0; i < n; ++i) {
      if (held_flag_[i] == 0) next_.push_back(i);
    }
    for (const std::uint32_t i : next_) touch(i);
  } else {
    for (const std::uint32_t a : active_) add_next(a, kNoLevelCap);
    for (const std::uint32_t a : nodes) add_next(a, 0);
    for (const std::uint32_t i : next_) in_next_[i] = 0;
  }
  bulk_touch_ = false;
  active_.swap(next_);
  restart_energy_reference();
  stats_.complete = active_.empty();
  stats_.active_nodes = active_.size();
}

void Propagator::restart(std::span<const std::uint32_t> nodes, std::span<const std::uint32_t> changed) {
  const std::size_t n = sys_.node_count();
  if (!config_.node_group.empty() && config_.node_group.size() != n) {
    bad_config("node_group has " + std::to_string(config_.node_group.size()) + " entries after a topology change: expected " +
               std::to_string(n));
  }
  for (const std::uint32_t a : active_) level_[a] = kNoLevelCap;
  for (const std::uint32_t h : held_) {
    held_flag_[h] = 0;
    level_[h] = kNoLevelCap;
  }
  forget_region();
  active_.clear();
  held_.clear();
  level_.resize(n, kNoLevelCap);
  held_flag_.resize(n, 0);
  in_next_.resize(n, 0);
  touched_flag_.resize(n, 0);
  mark_.resize(n, 0);
  if (config_.mode == PropagationMode::kFullMesh) full_force_.resize(n, Vec3d{});
  integrator_ = config_.integrator;
  damping_ = default_damping(integrator_);
  stats_ = {};
  if (is_explicit(integrator_) && config_.energy_check_interval > 0 && !changed.empty()) {
    // The rows of the changed nodes and of their neighbours (whose rows hold the changed springs and masses).
    bound_rows_.clear();
    for (const std::uint32_t c : changed) {
      if (c >= n) continue;
      bound_rows_.push_back(c);
      for (std::uint32_t k = sys_.adj_begin[c]; k < sys_.adj_end[c]; ++k) bound_rows_.push_back(sys_.adj_node[k]);
    }
    const double gk = gershgorin_rows(sys_, bound_rows_, false), gc = gershgorin_rows(sys_, bound_rows_, true);
    bool raised = false;
    if (gk > gersh_k_) {
      bound_omega_ *= gersh_k_ > 0.0 ? std::sqrt(gk / gersh_k_) : 1.0;
      bound_omega_ = std::max(bound_omega_, gersh_k_ > 0.0 ? 0.0 : std::sqrt(gk));
      gersh_k_ = gk;
      raised = true;
    }
    if (gc > gersh_c_) {
      bound_c_ = gersh_c_ > 0.0 ? bound_c_ * gc / gersh_c_ : std::max(bound_c_, gc);
      gersh_c_ = gc;
      raised = true;
    }
    if (raised) bound_dt_ = step_bound_at(integrator_, bound_omega_, bound_c_);
  }
  activate(nodes);
}

void Propagator::forget_region() {
  for (const std::uint32_t t : touched_) {
    level_[t] = kNoLevelCap;
    touched_flag_[t] = 0;
  }
  for (const std::uint32_t v : levelled_)
    if (v < level_.size()) level_[v] = kNoLevelCap;
  touched_.clear();
  levelled_.clear();
}

bool Propagator::step() {
  const double h = config_.dt / config_.substeps;
  bool running = true;
  for (int s = 0; s < config_.substeps && running; ++s) running = iterate(h);
  return running;
}

bool Propagator::iterate(double h) {
  if (active_.empty()) {
    stats_.complete = true;
    stats_.active_nodes = 0;
    return false;
  }
  return config_.mode == PropagationMode::kFullMesh ? iterate_full(h) : iterate_active(h);
}

bool Propagator::compute_candidates(std::span<const std::uint32_t> nodes, double h, Integrator integ) {
  const std::size_t nf = nodes.size();
  force_.resize(nf);
  cand_x_.resize(nf);
  cand_v_.resize(nf);
  if (integ == Integrator::kImplicitEuler) {
    if (!implicit_.solve(sys_, nodes, h, damping_)) return false;
    std::copy(implicit_.force().begin(), implicit_.force().end(), force_.begin());
    std::copy(implicit_.new_position().begin(), implicit_.new_position().end(), cand_x_.begin());
    std::copy(implicit_.new_velocity().begin(), implicit_.new_velocity().end(), cand_v_.begin());
    return true;
  }
  if (config_.mode == PropagationMode::kFullMesh) {
    all_forces(sys_, h, damping_, full_force_);
    for (std::size_t k = 0; k < nf; ++k) force_[k] = full_force_[nodes[k]];
  } else {
    for (std::size_t k = 0; k < nf; ++k) force_[k] = node_force(sys_, nodes[k], h, damping_);
  }
  for (std::size_t k = 0; k < nf; ++k) {
    const std::uint32_t n = nodes[k];
    const Vec3d a = force_[k] * sys_.inv_mass[n];
    const Vec3d x = sys_.position[n];
    const Vec3d v = sys_.velocity[n];
    switch (integ) {
      case Integrator::kPatentEq3:  // equation (3) of [0057]
        cand_x_[k] = x + v * h + a * (0.5 * h * h);
        cand_v_[k] = v + a * h;
        break;
      case Integrator::kSymplecticEuler:
        cand_v_[k] = v + a * h;
        cand_x_[k] = x + cand_v_[k] * h;
        break;
      case Integrator::kVelocityVerlet:  // opening kick and drift; the closing kick follows the move
        cand_v_[k] = v + a * (0.5 * h);
        cand_x_[k] = x + cand_v_[k] * h;
        break;
      case Integrator::kImplicitEuler:
        break;
    }
  }
  return true;
}

void Propagator::rollback(std::string why) {
  for (std::size_t k = 0; k < good_nodes_.size(); ++k) {
    const std::uint32_t n = good_nodes_[k];
    sys_.position[n] = good_x_[k];
    sys_.prev_position[n] = good_p_[k];
    sys_.velocity[n] = good_v_[k];
  }
  active_.assign(good_active_.begin(), good_active_.end());
  stats_.last_event = std::move(why) + "; rolled back to the last good state";
  if (config_.guard == GuardAction::kSwitchToImplicit && integrator_ != Integrator::kImplicitEuler) {
    integrator_ = Integrator::kImplicitEuler;
    damping_ = default_damping(integrator_);
    stats_.switched_to_implicit = true;
    stats_.last_event += "; switched to implicit_euler";
  }
  restart_energy_reference();
  stats_.active_nodes = active_.size();
}

bool Propagator::iterate_active(double h) {
  free_.assign(active_.begin(), active_.end());
  std::uint64_t springs = 0;
  for (const std::uint32_t n : free_) springs += sys_.degree(n) + 1u;
  stats_.node_iterations += free_.size();
  stats_.spring_evaluations += integrator_ == Integrator::kVelocityVerlet ? 2 * springs : springs;
  ++stats_.iterations;

  if (!compute_candidates(free_, h, integrator_)) {
    ++stats_.non_finite_events;
    rollback("implicit solve failed or was not finite; propagation stopped");
    for (const std::uint32_t n : active_) sys_.velocity[n] = Vec3d{};
    active_.clear();
    stats_.complete = true;
    stats_.active_nodes = 0;
    return false;
  }

  // Blocks 360 and 370.
  moved_.clear();
  for (std::size_t k = 0; k < free_.size(); ++k) {
    const std::uint32_t n = free_[k];
    const double disp = core::norm(cand_x_[k] - sys_.position[n]);
    sys_.prev_position[n] = sys_.position[n];
    if (decide(n, disp, core::norm(force_[k]))) {
      sys_.position[n] = cand_x_[k];
      sys_.velocity[n] = cand_v_[k];
      moved_.push_back(n);
    } else {
      sys_.velocity[n] = Vec3d{};
    }
  }
  if (check_step(moved_)) {
    moved_.clear();
    return true;  // continues from the restored state
  }

  // The next wavefront: the nodes that moved and their level-one neighbours.
  next_.clear();
  std::uint32_t max_level = stats_.max_level_reached;
  for (const std::uint32_t n : moved_) {
    add_next(n, level_[n]);
    max_level = std::max(max_level, level_[n]);
    const std::uint32_t lv = level_[n] == kNoLevelCap ? kNoLevelCap : level_[n] + 1;
    for (std::uint32_t k = sys_.adj_begin[n]; k < sys_.adj_end[n]; ++k) add_next(sys_.adj_node[k], lv);
  }
  if (integrator_ == Integrator::kVelocityVerlet) {
    // Closing kick at the new positions, after every move of this iteration. It is due for every node
    // whose force changed: the moved nodes and the neighbours the front reaches next (in full-mesh
    // mode they get it too, so this keeps both modes the same).
    force_.resize(next_.size());
    for (std::size_t k = 0; k < next_.size(); ++k) force_[k] = node_force(sys_, next_[k], h, damping_);
    for (std::size_t k = 0; k < next_.size(); ++k) {
      Vec3d& v = sys_.velocity[next_[k]];
      v += force_[k] * (0.5 * h * sys_.inv_mass[next_[k]]);
      if (!core::is_finite(v)) {
        v = Vec3d{};
        ++stats_.non_finite_events;
        stats_.last_event = "non-finite velocity in the closing kick; zeroed";
      }
    }
    // With velocity damping a kicked node pulls on its neighbours at the next force evaluation, so
    // they join the front too (Verlet's front advances up to two levels per iteration).
    const std::size_t kicked = next_.size();
    for (std::size_t k = 0; k < kicked; ++k) {
      const std::uint32_t n = next_[k];
      if (sys_.velocity[n] == Vec3d{}) continue;
      const std::uint32_t lv = level_[n] == kNoLevelCap ? kNoLevelCap : level_[n] + 1;
      for (std::uint32_t j = sys_.adj_begin[n]; j < sys_.adj_end[n]; ++j) add_next(sys_.adj_node[j], lv);
    }
  }
  for (const std::uint32_t i : next_) in_next_[i] = 0;
  active_.swap(next_);
  stats_.max_level_reached = max_level;
  stats_.moved_last = moved_.size();
  stats_.active_nodes = active_.size();
  stats_.peak_active_nodes = std::max(stats_.peak_active_nodes, active_.size());

  if (check_energy_growth(h)) return true;  // continues from the restored state
  // Block 380: complete when the decision was NO for every node.
  stats_.complete = moved_.empty();
  if (stats_.complete) {
    active_.clear();
    stats_.active_nodes = 0;
  }
  return !stats_.complete;
}

// Every iteration, over the nodes it moved: a non-finite position or velocity, or a position outside the
// configured bounds, is a step that exploded; the region goes back to its last good state (whatever the guard
// policy: nothing exploded is ever left in the system). O(moved).
bool Propagator::check_step(std::span<const std::uint32_t> moved) {
  for (const std::uint32_t n : moved) {
    const Vec3d& x = sys_.position[n];
    if (!core::is_finite(x) || !core::is_finite(sys_.velocity[n])) {
      ++stats_.non_finite_events;
      rollback("non-finite position or velocity at node " + std::to_string(n));
      return true;
    }
    if (!config_.bounds.contains(x)) {
      ++stats_.out_of_bounds_events;
      const Bounds& b = config_.bounds;
      rollback("node " + std::to_string(n) + " at (" + num(x.x) + ", " + num(x.y) + ", " + num(x.z) + ") m left the bounds (" +
               num(b.lo.x) + ", " + num(b.lo.y) + ", " + num(b.lo.z) + ") .. (" + num(b.hi.x) + ", " + num(b.hi.y) + ", " +
               num(b.hi.z) + ") m: the run exploded");
      return true;
    }
  }
  return false;
}

// Energy growth without input is the signature of an unstable step (propagation.hpp, "Run-time
// guards"): the discrete energy against its reference, the plain energy against the envelope a stable
// run stays in. A passing check records the good state; a failing one counts and (by the guard
// policy) rolls back to the last good state.
bool Propagator::check_energy_growth(double h) {
  if (config_.energy_check_interval <= 0) return false;
  const double ratio = energy_ratio(h);
  const bool beyond = !(ratio > 0.0);
  if (!beyond && ++since_check_ < static_cast<std::uint64_t>(config_.energy_check_interval)) return false;
  since_check_ = 0;
  if (ref_needs_correction_) {
    // The reference state is the saved one: evaluate L - H there.
    for (std::size_t k = 0; k < good_nodes_.size(); ++k) {
      const std::uint32_t n = good_nodes_[k];
      std::swap(sys_.position[n], good_x_[k]);
      std::swap(sys_.velocity[n], good_v_[k]);
    }
    energy_ref_ += discrete_correction(h);
    for (std::size_t k = 0; k < good_nodes_.size(); ++k) {
      const std::uint32_t n = good_nodes_[k];
      std::swap(sys_.position[n], good_x_[k]);
      std::swap(sys_.velocity[n], good_v_[k]);
    }
    ref_needs_correction_ = false;
  }
  const double plain = region_energy(sys_, touched_, mark_);
  const double discrete = plain + discrete_correction(h);
  const double allowed = energy_ref_ + config_.energy_tolerance * std::fabs(energy_ref_);
  const double envelope = beyond ? energy_ref_ : allowed / ratio;
  constexpr double kFloor = 1e-18;  // J: below this nothing is measured
  const bool grew = discrete > allowed + kFloor;
  const bool outside = plain > envelope + kFloor;
  if (!grew && !outside) {
    save_good_state();
    return false;
  }
  ++stats_.energy_growth_events;
  stats_.last_event = grew ? "energy grew without input: discrete energy " + num(discrete) + " J over the reference " + num(energy_ref_) + " J"
                           : "energy " + num(plain) + " J above what a stable step reaches from " + num(energy_ref_) + " J (" + num(envelope) +
                                 " J" + (beyond ? ", the step is beyond the explicit bound" : "") + ")";
  if (config_.guard != GuardAction::kSwitchToImplicit) return false;
  rollback(stats_.last_event);
  return true;
}

bool Propagator::iterate_full(double h) {
  free_.assign(active_.begin(), active_.end());  // every free node
  ++stats_.iterations;
  stats_.node_iterations += free_.size();
  const std::uint64_t springs = sys_.spring_count() * 2 + sys_.node_count();
  stats_.spring_evaluations += integrator_ == Integrator::kVelocityVerlet ? 2 * springs : springs;
  if (!compute_candidates(free_, h, integrator_)) {
    ++stats_.non_finite_events;
    rollback("implicit solve failed or was not finite; propagation stopped");
    for (const std::uint32_t n : free_) sys_.velocity[n] = Vec3d{};
    stats_.complete = true;
    return false;
  }
  bool any = false;
  for (std::size_t k = 0; k < free_.size(); ++k) {
    const std::uint32_t n = free_[k];
    any = any || decide(n, core::norm(cand_x_[k] - sys_.position[n]), core::norm(force_[k]));
    sys_.prev_position[n] = sys_.position[n];
    sys_.position[n] = cand_x_[k];
    sys_.velocity[n] = cand_v_[k];
  }
  if (integrator_ == Integrator::kVelocityVerlet) {
    all_forces(sys_, h, damping_, full_force_);
    for (const std::uint32_t n : free_) sys_.velocity[n] += full_force_[n] * (0.5 * h * sys_.inv_mass[n]);
  }
  if (check_step(free_)) return true;
  stats_.moved_last = any ? free_.size() : 0;
  stats_.active_nodes = free_.size();
  stats_.peak_active_nodes = std::max(stats_.peak_active_nodes, free_.size());
  if (check_energy_growth(h)) return true;
  stats_.complete = !any;
  return any;
}

Vec3d Propagator::held_force() const {
  const double h = config_.dt / config_.substeps;
  Vec3d f{};
  for (const std::uint32_t x : held_) f += node_force(sys_, x, h, damping_);
  return f;
}

}  // namespace hapticsim::physics
