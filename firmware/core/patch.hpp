// The local patch the board works on (DESIGN.md, "Who does what"): the contact face, its
// level-one-connected nodes, every spring among them, and the springs from them to the level-two
// ring, whose far ends are "fixed" nodes held where the host last put them. The same structure is
// used by the host for region solves, so both sides run identical code.
//
// Layout: structure of arrays with fixed capacities (template parameters), so the board never
// allocates and every loop is a walk over flat arrays. Building is O(springs) (finalize() makes the
// node -> spring incidence lists); the force on one node is O(its degree).
//
// Springs. Each patch spring carries two parameter sets. `params` is the spring as the mesh defines
// it; it drives every displacement. `ret` is the return half-spring ([0067], [0130] last bullet,
// claims 10-12 and 40-44): the half-spring that points back at the contacted node. With
// FeedbackSource::kReturnHalfSprings the haptic force is computed from `ret` alone, independent of
// the forward parameters (claim 41), so feedback can be tuned without changing the deformation.
// A mesh without separate return halves sets ret = params.
//
// Mesh-connecting springs ([0130], layered tissue) are ordinary patch springs with a non-zero rest
// length between nodes of different surfaces; nothing special is needed.
#pragma once

#include <cmath>
#include <limits>

#include "core/mat3.hpp"
#include "core/scalar.hpp"
#include "core/spring_force.hpp"
#include "core/status.hpp"
#include "core/vec3.hpp"

namespace hapticsim::core {

template <typename T>
constexpr bool valid_params(const SpringParams<T>& s) {
  return std::isfinite(s.ks) && std::isfinite(s.kd) && std::isfinite(s.rest) && s.ks >= T(0) && s.kd >= T(0) &&
         s.rest >= T(0);
}

// Per-spring constants of the lean Hooke walks (lean_node_step, hooke_net_force), derived from the forward
// parameters by Patch::finalize(): ks, ks * rest and (rest / 2)^2, adjacent, so a walk loads them instead of
// recomputing two products of each spring on every tick. The same expressions, in the same order, as the
// general walks, so the results are the same bit for bit.
template <typename T>
struct HookeTerms {
  T ks{};
  T ks_rest{};
  T quarter_rest2{};  // 0.25 rest^2: a spring shorter than half its rest length is refused by the lean step
};

template <typename T>
struct NodeInit {
  Vec3<T> position{};
  Vec3<T> home{};
  T mass = T(1);
  SpringParams<T> home_spring{};
  bool fixed = false;  // a level-two ring node: its position is set by the host, never moved here
  int id = -1;         // the node's index in the whole mesh (host bookkeeping)
};

template <typename T, int MaxNodes = 48, int MaxSprings = 160, int MaxFaces = 128>
struct Patch {
  static_assert(MaxNodes >= 3 && MaxSprings >= 3 && MaxFaces >= 1, "a patch holds at least one face");
  using Scalar = T;
  static constexpr int kMaxNodes = MaxNodes;
  static constexpr int kMaxSprings = MaxSprings;
  static constexpr int kMaxFaces = MaxFaces;

  int node_count = 0;
  int spring_count = 0;
  int face_count = 0;
  bool finalized = false;
  ForceLaw law = ForceLaw::kHooke;
  // Exponent of the [0130] power law, read only when law == kPower. Its default is 0 (not 2) so that a
  // default patch is all zero bytes: a static patch then sits in .bss instead of costing its size twice
  // (flash image + RAM copy) in .data. Set it with set_law(), which checks it.
  T power = T(0);

  // Nodes.
  Vec3<T> pos[MaxNodes]{};
  // Derived from params by finalize(): params must not change after it without another finalize(). (Here, next
  // to pos, so that on the Cortex-M4 both sit within a VLDR offset (1020 bytes) of the patch: the lean walks
  // then load them without extra address arithmetic per spring.)
  HookeTerms<T> hooke[MaxSprings]{};
  // Derived by finalize() too: (the shortest rest length among node i's springs / 4)^2, the lean step's bound
  // (lean_node_step); infinity for a node without springs, zero for one with a zero-rest spring.
  T lean_step_limit2[MaxNodes]{};
  Vec3<T> home[MaxNodes]{};
  T mass[MaxNodes]{};
  SpringParams<T> home_spring[MaxNodes]{};
  T home_prev_length[MaxNodes]{};
  bool fixed[MaxNodes]{};
  int node_id[MaxNodes]{};

