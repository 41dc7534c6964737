// Blocks 650/655: from the spring forces on the contacted node(s) to the force the hand feels.
//  - combination over several contacted nodes ([0099], [0101]);
//  - the component normal to the surface ([0095]) and the force rendered from it (ForceRendering);
//  - Coulomb friction from the face's coefficient while sliding ([0130], fifth bullet);
//  - the cutting decision and the feedback drop while cutting ([0112]);
//  - the value a force bar chart shows ([0027]).
// All O(1) and branch-light; the reaction on the tool is the net spring force on the contacted node
// (the tissue pushes the tool the way its springs pull the node).
#pragma once

#include <cmath>

#include "core/vec3.hpp"

namespace hapticsim::core {

enum class ForceCombine : unsigned char {
  kAverage = 0,      // [0101] weight 1/3 each: literal, but jumps when the face changes
  kBarycentric = 1,  // weights b_i / sum b_j^2 (distance weighting by the intersection point):
                     // consistent with push_face_targets, equals the single-node force at a
                     // vertex, and continuous across edges (the node left behind has weight 0)
  kSum = 2,          // all nodes count fully: the total force the tool holds the face with
};

template <typename T>
inline Vec3<T> combine_forces(const Vec3<T>* f, const T* bary, int n, ForceCombine how) {
  Vec3<T> r{};
  if (n <= 0) return r;
  if (n == 1) return f[0];
  switch (how) {
    case ForceCombine::kAverage:
      for (int i = 0; i < n; ++i) r += f[i];
      return r / static_cast<T>(n);
    case ForceCombine::kBarycentric: {
      T s2 = T(0);
      for (int i = 0; i < n; ++i) s2 += bary[i] * bary[i];
      if (!(s2 > T(0))) return r;
      for (int i = 0; i < n; ++i) r += f[i] * (bary[i] / s2);
      return r;
    }
    case ForceCombine::kSum:
      for (int i = 0; i < n; ++i) r += f[i];
      return r;
  }
  return r;
}

// Signed normal component along the unit outward normal n: positive pushes the tool out.
template <typename T>
constexpr T normal_component(const Vec3<T>& f, const Vec3<T>& unit_normal) {
  return dot(f, unit_normal);
}

// What the hand feels of the spring force (block 655). [0095] feeds back the normal component of the net
// spring force: kNormal renders that component along the contact face's outward unit normal, so the spring
// force's tangential part (a sticky node beside the tool point, a sheared patch) reaches no motor. kVector
// renders the whole net spring force, tangential part included. Friction ([0130]) is added to either: it is
// tangential by nature.
enum class ForceRendering : unsigned char {
  kNormal = 0,
  kVector = 1,
};

// The rendered spring force: `normal` (= normal_component(spring, unit_normal)) along unit_normal, or `spring`.
template <typename T>
constexpr Vec3<T> rendered_force(const Vec3<T>& spring, const Vec3<T>& unit_normal, T normal, ForceRendering how) {
  return how == ForceRendering::kVector ? spring : unit_normal * normal;
}

// Regularised Coulomb friction on a tool sliding with velocity v over a face with outward normal n,
// pressed with normal force fn (N, >= 0 when pushing). Opposes the tangential velocity with magnitude
// mu * fn; the factor |v_t| / (|v_t| + v_eps) removes the zero-speed discontinuity, which the
// motors would otherwise turn into chatter. O(1).
template <typename T>
inline Vec3<T> friction_force(const Vec3<T>& v, const Vec3<T>& unit_normal, T fn, T mu, T v_eps) {
  if (!(mu > T(0)) || !(fn > T(0)) || !is_finite(v)) return Vec3<T>{};
  const Vec3<T> vt = v - unit_normal * dot(v, unit_normal);
  const T s = norm(vt);
  if (!(s > T(0))) return Vec3<T>{};
  return vt * (-mu * fn / (s + v_eps));
}

// [0112]: a cutting tool cuts when the normal force passes its threshold (0 disables).
template <typename T>
constexpr bool should_cut(bool cutting_tool, T threshold, T fn) {
  return cutting_tool && threshold > T(0) && fn > threshold;
}

// [0027] force bar chart: the pressed normal force as a fraction of full scale, clamped to [0, 1].
template <typename T>
constexpr T force_bar_fraction(T fn, T full_scale) {
  if (!(full_scale > T(0)) || !(fn > T(0))) return T(0);
  return fn >= full_scale ? T(1) : fn / full_scale;
}

}  // namespace hapticsim::core
