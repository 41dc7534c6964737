// Block 640 of method 600 on the patch: the displacement propagation loop with the constrained
// ("held") nodes kept where block 635 put them ([0093]-[0094]), level by level outward from them
// ([0063]-[0065]) and stopped by the threshold test of block 360 ([0060]-[0061]).
//
// Each pass moves every free node i once (Gauss-Seidel order, in place) by a block-Newton step
//     delta_i = omega * K_i^-1 F_i,
// where F_i is its net elastic spring force and K_i the 3x3 stiffness of its own springs (axial
// plus tension terms, core/mat3.hpp). For the linearised problem this is block Gauss-Seidel on a
// symmetric positive definite matrix: it converges for any stiffness and any mass. It replaces the
// literal displacement of equation (3) from rest, (dt^2 / 2m) F, which overshoots (and, repeated,
// oscillates or diverges) as soon as dt^2 K / 2m > 2, i.e. for stiff springs or light nodes.
// When K_i is not positive definite (springs crushed far below rest length) the step falls back to
// omega * F_i / B_i with B_i >= |K_i| the sum of per-spring stiffness bounds, which can never
// overshoot. Every step is also capped at half the node's shortest spring (a trust region for the
// non-linear springs), never below the safe step. `mass_step` additionally limits the step to the
// equation (3) displacement, so soft, heavy tissue moves at the rate Newton's law gives.
// Cost: O(degree) per node and pass, a 3x3 LDL^T solve per node and pass, no allocation.
#pragma once

#include <cmath>
#include <limits>

#include "core/inlining.hpp"
#include "core/patch.hpp"

