// Method 600 (Fig. 17, [0090]-[0107]) on the patch, for the three interaction techniques:
//   sticky node  ([0087], [0090]-[0098]): one face node is made to coincide with the tool point;
//   shrink face  ([0088], [0099]):        all three face nodes are sticky;
//   push face    ([0089], [0100]-[0101]): the face nodes go to the desired push face locations, so
//                                         the tool point touches the face without penetrating it.
// One call is one board tick: block 605 takes the contact particulars (face and intersection
// weights from face tracking, the tool point), 610 selects the constrained nodes, then up to
// `max_iterations` times: 620 force with the node(s) assumed at the target, 630/635 the inverted
// force turned into a displacement, 640 propagation with the constrained nodes held, 650 the
// force, 645 the convergence test.
//
// Block 630, read for stability. The patent applies the inverted target force -F(target) to the
// node and moves it by equation (3). Taken literally the move does not vanish when the node arrives
// (-F(target) is not zero there), so we also count the node's own spring force F(x): the node is
// moved by the displacement its own stiffness K gives under both,
//     delta = omega * K^-1 (F(x) - F(target)),
// which is zero exactly at the target (the fixed point of the patent's loop) and, for linear
// (zero-rest-length) springs, exactly omega * (target - x): the node approaches its target monotonically for any
// stiffness and any mass, with no oscillation, divergence or float overflow. A step that would not
// bring the node closer (indefinite K, strongly non-linear springs) is replaced by a straight move
// of omega times the remaining distance, so every iteration gets closer ([0097]) and none
// overshoots. `limit_step = false` keeps the literal h = dt^2 / (2m) of equation (3),
// delta = h (F(x) - F(target)); tests use it to show the instability the limit removes.
//
// Cost per iteration: O(degree) per constrained node for 620-635, plus the propagation
// (O(sum of degrees) per pass), plus O(degree) for 650. No allocation.
#pragma once

#include <cmath>

#include "core/features.hpp"
#include "core/haptic_force.hpp"
#include "core/inlining.hpp"
#include "core/line_triangle.hpp"
#include "core/patch.hpp"
#include "core/patch_relaxation.hpp"
#include "core/push_face.hpp"
#include "core/scalar.hpp"
#include "core/status.hpp"