  // Springs.
  int spring_a[MaxSprings]{};
  int spring_b[MaxSprings]{};
  SpringParams<T> params[MaxSprings]{};
  SpringParams<T> ret[MaxSprings]{};
  T prev_length[MaxSprings]{};

  // Faces (counter-clockwise seen from outside).
  int face_node[MaxFaces][3]{};
  T face_friction[MaxFaces]{};
  int face_id[MaxFaces]{};

  // Incidence: the springs of node i are inc[inc_begin[i] .. inc_begin[i+1]).
  int inc_begin[MaxNodes + 1]{};
  int inc[2 * MaxSprings]{};
  int inc_other[2 * MaxSprings]{};  // the far node of inc[m] (saves the other_end() compare in hot loops)

  void clear() {
    node_count = spring_count = face_count = 0;
    finalized = false;
  }

  // The spring law of the whole patch: Hooke (equation (1)) or the [0130] power law with exponent >= 1.
  Status set_law(ForceLaw l, T exponent = T(2)) {
    if (l == ForceLaw::kPower && !(std::isfinite(exponent) && exponent >= T(1))) {
      return {StatusCode::kBadValue, Field::kForceLaw, -1};
    }
    law = l;
    power = l == ForceLaw::kPower ? exponent : T(0);
    return {};
  }

  Status add_node(const NodeInit<T>& n, int* index_out = nullptr) {
    if (node_count >= MaxNodes) return {StatusCode::kCapacity, Field::kNodePosition, node_count};
    const int i = node_count;
    if (!is_finite(n.position)) return {StatusCode::kBadValue, Field::kNodePosition, i};
    if (!is_finite(n.home)) return {StatusCode::kBadValue, Field::kNodeHome, i};
    if (!(std::isfinite(n.mass) && n.mass > T(0))) return {StatusCode::kBadValue, Field::kNodeMass, i};
    if (!valid_params(n.home_spring)) return {StatusCode::kBadValue, Field::kHomeSpring, i};
    pos[i] = n.position;
    home[i] = n.home;
    mass[i] = n.mass;
    home_spring[i] = n.home_spring;
    home_prev_length[i] = norm(n.home - n.position);
    fixed[i] = n.fixed;
    node_id[i] = n.id;
    ++node_count;
    finalized = false;
    if (index_out != nullptr) *index_out = i;
    return {};
  }

  Status add_spring(int a, int b, const SpringParams<T>& p, const SpringParams<T>& return_half) {
    if (spring_count >= MaxSprings) return {StatusCode::kCapacity, Field::kSpringNodes, spring_count};
    const int s = spring_count;
    // (The MaxNodes bound is implied by node_count; spelling it out lets the compiler see it.)
    if (a < 0 || b < 0 || a >= MaxNodes || b >= MaxNodes || a >= node_count || b >= node_count || a == b) {
      return {StatusCode::kBadIndex, Field::kSpringNodes, s};
    }
    if (!valid_params(p)) return {StatusCode::kBadValue, Field::kSpringParams, s};
    if (!valid_params(return_half)) return {StatusCode::kBadValue, Field::kReturnSpringParams, s};
    spring_a[s] = a;
    spring_b[s] = b;
    params[s] = p;
    ret[s] = return_half;
    prev_length[s] = norm(pos[b] - pos[a]);
    ++spring_count;
    finalized = false;
    return {};
  }
  Status add_spring(int a, int b, const SpringParams<T>& p) { return add_spring(a, b, p, p); }

  Status add_face(int a, int b, int c, T friction = T(0), int id = -1) {
    if (face_count >= MaxFaces) return {StatusCode::kCapacity, Field::kFaceNodes, face_count};
    const int f = face_count;
    const int n[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      if (n[k] < 0 || n[k] >= node_count) return {StatusCode::kBadIndex, Field::kFaceNodes, f};
    }
    if (a == b || b == c || a == c) return {StatusCode::kBadIndex, Field::kFaceNodes, f};
    if (!(std::isfinite(friction) && friction >= T(0))) return {StatusCode::kBadValue, Field::kFaceFriction, f};
    for (int k = 0; k < 3; ++k) face_node[f][k] = n[k];
    face_friction[f] = friction;
    face_id[f] = id;
    ++face_count;
    return {};
  }