namespace hapticsim::core {

template <typename T>
struct RelaxParams {
  T omega = T(1);                // fraction of the block-Newton step, in (0, 1]
  T stop_displacement = T(1e-7); // block 360 threshold T (m): a node whose move is below it stops
  int max_passes = 200;          // block 380 cap on the number of passes
  bool mass_step = false;        // also limit the step by dt^2/(2m) of equation (3)
  T dt = T(1e-3);                // s, used by mass_step
  // Lean evaluation of the same step (lean_node_step below): Hooke springs, no mass_step. Off by default, so
  // the full-loop and reference configurations run exactly the general code.
  bool lean = false;
};

template <typename T>
struct RelaxResult {
  int passes = 0;
  T last_max_move = T(0);  // largest node move in the last pass (m)
  bool settled = false;    // every active node moved less than stop_displacement in the last pass
};

constexpr signed char kUnreached = 127;

// Level of connectedness of every node from the held set (0 for held nodes), by breadth-first search
// over the patch springs. Fixed ring nodes get their level too but never move. O(nodes + springs).
template <class P>
inline void compute_levels(const P& p, const bool* held, signed char* level) {
  int queue[P::kMaxNodes];
  int head = 0, tail = 0;
  for (int i = 0; i < p.node_count; ++i) {
    level[i] = held[i] ? static_cast<signed char>(0) : kUnreached;
    if (held[i]) queue[tail++] = i;
  }
  while (head < tail) {
    const int i = queue[head++];
    for (int k = p.inc_begin[i]; k < p.inc_begin[i + 1]; ++k) {
      const int j = p.inc_other[k];
      if (level[j] == kUnreached) {
        level[j] = static_cast<signed char>(level[i] + 1);
        queue[tail++] = j;
      }
    }
  }
}

// The step of one free node towards equilibrium (see the file comment), from its NodeTerms.
template <class P>
inline Vec3<typename P::Scalar> node_step(const P& p, int i, const NodeTerms<typename P::Scalar>& nt,
                                          const RelaxParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  const T kb = nt.bound;
  if (!(kb > T(0)) || !std::isfinite(kb)) return Vec3<T>{};
  const T fn = norm(nt.force);
  const T safe = prm.omega * fn / kb;
  Vec3<T> d;
  if (solve_spd3(nt.stiffness, nt.force, d)) {
    d *= prm.omega;
    const T cap = max_of(safe, std::isfinite(nt.shortest) ? T(0.5) * nt.shortest : safe);
    const T dn = norm(d);
    if (dn > cap) d *= cap / dn;
  } else {
    d = nt.force * (prm.omega / kb);
  }
  if (prm.mass_step) {
    const T eq3 = prm.dt * prm.dt / (T(2) * p.mass[i]) * fn;
    const T dn = norm(d);
    if (dn > eq3) d *= eq3 / dn;
  }
  return is_finite(d) ? d : Vec3<T>{};  // never let a NaN into the patch
}

// node_step() of a Hooke node whose springs are all longer than half their rest length, evaluated in one lean
// walk (the board's per-tick path). Same step, same stability argument: the block is
//     K_i = (k_h + sum_s t_s) I + sum_s c_s d_s d_s^T / L_s^2,   c_s = k_s L_R,s / L_s,   t_s = k_s - c_s,
// which is add_node_term()'s axial + tension block for the Hooke law written without the unit vector, and
// F_i = k_h (home - x) + sum_s t_s d_s (d_s = x_other - x_i). The general path spends its time on what this
// case does not need: the law switch, the per-spring stiffness bound and shortest length for the step cap,
// the no-direction branch, the unit vectors. Here the cap and the bound are not computed at all; instead the
// lean step is only taken where the general one provably gives the same result, and every other case returns
// false so the caller runs node_step() unchanged:
//  - a spring at or below half its rest length (the tension term below -k_s can make K_i indefinite:
//    buckling) or of (nearly) zero length (no direction);
//  - a home spring with a rest length (not the [0044] zero-rest spring);
//  - K_i not clearly positive definite (solve_spd3 refuses) or a non-finite result;
//  - a step longer than a quarter of the node's shortest rest length (Patch::lean_step_limit2, set by
//    finalize()): every accepted spring is longer than half its rest length, so such a step is shorter than half
//    the shortest spring, and node_step()'s cap (at least that long) does not shorten it; a longer one is left to
//    node_step(), which knows the capped length. (A bound known at download, instead of the shortest current
//    length tracked per spring on every tick. A node with a zero-rest spring has a zero
//    bound: its steps are node_step()'s.)
// In the accepted case node_step() applies no cap, so both return omega K_i^-1 F_i (to float rounding: the
// terms are summed in another order). Block Gauss-Seidel on the SPD linearisation therefore converges for any
// stiffness and mass exactly as the file comment says; the tests compare the two steps on normal, stiff and
// crushed patches. Cost: one square root and one reciprocal per spring, one 3x3 solve per node.
template <class P>
inline bool lean_node_step(const P& p, int i, typename P::Scalar omega, Vec3<typename P::Scalar>& out) {
  using T = typename P::Scalar;
  const SpringParams<T>& hs = p.home_spring[i];
  if (hs.rest != T(0)) return false;
  const Vec3<T> xi = p.pos[i];
  Vec3<T> f = (p.home[i] - xi) * hs.ks;
  T iso = hs.ks;
  T kxx = T(0), kxy = T(0), kxz = T(0), kyy = T(0), kyz = T(0), kzz = T(0);
  for (int m = p.inc_begin[i]; m < p.inc_begin[i + 1]; ++m) {
    const HookeTerms<T>& s = p.hooke[p.inc[m]];
    const Vec3<T> d = p.pos[p.inc_other[m]] - xi;
    const T l2 = dot(d, d);
    // (Also false for NaN positions. A (nearly) zero length passes only with rest 0, whose node has a zero step
    // bound: whatever it computes is refused below, or is a zero step.)
    if (!(l2 > s.quarter_rest2)) return false;
    const T inv = T(1) / std::sqrt(l2);
    const T c = s.ks_rest * inv;
    const T t = s.ks - c;
    f += d * t;
    iso += t;
    const T w = c * inv * inv;
    const T wx = w * d.x, wy = w * d.y, wz = w * d.z;
    kxx += wx * d.x;
    kxy += wx * d.y;
    kxz += wx * d.z;
    kyy += wy * d.y;
    kyz += wy * d.z;
    kzz += wz * d.z;
  }
  // K d = F by the adjugate with solve_spd3's pivot floor; its separate finiteness test of the result is the step
  // test below.
  const Sym3<T> k{iso + kxx, kxy, kxz, iso + kyy, kyz, iso + kzz};
  Vec3<T> x;
  if (!adj_solve3(k, f, spd3_pivot_floor(k), x)) return false;
  const Vec3<T> d = x * omega;
  // (False for NaN and infinity too.)
  if (!(norm_squared(d) <= p.lean_step_limit2[i])) return false;
  out = d;
  return true;
}

// Whether the relaxation tries lean_node_step first (prm.lean on a Hooke patch without the mass step).
template <class P>
constexpr bool lean_step_applies(const P& p, const RelaxParams<typename P::Scalar>& prm) {
  return prm.lean && !prm.mass_step && p.law == ForceLaw::kHooke;
}

// One node's relaxation step: the lean evaluation where it applies (prm.lean), else the general one.
template <class P>
inline Vec3<typename P::Scalar> relax_step(const P& p, int i, const RelaxParams<typename P::Scalar>& prm) {
  Vec3<typename P::Scalar> d;
  if (lean_step_applies(p, prm) && lean_node_step(p, i, prm.omega, d)) return d;
  return node_step(p, i, node_terms(p, i, p.pos[i]), prm);
}

// One pass over the free, unheld nodes with level <= level_limit. Returns the largest move.
template <class P>
inline typename P::Scalar relax_pass(P& p, const bool* held, const signed char* level, int level_limit,
                                     const RelaxParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  T max_move = T(0);
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i] || held[i] || level[i] > level_limit) continue;
    const Vec3<T> d = relax_step(p, i, prm);
    p.pos[i] += d;
    max_move = max_of(max_move, norm(d));
  }
  return max_move;
}