namespace hapticsim::core {

enum class Technique : unsigned char { kStickyNode = 0, kShrinkFace = 1, kPushFace = 2 };

enum class FeedbackSource : unsigned char {
  kNetSpringForce = 0,     // [0095], claims 45-46: edge springs and home spring on the contacted node
  kReturnHalfSprings = 1,  // [0130] last bullet, claims 40-44: the return half-springs only
};

enum class Propagation : unsigned char {
  kFullLoop = 0,            // block 640 runs to its threshold every iteration ([0093])
  kOnePassPerIteration = 1, // [0130] first bullet: one pass per iteration, one more level each time
  // [0130] one pass per iteration, the passes' depths in the ruler order 1, 2, 1, 3, 1, 2, 1, 4, ... (pass k,
  // counted from 1 since the held set was taken, moves the levels <= 1 + (trailing zero bits of k), capped at
  // the deepest level). The held nodes' feedback force depends on their level-one neighbours only, so under a
  // per-tick node budget the inner levels get the updates: level one moves every other pass, level l once in
  // 2^(l-1) passes. Still Gauss-Seidel on the same SPD linearisation, visiting every node at least once in
  // 2^(max level - 1) passes, so it converges to the same equilibrium (tested); a pass only settles the patch
  // when it reached the deepest level. fw_report.py prints its force error against a converged solve.
  kInnerFirst = 2,
};

// Block 650's combination of the held nodes' forces that suits each technique. Shrink face ([0099]): the
// unweighted average of the three sticky nodes, which is what the host's full-mesh reference and the emulator
// render, so all three agree. Push face ([0101]): weights b_i / sum b_j^2 by the intersection point, continuous
// across edges. Sticky node holds one node, where both are the same.
constexpr ForceCombine default_combine(Technique t) {
  return t == Technique::kShrinkFace ? ForceCombine::kAverage : ForceCombine::kBarycentric;
}

template <typename T>
struct TechniqueParams {
  Technique technique = Technique::kStickyNode;
  ForceCombine combine = ForceCombine::kBarycentric;
  FeedbackSource feedback = FeedbackSource::kNetSpringForce;
  bool return_feedback_with_home = true;  // claim 44: the home spring counts in return feedback
  Propagation propagation = Propagation::kFullLoop;
  int max_iterations = 50;                // method 600 iterations per call
  // Bounded work per tick (0 = unbounded): block 640 moves at most this many free nodes per call. A pass
  // cut short continues where it stopped on the next tick (the patch is warm-started by construction: its
  // positions persist), so at 10 kHz the solve converges over ticks; fw_report.py prints the force error
  // of a bounded configuration against a converged solve next to its cost.
  int node_budget = 0;
  T tolerance = T(1e-6);                  // block 645: constrained nodes within this of their targets (m)
  bool limit_step = true;                 // see the file comment
  // Block 635 places each constrained node exactly at its target instead of taking the block-Newton step
  // towards it (see move_held_node). Off by default (the patent's iteration as the file comment reads it).
  bool snap_held = false;
  T omega = T(1);                         // fraction of the block 630 Newton step, in (0, 1]
  T dt = T(1e-4);                         // tick (s): equation (3) step when !limit_step; damping
  bool damping_in_feedback = false;       // equation (1) damping over one tick in the block 650 force
  RelaxParams<T> relax{};
  T friction_v_eps = T(1e-3);             // m/s, friction regularisation
  T select_hysteresis = T(0);             // sticky node re-selection: switch only when clearly nearer
  T cut_feedback_scale = T(0.5);          // [0112]: feedback scale once cutting starts
  // Block 655 ([0095]): the normal component of the spring force along the contact face's outward home normal
  // (the default), or the whole net spring force (ForceRendering::kVector); friction and the cut's scale apply to
  // either. Both policies of method 600 render it the same way.
  ForceRendering rendering = ForceRendering::kNormal;
};

template <typename T>
constexpr Status validate(const TechniqueParams<T>& p) {
  const bool ok = static_cast<unsigned>(p.propagation) <= static_cast<unsigned>(Propagation::kInnerFirst) &&
                  static_cast<unsigned>(p.rendering) <= static_cast<unsigned>(ForceRendering::kVector) &&
                  p.max_iterations >= 1 && p.node_budget >= 0 && p.tolerance >= T(0) && p.omega > T(0) && p.omega <= T(1) &&
                  p.dt > T(0) && p.relax.omega > T(0) && p.relax.omega <= T(1) && p.relax.max_passes >= 1 &&
                  p.relax.stop_displacement >= T(0) && p.friction_v_eps > T(0) && p.select_hysteresis >= T(0) &&
                  p.cut_feedback_scale >= T(0);
  return ok ? Status{} : Status{StatusCode::kBadValue, Field::kTechniqueParams, -1};
}

// The sticky node's lean configuration: one method-600 iteration per tick, block 635 by snap_held, block 640 one
// Propagation::kInnerFirst pass spread over ticks under a node budget with the lean Hooke node step, block 650 the
// net spring force of the forward springs and the home spring ([0095], claims 45-46) without equation (1)
// damping, rendered as TechniqueParams::rendering says (either rendering is lean). The boards run it (fw::PatchContactEngine); lean_sticky_applies() says whether a parameter set is it.
template <typename T>
constexpr bool lean_sticky_applies(const TechniqueParams<T>& p) {
  return p.technique == Technique::kStickyNode && p.propagation == Propagation::kInnerFirst &&
         p.max_iterations == 1 && p.node_budget > 0 && p.snap_held && p.relax.lean && !p.relax.mass_step &&
         !p.damping_in_feedback && p.feedback == FeedbackSource::kNetSpringForce;
}

// The default parameters turned into the lean configuration with `node_budget` free-node updates per tick.
template <typename T>
constexpr TechniqueParams<T> lean_sticky_params(int node_budget) {
  TechniqueParams<T> p{};
  p.propagation = Propagation::kInnerFirst;
  p.max_iterations = 1;
  p.node_budget = node_budget;
  p.snap_held = true;
  p.relax.lean = true;
  return p;
}

// Compile-time policy of method 600's one body (detail::method600_tick), the way one solver source is built
// into its wide and narrow variants. `validate`: validate(prm) on every call. `lean`: the lean sticky
// configuration is a precondition, so the instantiation leaves out what that configuration never runs (the
// technique dispatch, the iteration and constrained-node loops, the full loop, block 635's Newton step, block
// 650's combination, damping and cut) and reports only LeanStickyForce instead of the zero-filled ContactOutput.
struct TickPolicy {
  bool validate = true;
  bool lean = false;
};
inline constexpr TickPolicy kCheckedTick{true, false};
inline constexpr TickPolicy kValidatedTick{false, false};
inline constexpr TickPolicy kLeanStickyTick{false, true};

template <typename T>
struct LeanStickyForce {
  Vec3<T> force{};  // blocks 650/655: the rendered spring force on the sticky node plus the face's friction (N)
  T normal{};       // the spring force's signed component along the contact face's outward home normal (N)
};

// What block 605 receives.
template <typename T>
struct ContactInput {
  int face = -1;              // current contact face (patch index)
  T bary[3]{};                // weights of the tool-mesh intersection point on that face
  Vec3<T> tool_point{};
  Vec3<T> tool_velocity{};    // for friction
  bool cutting_tool = false;
  T cut_threshold = T(0);
};

template <typename T>
struct ContactOutput {
  Status status{};
  Vec3<T> force{};            // on the tool: rendered spring force + friction, scaled while cutting (N)
  Vec3<T> spring_force{};     // block 650 combined spring force (N)
  Vec3<T> friction{};
  Vec3<T> unit_normal{};      // outward normal of the contact face at home positions
  T normal = T(0);            // signed normal component of spring_force (N), > 0 pushes the tool out
  int iterations = 0;
  int passes = 0;
  T max_target_distance = T(0);
  bool converged = false;
  bool constrained_changed = false;  // re-selection or face change freed/added constrained nodes
  bool cut = false;
};

template <typename T, int MaxNodes>
struct ContactState {
  int face = -1;
  int held_count = 0;
  int held[3]{-1, -1, -1};
  Vec3<T> target[3]{};
  bool held_mask[MaxNodes]{};
  signed char level[MaxNodes]{};
  int frontier = 0;  // one-pass variants: deepest level of the pass in progress (kOnePassPerIteration: so far)
  unsigned pass_seq = 0;  // kInnerFirst: passes started since the held set was taken
  bool deep_settled = false;  // one-pass variants: the last deepest pass settled and nothing moved since
  // Block 640's node order (compute_order), cached when the held set changes: free nodes by level.
  int order[MaxNodes]{};
  int level_end[MaxNodes + 1]{};
  int order_count = 0;
  int max_level = 0;
  int cursor = 0;         // node_budget: where the interrupted pass continues
  int pass_limit = 0;     // node_budget: end of the pass in progress (its frontier prefix)
  bool pass_open = false; // node_budget: a pass is in progress
  // node_budget: largest squared move so far in the pass in progress (its square root is taken once, when the
  // pass completes, not on every tick of it).
  T pass_max2{};
  bool lengths_committed = false;  // prev_length holds the previous tick's lengths (damping in feedback)
  // Block 650's outward normal of the contact face on home positions, cached for face `normal_face` (-1:
  // none): home positions only change with a new patch, and every swap releases the state (a caller that
  // edits p.home of a running patch in place must release() it too).
  int normal_face = -1;
  Vec3<T> unit_normal{};

