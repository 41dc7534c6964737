// The line-triangle intersection test of blocks 530 and 540 (method 500, [0083]-[0084]), written so
// that a line through an edge or a vertex shared by faces of a consistently oriented mesh is found
// by exactly one of them ("watertight").
//
// How (after Woop, Benthin and Wald, "Watertight ray/triangle intersection", JCGT 2013). The
// vertices are translated by -o and sheared so that the line becomes the z axis; each vertex is
// transformed once, so a vertex shared by several faces is the same 2D point for all of them. The
// line meets the triangle where the 2D origin lies inside the projected triangle: the three 2D edge
// functions E(p, q) = p.x q.y - p.y q.x have one sign. Two faces sharing an edge traverse it in
// opposite directions, so watertightness needs E(q, p) == -E(p, q) *bit for bit*; floating point
// with fused multiply-adds (which compilers may form) does not promise that, so each edge is always
// evaluated in one canonical direction (lexicographically smaller 3D endpoint first) and negated
// for the face that runs the other way. Both faces then see exactly opposite values.
//
// When E is exactly zero (the line meets the edge or a vertex) the sign is taken from a symbolic
// perturbation of the origin by (e1, e2), e1 >> e2 > 0 infinitesimal ("simulation of simplicity"):
// E(p - e u, q - e u) = E(p, q) + e (q - p) x u, so the sign is that of the first non-zero of
// -(q - p).y and (q - p).x, again on the canonical edge. The perturbed line misses every edge and
// vertex, so it crosses exactly one of the two faces of an edge and one face of a fan around a
// vertex. Near (not at) a vertex the tiny transformed vertex is shared, and rounding can only move
// the decision between faces adjacent in angle, never drop or double it. A line parallel to an edge
// inside that edge is a miss for both faces (it lies in their planes: no single point).
//
// Cost: three vertex transforms (6 multiply-adds each) and three 2D cross products; divisions only
// for the shear and once the test passes.
#pragma once

#include <cmath>

#include "core/vec3.hpp"