  // Builds the incidence lists. O(nodes + springs). Must be called after the last add_spring.
  void finalize() {
    for (int i = 0; i <= node_count; ++i) inc_begin[i] = 0;
    for (int s = 0; s < spring_count; ++s) {
      ++inc_begin[spring_a[s] + 1];
      ++inc_begin[spring_b[s] + 1];
    }
    for (int i = 0; i < node_count; ++i) inc_begin[i + 1] += inc_begin[i];
    int fill[MaxNodes];
    for (int i = 0; i < node_count; ++i) fill[i] = inc_begin[i];
    for (int s = 0; s < spring_count; ++s) {
      inc_other[fill[spring_a[s]]] = spring_b[s];
      inc[fill[spring_a[s]]++] = s;
      inc_other[fill[spring_b[s]]] = spring_a[s];
      inc[fill[spring_b[s]]++] = s;
    }
    for (int s = 0; s < spring_count; ++s) {
      hooke[s] = {params[s].ks, params[s].ks * params[s].rest, T(0.25) * params[s].rest * params[s].rest};
    }
    for (int i = 0; i < node_count; ++i) {
      T q = std::numeric_limits<T>::infinity();
      for (int m = inc_begin[i]; m < inc_begin[i + 1]; ++m) q = min_of(q, hooke[inc[m]].quarter_rest2);
      lean_step_limit2[i] = T(0.25) * q;
    }
    finalized = true;
  }

  constexpr int other_end(int s, int i) const { return spring_a[s] == i ? spring_b[s] : spring_a[s]; }