// The nodes block 640 moves, in the order it moves them: free, unheld nodes reached from the held set,
// sorted by level (a stable counting sort, so within a level by index). level_end[l] is the number of
// them with level <= l, for l = 0 .. max level; the [0130] one-pass variant moves the prefix
// order[0 .. level_end[frontier]). Moving outward from the held nodes is the order of method 300
// ([0063]-[0065]) and lets one Gauss-Seidel pass carry the held nodes' move all the way out.
// Returns the number of nodes in `order`; writes the maximum level to *max_level. O(nodes + levels).
template <class P>
inline int compute_order(const P& p, const bool* held, const signed char* level, int* order, int* level_end,
                         int* max_level) {
  int count_at[P::kMaxNodes + 1] = {};
  int top = 0;
  for (int i = 0; i < p.node_count; ++i) {
    const int l = level[i];
    if (l == kUnreached) continue;
    if (l > top) top = l;
    if (p.fixed[i] || held[i] || l > P::kMaxNodes) continue;
    ++count_at[l];
  }
  int start[P::kMaxNodes + 1];
  int n = 0;
  for (int l = 0; l <= top; ++l) {
    start[l] = n;
    n += count_at[l];
    level_end[l] = n;
  }
  for (int i = 0; i < p.node_count; ++i) {
    const int l = level[i];
    if (l == kUnreached || p.fixed[i] || held[i] || l > P::kMaxNodes) continue;
    order[start[l]++] = i;
  }
  *max_level = top;
  return n;
}

namespace detail {

// The general node step, out of line: the lean walk's fallback wherever lean_node_step refuses (see its list: a
// crushed spring, a step beyond the node's bound, a zero-rest edge spring, a home spring with a rest length, a block
// that is not clearly positive definite), kept out of the walk's code.
template <class P>
HAPTICSIM_NOINLINE Vec3<typename P::Scalar> general_node_step(const P& p, int i,
                                                              const RelaxParams<typename P::Scalar>& prm) {
  return node_step(p, i, node_terms(p, i, p.pos[i]), prm);
}

// Moves order[from .. to) once each (Gauss-Seidel, in place). Returns the largest squared move. No allocation.
// Always inlined: relax_ordered_squared is it as a function; method 600's lean policy inlines it into the tick,
// so the two-node walk pays no call prologue and epilogue.
template <class P>
HAPTICSIM_ALWAYS_INLINE inline typename P::Scalar relax_walk_squared(P& p, const int* order, int from, int to,
                                                                    const RelaxParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  // relax_step's choice, taken once for the walk rather than per node (the stores to p.pos make the compiler
  // reload the flags on every node otherwise).
  const bool lean = lean_step_applies(p, prm);
  T max_move2 = T(0);
  for (int k = from; k < to; ++k) {
    const int i = order[k];
    Vec3<T> d;
    if (!(lean && lean_node_step(p, i, prm.omega, d))) d = general_node_step(p, i, prm);
    p.pos[i] += d;
    max_move2 = max_of(max_move2, norm_squared(d));
  }
  return max_move2;
}

}  // namespace detail

// Moves order[from .. to) once each (Gauss-Seidel, in place). Returns the largest squared move. No allocation.
template <class P>
inline typename P::Scalar relax_ordered_squared(P& p, const int* order, int from, int to,
                                                const RelaxParams<typename P::Scalar>& prm) {
  return detail::relax_walk_squared(p, order, from, to, prm);
}

// The same, returning the largest move: one square root at the end (the same maximum: the correctly rounded
// square root is monotonic, so sqrt(max) is max(sqrt), bit for bit).
template <class P>
inline typename P::Scalar relax_ordered(P& p, const int* order, int from, int to,
                                        const RelaxParams<typename P::Scalar>& prm) {
  return std::sqrt(relax_ordered_squared(p, order, from, to, prm));
}

// Passes until settled or `max_passes` (block 380).
template <class P>
inline RelaxResult<typename P::Scalar> relax(P& p, const bool* held, const signed char* level, int level_limit,
                                             const RelaxParams<typename P::Scalar>& prm) {
  RelaxResult<typename P::Scalar> r;
  while (r.passes < prm.max_passes) {
    r.last_max_move = relax_pass(p, held, level, level_limit, prm);
    ++r.passes;
    if (r.last_max_move <= prm.stop_displacement) {
      r.settled = true;
      break;
    }
  }
  return r;
}

}  // namespace hapticsim::core
