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

#include "core/patch.hpp"

namespace hapticsim::core {

template <typename T>
struct RelaxParams {
  T omega = T(1);                // fraction of the block-Newton step, in (0, 1]
  T stop_displacement = T(1e-7); // block 360 threshold T (m): a node whose move is below it stops
  int max_passes = 200;          // block 380 cap on the number of passes
  bool mass_step = false;        // also limit the step by dt^2/(2m) of equation (3)
  T dt = T(1e-3);                // s, used by mass_step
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

// One pass over the free, unheld nodes with level <= level_limit. Returns the largest move.
template <class P>
inline typename P::Scalar relax_pass(P& p, const bool* held, const signed char* level, int level_limit,
                                     const RelaxParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  T max_move = T(0);
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i] || held[i] || level[i] > level_limit) continue;
    const Vec3<T> d = node_step(p, i, node_terms(p, i, p.pos[i]), prm);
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

// Moves order[from .. to) once each (Gauss-Seidel, in place). Returns the largest move. No allocation.
template <class P>
inline typename P::Scalar relax_ordered(P& p, const int* order, int from, int to,
                                        const RelaxParams<typename P::Scalar>& prm) {
  using T = typename P::Scalar;
  T max_move = T(0);
  for (int k = from; k < to; ++k) {
    const int i = order[k];
    const Vec3<T> d = node_step(p, i, node_terms(p, i, p.pos[i]), prm);
    p.pos[i] += d;
    max_move = max_of(max_move, norm(d));
  }
  return max_move;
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