  // Remembers the current lengths as L(n-1) for the damping term of equation (1) on the next tick.
  void commit_lengths() {
    for (int s = 0; s < spring_count; ++s) prev_length[s] = norm(pos[spring_b[s]] - pos[spring_a[s]]);
    for (int i = 0; i < node_count; ++i) home_prev_length[i] = norm(home[i] - pos[i]);
  }
};

// Elastic force (no damping) of a spring with parameters `s` on a node at `xi` whose other end is
// at `xt`: equation (2) with the shared spring law, L(n-1) = L(n) so the damper is silent. Used by
// the quasi-static iterations, where "time" is iteration count and a damper would only slow them.
template <typename T>
inline Vec3<T> elastic_force(const Vec3<T>& xi, const Vec3<T>& xt, const SpringParams<T>& s, ForceLaw law, T power) {
  const Vec3<T> d = xt - xi;
  const T length = norm(d);
  if (!(length > std::numeric_limits<T>::min())) return Vec3<T>{};
  const T f = spring_scalar(s, length, length, T(1), law, power);
  return d * (f / length);
}

// Upper bound on the norm of the 3x3 stiffness block of one spring at its current length:
// axial stiffness dF/dL and transverse stiffness F/L (the geometric term, large when a spring is
// compressed far below its rest length). Used to cap steps so no iteration can overshoot.
template <typename T>
inline T stiffness_bound(const Vec3<T>& xi, const Vec3<T>& xt, const SpringParams<T>& s, ForceLaw law, T power) {
  const T length = norm(xt - xi);
  const T e = length - s.rest;
  T axial = s.ks;
  T force = s.ks * e;
  if (law == ForceLaw::kPower) {
    const T ae = std::fabs(e);
    axial = power * s.ks * std::pow(ae, power - T(1));
    force = s.ks * e * std::pow(ae, power - T(1));
  }
  // Below rest length and near zero length the transverse term grows like rest/L; bound it by
  // using at least a tenth of the rest length (a spring this short is already a crushed element).
  const T l_safe = max_of(length, T(0.1) * s.rest);
  const T transverse = l_safe > T(0) ? std::fabs(force) / l_safe : T(0);
  return max_of(axial, transverse);
}

// The 3x3 stiffness block of one spring at its current geometry: axial stiffness along the spring
// plus the geometric (tension) term F/L across it. A spring of (nearly) zero length has no
// direction; it is stiff like a rest-length-zero home spring, ks in every direction.
template <typename T>
inline void add_spring_block(Sym3<T>& k, const Vec3<T>& xi, const Vec3<T>& xt, const SpringParams<T>& s, ForceLaw law,
                             T power) {
  const Vec3<T> d = xt - xi;
  const T length = norm(d);
  if (!(length > std::numeric_limits<T>::min() * T(1e6))) {
    k.add_iso_axial(s.ks, T(0), Vec3<T>{});
    return;
  }
  const Vec3<T> u = d / length;
  const T e = length - s.rest;
  T axial = s.ks;
  T force = s.ks * e;
  if (law == ForceLaw::kPower) {
    const T ae = std::fabs(e);
    axial = power * s.ks * std::pow(ae, power - T(1));
    force = s.ks * e * std::pow(ae, power - T(1));
  }
  const T transverse = force / length;
  k.add_iso_axial(transverse, axial - transverse, u);
}

template <class P>
inline Sym3<typename P::Scalar> node_stiffness(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  Sym3<typename P::Scalar> k;
  add_spring_block(k, xi, p.home[i], p.home_spring[i], p.law, p.power);
  for (int m = p.inc_begin[i]; m < p.inc_begin[i + 1]; ++m) {
    const int s = p.inc[m];
    add_spring_block(k, xi, p.pos[p.other_end(s, i)], p.params[s], p.law, p.power);
  }
  return k;
}

// static_net_force for a Hooke patch: the home spring (ks (home - x) for the usual zero rest length, no root) and
// node i's edge springs with the forward parameters, one square root and one division each. Method 600's lean
// policy calls it directly (a Hooke patch is its precondition), so both give the same force bit for bit.
template <class P>
inline Vec3<typename P::Scalar> hooke_net_force(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  using T = typename P::Scalar;
  const SpringParams<T>& hs = p.home_spring[i];
  Vec3<T> f = hs.rest == T(0) ? (p.home[i] - xi) * hs.ks : elastic_force(xi, p.home[i], hs, ForceLaw::kHooke, T(0));
  for (int k = p.inc_begin[i]; k < p.inc_begin[i + 1]; ++k) {
    const HookeTerms<T>& s = p.hooke[p.inc[k]];
    const Vec3<T> d = p.pos[p.inc_other[k]] - xi;
    const T length = norm(d);
    if (!(length > std::numeric_limits<T>::min())) continue;
    f += d * (s.ks - s.ks_rest / length);  // ks (L - rest) / L along d
  }
  return f;
}

// Net spring force on node i if it were at `xi` (edge springs with their forward parameters and the
// home spring), elastic part only. O(degree). Hooke springs take a path without the law switch, and a
// Hooke home spring of rest length zero (the usual case, [0044]) is just ks (home - x): no square root.
template <class P>
inline Vec3<typename P::Scalar> static_net_force(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  using T = typename P::Scalar;
  if (p.law != ForceLaw::kHooke) {
    Vec3<T> f = elastic_force(xi, p.home[i], p.home_spring[i], p.law, p.power);
    for (int k = p.inc_begin[i]; k < p.inc_begin[i + 1]; ++k) {
      f += elastic_force(xi, p.pos[p.inc_other[k]], p.params[p.inc[k]], p.law, p.power);
    }
    return f;
  }
  return hooke_net_force(p, i, xi);
}

// Sum of stiffness bounds of every spring on node i at `xi` (a Gershgorin bound on its stiffness).
template <class P>
inline typename P::Scalar node_stiffness_bound(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  using T = typename P::Scalar;
  T k = stiffness_bound(xi, p.home[i], p.home_spring[i], p.law, p.power);
  for (int m = p.inc_begin[i]; m < p.inc_begin[i + 1]; ++m) {
    const int s = p.inc[m];
    k += stiffness_bound(xi, p.pos[p.other_end(s, i)], p.params[s], p.law, p.power);
  }
  return k;
}

// Everything one relaxation step of node i at `xi` needs, in a single walk over its springs:
// net elastic force, 3x3 stiffness block, the sum of stiffness bounds and the shortest spring.
template <typename T>
struct NodeTerms {
  Vec3<T> force{};
  Sym3<T> stiffness{};
  T bound = T(0);
  T shortest = std::numeric_limits<T>::infinity();
};

namespace detail {

// One spring's contribution to NodeTerms. `Power` selects the [0130] law at compile time, so the Hooke
// walk has no law switch and no pow() in it (the board's case).
template <bool Power, typename T>
inline void add_node_term(NodeTerms<T>& r, const Vec3<T>& xi, const Vec3<T>& xt, const SpringParams<T>& s, T power,
                          bool edge) {
  const Vec3<T> d = xt - xi;
  const T length = norm(d);
  if (edge) r.shortest = min_of(r.shortest, length);
  const T e = length - s.rest;
  T axial = s.ks;
  T force = s.ks * e;
  if constexpr (Power) {
    const T ae = std::fabs(e);
    const T pw = std::pow(ae, power - T(1));
    axial = power * s.ks * pw;
    force = s.ks * e * pw;
  }
  if (!(length > std::numeric_limits<T>::min() * T(1e6))) {
    // No direction: stiff like a rest-length-zero spring in every direction, no force.
    r.bound += max_of(axial, s.rest > T(0) ? std::fabs(force) / (T(0.1) * s.rest) : T(0));
    r.stiffness.add_iso_axial(s.ks, T(0), Vec3<T>{});
    return;
  }
  const T inv_length = T(1) / length;
  const T transverse = force * inv_length;
  // Bound of this spring's block: max(axial, |F| / max(L, rest/10)) (see stiffness_bound()).
  const T geo = length >= T(0.1) * s.rest ? std::fabs(transverse) : std::fabs(force) / (T(0.1) * s.rest);
  r.bound += max_of(axial, geo);
  const Vec3<T> u = d * inv_length;
  r.force += u * force;
  r.stiffness.add_iso_axial(transverse, axial - transverse, u);
}

template <bool Power, class P>
inline NodeTerms<typename P::Scalar> node_terms_law(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  using T = typename P::Scalar;
  NodeTerms<T> r;
  const SpringParams<T>& hs = p.home_spring[i];
  if (!Power && hs.rest == T(0)) {
    // Hooke home spring of rest length zero: force ks (home - x), block ks I, bound ks, exactly what the
    // general term gives, without the square root and division.
    r.force = (p.home[i] - xi) * hs.ks;
    r.stiffness.add_iso_axial(hs.ks, T(0), Vec3<T>{});
    r.bound = hs.ks;
  } else {
    add_node_term<Power>(r, xi, p.home[i], hs, p.power, false);
  }
  for (int m = p.inc_begin[i]; m < p.inc_begin[i + 1]; ++m) {
    add_node_term<Power>(r, xi, p.pos[p.inc_other[m]], p.params[p.inc[m]], p.power, true);
  }
  return r;
}

}  // namespace detail

template <class P>
inline NodeTerms<typename P::Scalar> node_terms(const P& p, int i, const Vec3<typename P::Scalar>& xi) {
  return p.law == ForceLaw::kPower ? detail::node_terms_law<true>(p, i, xi) : detail::node_terms_law<false>(p, i, xi);
}

// Net force on node i at its current position including the damping of equation (1) over one tick
// of length dt (dt <= 0: no damping). Uses the forward parameters, or the return half-springs when
// `use_return` is set (`with_home` then says whether the home spring counts, claims 43-44).
template <class P>
inline Vec3<typename P::Scalar> node_force(const P& p, int i, typename P::Scalar dt, bool use_return = false,
                                           bool with_home = true) {
  using T = typename P::Scalar;
  const bool damp = dt > T(0);
  Vec3<T> f{};
  if (with_home) {
    f = damp ? spring_force(p.pos[i], p.home[i], p.home_spring[i], p.home_prev_length[i], dt, static_cast<T*>(nullptr), p.law, p.power)
             : elastic_force(p.pos[i], p.home[i], p.home_spring[i], p.law, p.power);
  }
  for (int k = p.inc_begin[i]; k < p.inc_begin[i + 1]; ++k) {
    const int s = p.inc[k];
    const SpringParams<T>& sp = use_return ? p.ret[s] : p.params[s];
    const Vec3<T>& xt = p.pos[p.inc_other[k]];
    f += damp ? spring_force(p.pos[i], xt, sp, p.prev_length[s], dt, static_cast<T*>(nullptr), p.law, p.power)
              : elastic_force(p.pos[i], xt, sp, p.law, p.power);
  }
  return f;
}

// Nodes displaced from home by more than `eps`: after contact ends they are the originally displaced
// nodes of method 300 ([0106]). Writes at most `cap` patch indices; returns how many it found.
template <class P>
inline int displaced_nodes(const P& p, typename P::Scalar eps, int* out, int cap) {
  int n = 0;
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i]) continue;
    if (norm(p.pos[i] - p.home[i]) > eps) {
      if (n < cap) out[n] = i;
      ++n;
    }
  }
  return n;
}

}  // namespace hapticsim::core