namespace hapticsim::core {

// Which crossings count, relative to the face normal n = (b - a) x (c - a) (outward for a
// counter-clockwise face seen from outside).
enum class FaceSide : unsigned char {
  kAlongNormal = 0,    // d . n > 0: the line leaves the solid through this face (the contact test)
  kAgainstNormal = 1,  // d . n < 0
  kEither = 2,
};

template <typename T>
struct LineTriangleHit {
  bool hit = false;
  bool along_normal = false;  // d . n > 0
  T t{};                      // intersection = origin + t * direction
  T bary[3]{};                // barycentric weights of a, b, c (sum 1)
  Vec3<T> point{};
};

template <typename T>
constexpr bool lex_less(const Vec3<T>& p, const Vec3<T>& q) {
  if (p.x != q.x) return p.x < q.x;
  if (p.y != q.y) return p.y < q.y;
  return p.z < q.z;
}

namespace detail {

// The shear frame: axis kz is the largest component of d; kx, ky are swapped when d[kz] < 0 so the
// 2D edge functions keep the sign of d . n.
template <typename T>
struct ShearFrame {
  int kx, ky, kz;
  T sx, sy, sz;
  Vec3<T> o;
};

template <typename T>
constexpr T comp(const Vec3<T>& v, int k) {
  return k == 0 ? v.x : (k == 1 ? v.y : v.z);
}

template <typename T>
struct P2 {
  T x, y, z;  // sheared 2D position and scaled depth
};

template <typename T>
inline P2<T> shear(const ShearFrame<T>& f, const Vec3<T>& v) {
  const Vec3<T> a = v - f.o;
  const T az = comp(a, f.kz);
  return {comp(a, f.kx) - f.sx * az, comp(a, f.ky) - f.sy * az, f.sz * az};
}

// Edge function of the directed edge p->q and its sign with the tie-break, both exactly
// antisymmetric in (p, q). p3/q3 are the 3D endpoints (for the canonical order), p/q their images.
template <typename T>
struct EdgeValue {
  T w;
  int sign;
};

template <typename T>
inline EdgeValue<T> edge_value(const Vec3<T>& p3, const Vec3<T>& q3, const P2<T>& p, const P2<T>& q) {
  const bool swap = lex_less(q3, p3);
  const P2<T>& lo = swap ? q : p;
  const P2<T>& hi = swap ? p : q;
  const T w = lo.x * hi.y - lo.y * hi.x;
  int s = w > T(0) ? 1 : (w < T(0) ? -1 : 0);
  if (s == 0) {
    const T ey = -(hi.y - lo.y), ex = hi.x - lo.x;
    s = ey > T(0) ? 1 : (ey < T(0) ? -1 : (ex > T(0) ? 1 : (ex < T(0) ? -1 : 0)));
  }
  return swap ? EdgeValue<T>{-w, -s} : EdgeValue<T>{w, s};
}

}  // namespace detail

// Intersects the line origin + t*direction, t in [t_min, t_max], with triangle (a, b, c).
// `direction` need not be unit length; t is in units of |direction|. Degenerate (zero-area or
// edge-on) triangles and non-finite input never hit.
template <typename T>
inline LineTriangleHit<T> intersect_line_triangle(const Vec3<T>& origin, const Vec3<T>& direction, const Vec3<T>& a,
                                                  const Vec3<T>& b, const Vec3<T>& c, T t_min, T t_max,
                                                  FaceSide side = FaceSide::kEither) {
  LineTriangleHit<T> r;
  detail::ShearFrame<T> f;
  const T ax = std::fabs(direction.x), ay = std::fabs(direction.y), az = std::fabs(direction.z);
  f.kz = ax > ay ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  f.kx = (f.kz + 1) % 3;
  f.ky = (f.kx + 1) % 3;
  const T dz = detail::comp(direction, f.kz);
  if (!(std::fabs(dz) > T(0)) || !std::isfinite(dz)) return r;
  if (dz < T(0)) {
    const int tmp = f.kx;
    f.kx = f.ky;
    f.ky = tmp;
  }
  f.sx = detail::comp(direction, f.kx) / dz;
  f.sy = detail::comp(direction, f.ky) / dz;
  f.sz = T(1) / dz;
  f.o = origin;
  const detail::P2<T> pa = detail::shear(f, a), pb = detail::shear(f, b), pc = detail::shear(f, c);
  const auto e_ab = detail::edge_value(a, b, pa, pb);
  const auto e_bc = detail::edge_value(b, c, pb, pc);
  const auto e_ca = detail::edge_value(c, a, pc, pa);
  if (e_ab.sign == 0 || e_bc.sign == 0 || e_ca.sign == 0) return r;
  if (e_ab.sign != e_bc.sign || e_bc.sign != e_ca.sign) return r;
  const bool along = e_ab.sign > 0;
  if (side == FaceSide::kAlongNormal && !along) return r;
  if (side == FaceSide::kAgainstNormal && along) return r;
  const T sum = e_ab.w + e_bc.w + e_ca.w;  // all terms share one sign (or are zero)
  if (!(std::fabs(sum) > T(0)) || !std::isfinite(sum)) return r;
  // E(b,c) weighs a, E(c,a) weighs b, E(a,b) weighs c.
  const T wa = e_bc.w / sum, wb = e_ca.w / sum, wc = e_ab.w / sum;
  const T t = wa * pa.z + wb * pb.z + wc * pc.z;
  if (!(t >= t_min && t <= t_max)) return r;
  r.hit = true;
  r.along_normal = along;
  r.t = t;
  r.bary[0] = wa;
  r.bary[1] = wb;
  r.bary[2] = wc;
  r.point = a * wa + b * wb + c * wc;
  return r;
}

// Unnormalised face normal (b - a) x (c - a): outward for counter-clockwise faces, length = 2 * area.
template <typename T>
constexpr Vec3<T> face_normal(const Vec3<T>& a, const Vec3<T>& b, const Vec3<T>& c) {
  return cross(b - a, c - a);
}

// Unit normal, or zero for a degenerate face.
template <typename T>
inline Vec3<T> unit_face_normal(const Vec3<T>& a, const Vec3<T>& b, const Vec3<T>& c) {
  const Vec3<T> n = face_normal(a, b, c);
  const T l = norm(n);
  return l > T(0) && std::isfinite(l) ? n / l : Vec3<T>{};
}

}  // namespace hapticsim::core