  // Contact ended or the face changed: every constrained node moves freely again ([0106]-[0107]).
  void release() {
    for (int i = 0; i < MaxNodes; ++i) held_mask[i] = false;
    held_count = 0;
    held[0] = held[1] = held[2] = -1;
    face = -1;
    frontier = 0;
    pass_seq = 0;
    deep_settled = false;
    order_count = 0;
    max_level = 0;
    cursor = 0;
    pass_limit = 0;
    pass_open = false;
    pass_max2 = T(0);
    normal_face = -1;
  }
  bool holds(int i) const { return i >= 0 && i < MaxNodes && held_mask[i]; }
};

namespace detail {

// Number of trailing zero bits of k > 0 (the ruler sequence of kInnerFirst), portable and constexpr.
constexpr int trailing_zeros(unsigned k) {
  int n = 0;
  while (k != 0u && (k & 1u) == 0u) {
    k >>= 1u;
    ++n;
  }
  return n;
}

// Block 610 for the sticky node: the face node nearest the intersection point, measured on the
// undeformed face ([0090], [0108]); the current sticky node sits on the tool point, so distances
// on current positions would never let it change ([0104]).
template <class P>
inline int select_sticky(const P& p, const int (&fn)[3], const typename P::Scalar (&bary)[3], int current,
                         typename P::Scalar hysteresis) {
  using T = typename P::Scalar;
  const Vec3<T> x = p.home[fn[0]] * bary[0] + p.home[fn[1]] * bary[1] + p.home[fn[2]] * bary[2];
  // Squared distances: the same order without three square roots per tick (the hysteresis factor squared).
  int best = 0;
  T best_d = norm_squared(p.home[fn[0]] - x);
  T cur_d = T(-1);
  for (int k = 0; k < 3; ++k) {
    const T d = norm_squared(p.home[fn[k]] - x);
    if (fn[k] == current) cur_d = d;
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  const T h = T(1) + hysteresis;
  if (cur_d >= T(0) && cur_d <= best_d * (h * h)) return current;
  return fn[best];
}

// Blocks 620-635 for constrained node i; returns its distance to the target afterwards. kSnap: snap_held is a
// precondition and the target is finite (the lean policy), so only the snap is compiled.
template <bool kSnap = false, class P>
inline typename P::Scalar move_held_node(P& p, int i, const Vec3<typename P::Scalar>& target,
                                         const TechniqueParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  if constexpr (kSnap) {
    p.pos[i] = target;
    return T(0);
  }
  if (prm.snap_held) {
    // [0087]: the sticky node is "made to coincide" with the tool point (push face, shrink face: the node with
    // its desired location). For Hooke springs of zero rest length the block-Newton step below is exactly
    // omega (target - x), for springs with rest lengths it is close to it, and its own fallback is
    // omega (target - x); with omega = 1 every path ends at the target, which this gives for one store instead
    // of two walks over the node's springs and a 3x3 solve. A held node is a boundary condition of block 640,
    // never integrated, so placing it cannot make anything unstable: the free nodes around it then relax with
    // their own safe steps (core/patch_relaxation.hpp). Only taken for a finite target.
    if (is_finite(target)) {
      p.pos[i] = target;
      return T(0);
    }
  }
  const Vec3<T> x = p.pos[i];
  const Vec3<T> to_target = target - x;
  const T dist = norm(to_target);
  if (!(dist > T(0))) return T(0);
  // Block 620 (the force with the node at its target) and F(x), K(x) in one walk at x.
  const NodeTerms<T> at_x = node_terms(p, i, x);
  const Vec3<T> df = at_x.force - static_net_force(p, i, target);
  Vec3<T> d;
  if (prm.limit_step) {
    bool ok = solve_spd3(at_x.stiffness, df, d);
    if (ok) {
      d *= prm.omega;
      const T nd = norm(d);
      ok = is_finite(d) && norm(to_target - d) < dist;
      if (ok && nd > dist) d *= dist / nd;
    }
    if (!ok) d = to_target * prm.omega;
  } else {
    d = df * (prm.dt * prm.dt / (T(2) * p.mass[i]));  // literal equation (3)
  }
  p.pos[i] += d;  // block 635
  return norm(target - p.pos[i]);
}

// The desired push face locations for this iteration ([0100], [0104]: they follow the mesh).
// The three face nodes take one joint block-Newton step of their own springs under the constraint
// "the face point with the intersection weights b is at the tool point p":
//     minimise sum_i (1/2 d_i^T K_i d_i - F_i^T d_i)  subject to  sum_i b_i (x_i + d_i) = p,
//     d_i = K_i^-1 (F_i + b_i L),   (sum_i b_i^2 K_i^-1) L = (p - X) - sum_i b_i K_i^-1 F_i,
// L being the force the tool puts on the face. At the fixed point F_i = -b_i L: each node carries
// its share of one point force, so a node whose weight goes to zero (the tool reaching the far edge)
// is at its free equilibrium when the face changes and the force is continuous across faces. When
// a block is not positive definite the least-change projection of push_face_targets is used.
// Returns the largest node move (the block 645 measure).
// Not inlined: its 3x3 inverses are a large frame that would otherwise land in the caller's frame on
// every tick, also for the sticky node (the MPU stack guard is 1 KiB; fw_report.py checks the largest frame).
template <class P>
[[gnu::noinline]] inline typename P::Scalar push_face_step(P& p, const int (&fn)[3], const typename P::Scalar (&b)[3],
                                         const Vec3<typename P::Scalar>& tool_point,
                                         const RelaxParams<typename P::Scalar>& relax, Vec3<typename P::Scalar> (&target)[3]) {
  using T = typename P::Scalar;
  const Vec3<T> ex{T(1), T(0), T(0)}, ey{T(0), T(1), T(0)}, ez{T(0), T(0), T(1)};
  Vec3<T> x[3], f[3], u[3];
  Sym3<T> kinv[3];
  bool ok = true;
  for (int k = 0; k < 3 && ok; ++k) {
    const int i = fn[k];
    x[k] = p.pos[i];
    // A ring node (p.fixed: the host sets its position, the board never moves it) of a face at the patch
    // border takes no step: zero compliance, so the constraint is met by the other two nodes. Its tangent
    // stiffness within the patch has no home spring and almost nothing across the sheet (springs near their
    // rest length), so K^-1 F of it would be a step of tens of millimetres: on a slide onto such a face the
    // ring node would sink, the deformed face flip and the normal force turn negative (push face only: the
    // other techniques move no ring node of a face with other nodes). It still takes its share of the
    // constraint, with the compliance of the face's free nodes (in the whole mesh it is a node like them):
    // with zero compliance a free node of small weight (the tool near the ring edge) would have to meet the
    // constraint alone, a move of D / b_i and a force without bound. The share a ring node does not move is
    // the host's to propagate.
    if (p.fixed[i]) {
      f[k] = u[k] = Vec3<T>{};
      kinv[k] = Sym3<T>{};
      continue;
    }
    const NodeTerms<T> nt = node_terms(p, i, x[k]);
    f[k] = nt.force;
    const Sym3<T>& kk = nt.stiffness;
    Vec3<T> c0, c1, c2;
    ok = solve_spd3(kk, f[k], u[k]) && solve_spd3(kk, ex, c0) && solve_spd3(kk, ey, c1) && solve_spd3(kk, ez, c2);
    kinv[k] = {c0.x, c0.y, c0.z, c1.y, c1.z, c2.z};
  }
  Vec3<T> lambda{};
  if (ok) {
    Sym3<T> free_c;
    int free_count = 0;
    for (int k = 0; k < 3; ++k) {
      if (p.fixed[fn[k]]) continue;
      free_c.xx += kinv[k].xx; free_c.xy += kinv[k].xy; free_c.xz += kinv[k].xz;
      free_c.yy += kinv[k].yy; free_c.yz += kinv[k].yz; free_c.zz += kinv[k].zz;
      ++free_count;
    }
    if (free_count > 0) {
      const T s = T(1) / static_cast<T>(free_count);
      free_c = {free_c.xx * s, free_c.xy * s, free_c.xz * s, free_c.yy * s, free_c.yz * s, free_c.zz * s};
      for (int k = 0; k < 3; ++k)
        if (p.fixed[fn[k]]) kinv[k] = free_c;
    }
    Sym3<T> m;
    Vec3<T> rhs = tool_point - (x[0] * b[0] + x[1] * b[1] + x[2] * b[2]);
    for (int k = 0; k < 3; ++k) {
      const T w = b[k] * b[k];
      m.xx += w * kinv[k].xx; m.xy += w * kinv[k].xy; m.xz += w * kinv[k].xz;
      m.yy += w * kinv[k].yy; m.yz += w * kinv[k].yz; m.zz += w * kinv[k].zz;
      rhs -= u[k] * b[k];
    }
    ok = solve_spd3(m, rhs, lambda);
  }
  T moved = T(0);
  if (ok) {
    for (int k = 0; k < 3; ++k) {
      const Sym3<T>& q = kinv[k];
      const Vec3<T> kl{q.xx * lambda.x + q.xy * lambda.y + q.xz * lambda.z,
                       q.xy * lambda.x + q.yy * lambda.y + q.yz * lambda.z,
                       q.xz * lambda.x + q.yz * lambda.y + q.zz * lambda.z};
      const Vec3<T> d = p.fixed[fn[k]] ? Vec3<T>{} : u[k] + kl * b[k];
      if (!is_finite(d)) ok = false;
      target[k] = x[k] + d;
    }
  }
  if (!ok) {
    // Free step of each face node, then the least-change projection back onto the constraint (over the
    // nodes that may move: a ring node stays where the host put it).
    bool fixed[3];
    for (int k = 0; k < 3; ++k) {
      fixed[k] = p.fixed[fn[k]];
      x[k] = p.pos[fn[k]];
      if (!fixed[k]) x[k] += node_step(p, fn[k], node_terms(p, fn[k], p.pos[fn[k]]), relax);
    }
    push_face_targets(x, b, tool_point, fixed, target);
  }
  for (int k = 0; k < 3; ++k) moved = max_of(moved, norm(target[k] - p.pos[fn[k]]));
  return moved;
}

}  // namespace detail

// Blocks 650/655: the combined force on the constrained node(s), its normal component, the rendered force
// (prm.rendering: that component along the outward home normal, or the whole vector), friction, cut.
// Friction and cutting exist only when the FeatureSet has them (`if constexpr`: no code otherwise).
// `unit_normal`, when given, is the contact face's outward home normal (method600 caches it per face).
// kLean (TickPolicy::lean, Out = LeanStickyForce): one held node on a Hooke patch, no damping, no return
// half-springs, no cutting tool; only the force and its normal component are written.
template <FeatureSet F = kAllFeatures, bool kLean = false, class P, int MaxNodes, class Out>
inline void contact_force(const P& p, const ContactState<typename P::Scalar, MaxNodes>& st, const ContactInput<typename P::Scalar>& in,
                          const TechniqueParams<typename P::Scalar>& prm, Out& out,
                          const Vec3<typename P::Scalar>* unit_normal = nullptr) {
  using T = typename P::Scalar;
  const bool use_return = !kLean && prm.feedback == FeedbackSource::kReturnHalfSprings;
  const bool with_home = use_return ? prm.return_feedback_with_home : true;
  const T dt = !kLean && prm.damping_in_feedback ? prm.dt : T(0);
  // Lean path (prm.relax.lean): the net elastic force of Hooke springs with the forward parameters and the home
  // spring is static_net_force (one square root and one division per spring, no law switch); the same force as
  // node_force without damping, to float rounding.
  const bool lean = prm.relax.lean && p.law == ForceLaw::kHooke && !(dt > T(0)) && !use_return;
  auto held_force = [&](int i) {
    if constexpr (kLean) {
      return hooke_net_force(p, i, p.pos[i]);
    } else {
      return lean ? static_net_force(p, i, p.pos[i]) : node_force(p, i, dt, use_return, with_home);
    }
  };
  Vec3<T> spring;
  if (kLean || st.held_count == 1) {
    // One constrained node (sticky node): the combination of one force is that force (combine_forces).
    spring = held_force(st.held[0]);
  } else if constexpr (F.multi_node()) {
    Vec3<T> f[3];
    T w[3] = {T(1), T(0), T(0)};
    for (int k = 0; k < st.held_count; ++k) f[k] = held_force(st.held[k]);
    if (st.held_count == 3) {
      for (int k = 0; k < 3; ++k) w[k] = in.bary[k];
      // Push face: a ring node of the face is not moved (push_face_step), so it is not in equilibrium with
      // its share b_i L of the tool force: its in-patch springs pull it towards the pressed nodes, against
      // the tool force (the rest is the host's support). The free nodes are (F_i = -b_i L), so the
      // barycentric combination runs over them, renormalised: exactly -L at the fixed point, and at an edge
      // onto a border face the ring node's weight starts at zero, so nothing steps.
      if (prm.technique == Technique::kPushFace) {
        for (int k = 0; k < 3; ++k) {
          if (p.fixed[st.held[k]]) w[k] = T(0);
        }
      }
    }
    spring = combine_forces(f, w, st.held_count, prm.combine);
  } else {
    spring = st.held_count > 0 ? held_force(st.held[0]) : Vec3<T>{};
  }
  Vec3<T> n;
  if (unit_normal != nullptr) {
    n = *unit_normal;
  } else {
    const int* fn = p.face_node[in.face];
    n = unit_face_normal(p.home[fn[0]], p.home[fn[1]], p.home[fn[2]]);
  }
  const T normal = normal_component(spring, n);
  Vec3<T> force = rendered_force(spring, n, normal, prm.rendering);  // block 655 ([0095])
  Vec3<T> friction{};
  if constexpr (F.friction) {
    // A face without a coefficient has no friction (friction_force would give a zero vector).
    const T mu = p.face_friction[in.face];
    if (mu > T(0)) {
      friction = friction_force(in.tool_velocity, n, normal, mu, prm.friction_v_eps);
      force += friction;
    }
  }
  bool cut = false;
  if constexpr (F.cutting && !kLean) {
    cut = should_cut(in.cutting_tool, in.cut_threshold, normal);
    if (cut) force *= prm.cut_feedback_scale;
  }
  out.force = force;
  out.normal = normal;
  if constexpr (!kLean) {
    out.spring_force = spring;
    out.friction = friction;
    out.unit_normal = n;
    out.cut = cut;
  }
  (void)cut;
  (void)friction;
}

namespace detail {

// Block 640 for one iteration, within the tick's node budget. Moves the nodes of the current pass
// (order[0 .. limit), limit = the whole order or the one-pass frontier prefix) from st.cursor on, at most
// `*budget` of them (negative: unlimited). Returns true when a pass completed in this call; then
// *pass_move is the largest move of that whole pass (which may have started on an earlier tick).
template <bool kInlineWalk = false, class P, int MaxNodes>
inline bool propagate_bounded(P& p, ContactState<typename P::Scalar, MaxNodes>& st, int limit, int* budget,
                              const RelaxParams<typename P::Scalar>& prm, typename P::Scalar* pass_move) {
  using T = typename P::Scalar;
  if (!st.pass_open) {
    st.pass_open = true;
    st.pass_limit = limit;
    st.cursor = 0;
    st.pass_max2 = T(0);
  }
  const int remaining = st.pass_limit - st.cursor;
  const int n = *budget < 0 ? remaining : (remaining < *budget ? remaining : *budget);
  // (kInlineWalk: the walk inlined here, for the board's lean tick; the same arithmetic either way.)
  const T m2 = kInlineWalk ? relax_walk_squared(p, st.order, st.cursor, st.cursor + n, prm)
                           : relax_ordered_squared(p, st.order, st.cursor, st.cursor + n, prm);
  st.pass_max2 = max_of(st.pass_max2, m2);
  st.cursor += n;
  if (*budget >= 0) *budget -= n;
  if (st.cursor < st.pass_limit) return false;
  st.pass_open = false;
  *pass_move = std::sqrt(st.pass_max2);
  return true;
}

// Block 610's outcome: the constrained nodes become `want[0 .. count)` (every node free again first, [0107]) and
// block 640's levels and node order are taken for them.
template <class P, int MaxNodes>
inline void take_held_set(const P& p, ContactState<typename P::Scalar, MaxNodes>& st, const int* want, int count) {
  st.release();
  for (int k = 0; k < count; ++k) {
    st.held[k] = want[k];
    st.held_mask[want[k]] = true;
  }
  st.held_count = count;
  compute_levels(p, st.held_mask, st.level);
  st.order_count = compute_order(p, st.held_mask, st.level, st.order, st.level_end, &st.max_level);
}

// The one-pass variants: the frontier of the next pass when none is in progress (kInnerFirst: the ruler-order
// depth of the pass; kOnePassPerIteration: one level deeper than the last, up to the deepest).
template <typename T, int MaxNodes>
inline void open_one_pass(ContactState<T, MaxNodes>& st, Propagation propagation) {
  if (st.pass_open) return;
  if (propagation == Propagation::kInnerFirst) {
    ++st.pass_seq;
    const int depth = 1 + trailing_zeros(st.pass_seq);
    st.frontier = depth < st.max_level ? depth : st.max_level;
  } else if (st.frontier < st.max_level) {
    ++st.frontier;
  }
}

// Block 360 over the whole patch after a one-pass variant's pass completed with largest move `move`: a pass that
// reached the deepest level settles it; a shallower pass (kInnerFirst) keeps it settled while it moves nothing
// beyond the threshold, and unsettles it otherwise. (kOnePassPerIteration: every pass after the frontier reached
// the deepest level is a deepest pass.) Returns whether the patch is settled.
template <typename T, int MaxNodes>
inline bool note_one_pass(ContactState<T, MaxNodes>& st, T move, T stop_displacement) {
  const bool quiet = move <= stop_displacement;
  if (st.frontier >= st.max_level) st.deep_settled = quiet;
  else if (!quiet) st.deep_settled = false;
  return quiet && st.deep_settled;
}

// Block 650's outward home normal of `face`, cached in the state (home positions change only with a new patch).
template <class P, int MaxNodes>
inline const Vec3<typename P::Scalar>& cached_unit_normal(const P& p, ContactState<typename P::Scalar, MaxNodes>& st,
                                                           int face) {
  if (st.normal_face != face) {
    const int(&fn)[3] = p.face_node[face];
    st.unit_normal = unit_face_normal(p.home[fn[0]], p.home[fn[1]], p.home[fn[2]]);
    st.normal_face = face;
  }
  return st.unit_normal;
}

}  // namespace detail

namespace detail {

// Block 640 to its threshold (Propagation::kFullLoop) within the tick's node budget (`*budget` < 0: none).
// Adds the completed passes to *passes; returns whether the patch settled ([0093]).
template <class P, int MaxNodes>
inline bool propagate_full(P& p, ContactState<typename P::Scalar, MaxNodes>& st, const RelaxParams<typename P::Scalar>& prm,
                           int* budget, int* passes) {
  using T = typename P::Scalar;
  int n = 0;
  bool settled = false;
  if (*budget < 0) {
    while (n < prm.max_passes) {
      const T move = relax_ordered(p, st.order, 0, st.order_count, prm);
      ++n;
      if (move <= prm.stop_displacement) {
        settled = true;
        break;
      }
    }
  } else {
    // Bounded: passes continue across ticks until the budget runs out.
    while (*budget > 0 && n < prm.max_passes) {
      T move = T(0);
      if (propagate_bounded(p, st, st.order_count, budget, prm, &move)) {
        ++n;
        if (move <= prm.stop_displacement) {
          settled = true;
          break;
        }
      }
    }
  }
  *passes += n;
  return settled;
}

// The one body of method 600's tick; every entry point below instantiates it with a TickPolicy.
// Out is ContactOutput, or LeanStickyForce under the lean policy. Returns false where the tick could not run
// (parameters, technique, face or tool point refused; out.status says which unless lean), having changed
// nothing.
template <FeatureSet F, TickPolicy Pol, class P, int MaxNodes, class Out>
inline bool method600_tick(P& p, ContactState<typename P::Scalar, MaxNodes>& st, const ContactInput<typename P::Scalar>& in,
                           const TechniqueParams<typename P::Scalar>& prm, Out& out) {
  using T = typename P::Scalar;
  constexpr bool kLean = Pol.lean;
  static_assert(MaxNodes >= P::kMaxNodes, "contact state must cover every patch node");
  static_assert(!(kLean && Pol.validate), "the lean policy's parameters are validated by the caller");
  auto refuse = [&](const Status& s) {
    if constexpr (!kLean) out.status = s;
    (void)s;
    return false;
  };
  if constexpr (Pol.validate) {
    const Status s = validate(prm);
    if (!s.ok()) return refuse(s);
  }
  if constexpr (!kLean) {
    if ((!F.push_face && prm.technique == Technique::kPushFace) ||
        (!F.shrink_face && prm.technique == Technique::kShrinkFace)) {
      return refuse({StatusCode::kUnsupported, Field::kTechniqueParams, static_cast<int>(prm.technique)});
    }
  }
  if (!p.finalized || in.face < 0 || in.face >= p.face_count) return refuse({StatusCode::kBadIndex, Field::kFaceNodes, in.face});
  if (!is_finite(in.tool_point)) return refuse({StatusCode::kBadValue, Field::kToolPoint, -1});
  const int(&fn)[3] = p.face_node[in.face];
  const bool push = !kLean && F.push_face && prm.technique == Technique::kPushFace;

  // Block 610 (and [0104] re-selection, [0107] face change).
  int want[3];  // [0, want_count) are set (no constant fill on the tick's path)
  int want_count = 0;
  if (kLean || !F.multi_node() || prm.technique == Technique::kStickyNode) {
    const int current = (st.face == in.face || st.held_count == 1) ? st.held[0] : -1;
    want[0] = select_sticky(p, fn, in.bary, current, prm.select_hysteresis);
    want_count = 1;
  } else {
    for (int k = 0; k < 3; ++k) want[k] = fn[k];
    want_count = 3;
  }
  bool changed = want_count != st.held_count;
  for (int k = 0; k < want_count && !changed; ++k) changed = want[k] != st.held[k];
  if (changed) take_held_set(p, st, want, want_count);
  st.face = in.face;
  const int held_count = kLean ? 1 : st.held_count;

  // Targets (block 605 data): the tool point, or the push face locations ([0100]).
  if (!push) {
    for (int k = 0; k < held_count; ++k) st.target[k] = in.tool_point;
  }

  // Blocks 620-645, up to max_iterations times (lean: once), within the tick's node budget.
  int budget = kLean ? prm.node_budget : (prm.node_budget > 0 ? prm.node_budget : -1);
  const int max_iterations = kLean ? 1 : prm.max_iterations;
  const Propagation propagation = kLean ? Propagation::kInnerFirst : prm.propagation;
  int iterations = 0, passes = 0;
  T dist = T(0);
  bool converged = false;
  for (int it = 0; it < max_iterations; ++it) {
    dist = T(0);
    if constexpr (F.push_face && !kLean) {
      if (push) dist = push_face_step(p, fn, in.bary, in.tool_point, prm.relax, st.target);
    }
    for (int k = 0; k < held_count; ++k) {
      dist = max_of(dist, move_held_node<kLean>(p, st.held[k], st.target[k], prm));  // 620-635
    }
    bool settled = false;  // block 640
    if (!kLean && propagation == Propagation::kFullLoop) {
      settled = propagate_full(p, st, prm.relax, &budget, &passes);
    } else {
      open_one_pass(st, propagation);
      T move = T(0);
      if (propagate_bounded<kLean>(p, st, st.level_end[st.frontier], &budget, prm.relax, &move)) {
        ++passes;
        settled = note_one_pass(st, move, prm.relax.stop_displacement);
      }
    }
    ++iterations;
    if (dist <= prm.tolerance && settled) {  // block 645
      converged = true;
      break;
    }
    if (budget == 0) break;  // this tick's work is done; the next tick continues
  }
  // Equation (1) damping in the feedback needs L(n-1): the lengths of the previous tick. They are only kept
  // while that damping is on (committing every spring is a full pass of square roots); the first tick after
  // turning it on feels no damping.
  const bool damping = !kLean && prm.damping_in_feedback;
  if (damping && !st.lengths_committed) p.commit_lengths();
  contact_force<F, kLean>(p, st, in, prm, out, &cached_unit_normal(p, st, in.face));  // blocks 650/655
  if (damping) p.commit_lengths();
  st.lengths_committed = damping;
  if constexpr (!kLean) {
    out.constrained_changed = changed;
    out.iterations = iterations;
    out.passes = passes;
    out.max_target_distance = dist;
    out.converged = converged;
  }
  (void)converged;
  return true;
}

}  // namespace detail

// One tick of method 600. Preconditions: p.finalized, `in.face` a patch face found by contact search or face
// tracking. The patch positions are updated in place; `st` keeps the constrained nodes between ticks. F
// (default: everything) leaves disabled techniques and features out of the code; a technique the FeatureSet
// lacks gives Status{kUnsupported, kTechniqueParams}. The general entry points are not inlined: their frame
// (push face's and the general node step's blocks) stays out of the caller's, which the lean tick shares.
template <FeatureSet F = kAllFeatures, class P, int MaxNodes>
HAPTICSIM_NOINLINE inline ContactOutput<typename P::Scalar> method600(P& p, ContactState<typename P::Scalar, MaxNodes>& st,
                                                   const ContactInput<typename P::Scalar>& in,
                                                   const TechniqueParams<typename P::Scalar>& prm) {
  ContactOutput<typename P::Scalar> out;
  (void)detail::method600_tick<F, kCheckedTick>(p, st, in, prm, out);
  return out;
}

// The same tick for a caller that validates its parameters whenever they change instead of every tick.
// Precondition: validate(prm).ok().
template <FeatureSet F = kAllFeatures, class P, int MaxNodes>
HAPTICSIM_NOINLINE inline ContactOutput<typename P::Scalar> method600_validated(P& p, ContactState<typename P::Scalar, MaxNodes>& st,
                                                             const ContactInput<typename P::Scalar>& in,
                                                             const TechniqueParams<typename P::Scalar>& prm) {
  ContactOutput<typename P::Scalar> out;
  (void)detail::method600_tick<F, kValidatedTick>(p, st, in, prm, out);
  return out;
}

// The same tick under the lean policy. Preconditions: lean_sticky_applies(prm), validate(prm).ok(),
// p.law == ForceLaw::kHooke, no cutting tool in `in`. The same positions, contact state and force as
// method600_validated on those preconditions; false, changing nothing, where that would refuse the input.
template <FeatureSet F = kAllFeatures, class P, int MaxNodes>
inline bool method600_lean(P& p, ContactState<typename P::Scalar, MaxNodes>& st, const ContactInput<typename P::Scalar>& in,
                           const TechniqueParams<typename P::Scalar>& prm, LeanStickyForce<typename P::Scalar>& out) {
  return detail::method600_tick<F, kLeanStickyTick>(p, st, in, prm, out);
}

}  // namespace hapticsim::core
