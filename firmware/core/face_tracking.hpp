// Block 540 of method 500 on the patch ([0084], [0108]-[0110]): while in contact, test only the
// current contact face, then its edge-neighbour faces (two shared nodes), then its node-neighbour
// faces (one shared node), on home or current positions as the technique asks ([0108]: sticky node
// and shrink face pull face nodes onto the tool point, so they decide on the undeformed mesh; push
// face keeps the tool on the face and may use the current one).
//
// The patch holds every face whose nodes are the contact face's nodes or their level-one nodes, so
// all node neighbours of the contact face are present. Cost: O(faces in the patch) to classify the
// neighbours (a few dozen compares), then at most that many line-triangle tests.
#pragma once

#include "core/line_triangle.hpp"
#include "core/patch.hpp"

namespace hapticsim::core {

template <typename T>
struct TrackResult {
  bool hit = false;      // false: contact ended (block 540 negative; method 300 takes over, [0106])
  bool changed = false;  // the contact face changed ([0107])
  int face = -1;
  LineTriangleHit<T> h{};
};

template <class P>
inline LineTriangleHit<typename P::Scalar> test_patch_face(const P& p, int f, const Vec3<typename P::Scalar>& tool_point,
                                                           const Vec3<typename P::Scalar>& axis, bool use_home,
                                                           typename P::Scalar t_min, typename P::Scalar reach) {
  const Vec3<typename P::Scalar>* x = use_home ? p.home : p.pos;
  return intersect_line_triangle(tool_point, axis, x[p.face_node[f][0]], x[p.face_node[f][1]], x[p.face_node[f][2]],
                                 t_min, reach, FaceSide::kAlongNormal);
}

// `t_min` <= 0 lets the tool point sit a little outside the face (numerical slop of push face,
// whose converged face passes through the tool point); `reach` bounds how deep the point may be.
template <class P>
inline TrackResult<typename P::Scalar> track_face(const P& p, int current, const Vec3<typename P::Scalar>& tool_point,
                                                  const Vec3<typename P::Scalar>& axis, bool use_home,
                                                  typename P::Scalar t_min, typename P::Scalar reach) {
  using T = typename P::Scalar;
  TrackResult<T> r;
  if (current < 0 || current >= p.face_count) return r;
  r.h = test_patch_face(p, current, tool_point, axis, use_home, t_min, reach);
  if (r.h.hit) {
    r.hit = true;
    r.face = current;
    return r;
  }
  // Edge neighbours first, then node neighbours; the nearest hit along the axis within a class wins.
  for (int wanted_shared = 2; wanted_shared >= 1; --wanted_shared) {
    for (int f = 0; f < p.face_count; ++f) {
      if (f == current) continue;
      int shared = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) shared += p.face_node[f][a] == p.face_node[current][b] ? 1 : 0;
      if (shared != wanted_shared) continue;
      const LineTriangleHit<T> h = test_patch_face(p, f, tool_point, axis, use_home, t_min, reach);
      if (h.hit && (!r.hit || h.t < r.h.t)) {
        r.hit = true;
        r.face = f;
        r.h = h;
      }
    }
    if (r.hit) break;
  }
  r.changed = r.hit;
  return r;
}

// Block 540 as the techniques use it. Whether contact continues is decided on the undeformed mesh
// (the tool point still below the home surface along the axis: [0108]); the contact face is then
// chosen on the home positions (sticky node, shrink face) or on the current positions when
// `face_on_current` (push face: the axis line, in both directions, through the deformed face).
// If the neighbourhood of the current face has no hit, every patch face is tried before contact is
// declared over, so a fast slide across several faces in one tick is not mistaken for a release.
template <typename T>
struct ContactTrack {
  bool in_contact = false;
  bool changed = false;
  int face = -1;
  T bary[3]{};
  Vec3<T> point{};  // tool-mesh intersection point (on the positions the face was chosen on)
};

// The current face's plane and barycentric dual basis on HOME positions, for the interior fast path of
// track_contact (the watertight test is the costly part of block 540 on the boards' tick). Home positions only
// change with a new patch, so the owner builds it once per contact face and must reset() it whenever the patch
// changes (a swap, a clear). A default one is empty.
template <typename T>
struct HomeFaceCache {
  int face = -1;
  Vec3<T> a{};         // first node's home position
  Vec3<T> n{};         // unit outward normal (b - a) x (c - a) / |...|
  Vec3<T> g1{}, g2{};  // dual basis: the weights of b and c of a point x in the plane are g1.(x - a), g2.(x - a)
  T t_margin{};        // 1e-4 of the longest edge from a: keeps the fast path off the reach limits
  bool valid = false;  // a non-degenerate face

  void reset() { face = -1; }

  template <class P>
  void build(const P& p, int f) {
    face = f;
    const int* fn = p.face_node[f];
    a = p.home[fn[0]];
    const Vec3<T> e1 = p.home[fn[1]] - a, e2 = p.home[fn[2]] - a;
    const T e11 = dot(e1, e1), e12 = dot(e1, e2), e22 = dot(e2, e2);
    const T det = e11 * e22 - e12 * e12;
    const Vec3<T> nn = cross(e1, e2);
    const T ln = norm(nn);
    valid = det > T(0) && ln > T(0) && std::isfinite(det) && std::isfinite(ln);
    if (!valid) return;
    n = nn / ln;
    g1 = (e1 * e22 - e2 * e12) / det;
    g2 = (e2 * e11 - e1 * e12) / det;
    t_margin = T(1e-4) * std::sqrt(max_of(e11, e22));
  }
};

namespace detail {

// The interior fast path of the home test of the current face: the axis line meets the face's plane at
// t in (margin, reach - margin) from the tool point, crossing along the normal, and all three weights are
// above 1e-4. Far from every edge, vertex and limit, the watertight test (line_triangle.hpp) gives the same
// hit: its edge functions and these weights differ by rounding (~1e-7 relative), three orders below the
// margins; on or near an edge (where the watertight tie-breaks matter) this returns false and the caller runs
// the watertight test. Cost: one division and the three weights, a fraction of the watertight test's.
template <class P>
inline bool fast_home_weights(const HomeFaceCache<typename P::Scalar>& c, const Vec3<typename P::Scalar>& tool_point,
                              const Vec3<typename P::Scalar>& axis, typename P::Scalar reach,
                              typename P::Scalar (&w)[3]) {
  using T = typename P::Scalar;
  if (!c.valid) return false;
  const T dn = dot(c.n, axis);
  if (!(dn > T(1e-3))) return false;  // grazing or against the normal: the watertight test decides
  const Vec3<T> rel = c.a - tool_point;
  const T t = dot(c.n, rel) / dn;
  if (!(t > c.t_margin && t < reach - c.t_margin)) return false;
  const Vec3<T> x = axis * t - rel;  // intersection point - a
  const T w1 = dot(c.g1, x), w2 = dot(c.g2, x);
  const T w0 = T(1) - w1 - w2;
  constexpr T kMargin = T(1e-4);
  if (!(w0 > kMargin && w1 > kMargin && w2 > kMargin)) return false;
  w[0] = w0;
  w[1] = w1;
  w[2] = w2;
  return true;
}

// The fast path's hit as a ContactTrack (what track_contact returns for it).
template <class P>
inline ContactTrack<typename P::Scalar> fast_home_track(const P& p, int face, const typename P::Scalar (&w)[3]) {
  const int* fn = p.face_node[face];
  // Every member given: a ContactTrack filled in after its default construction is zero-filled by a memset
  // call first.
  return ContactTrack<typename P::Scalar>{true, false, face, {w[0], w[1], w[2]},
                                          p.home[fn[0]] * w[0] + p.home[fn[1]] * w[1] + p.home[fn[2]] * w[2]};
}

// track_contact without the fast path: the watertight tests. Not inlined: its TrackResults would otherwise sit
// in the frame of every caller of track_contact, also on the fast path (fw_report.py checks the largest frame
// against the 1 KiB MPU stack guard).
template <class P>
[[gnu::noinline]] inline ContactTrack<typename P::Scalar> track_contact_watertight(const P& p, int current,
                                                                 const Vec3<typename P::Scalar>& tool_point,
                                                                 const Vec3<typename P::Scalar>& axis,
                                                                 bool face_on_current, typename P::Scalar reach) {
  using T = typename P::Scalar;
  ContactTrack<T> r;
  TrackResult<T> home = track_face(p, current, tool_point, axis, true, T(0), reach);
  if (!home.hit) {
    for (int f = 0; f < p.face_count && !home.hit; ++f) {
      const LineTriangleHit<T> h = test_patch_face(p, f, tool_point, axis, true, T(0), reach);
      if (h.hit) {
        home.hit = true;
        home.face = f;
        home.h = h;
      }
    }
  }
  if (!home.hit) return r;
  TrackResult<T> chosen = home;
  if (face_on_current) {
    const int start = current >= 0 ? current : home.face;
    const TrackResult<T> cur = track_face(p, start, tool_point, axis, false, -reach, reach);
    if (cur.hit) chosen = cur;
  }
  r.in_contact = true;
  r.face = chosen.face;
  r.changed = chosen.face != current;
  for (int k = 0; k < 3; ++k) r.bary[k] = chosen.h.bary[k];
  r.point = chosen.h.point;
  return r;
}

}  // namespace detail

// `cache` (optional): the caller's HomeFaceCache, used for the current face when the face is chosen on home
// positions (not push face on current positions).
template <class P>
inline ContactTrack<typename P::Scalar> track_contact(const P& p, int current, const Vec3<typename P::Scalar>& tool_point,
                                                      const Vec3<typename P::Scalar>& axis, bool face_on_current,
                                                      typename P::Scalar reach,
                                                      HomeFaceCache<typename P::Scalar>* cache = nullptr) {
  if (cache != nullptr && !face_on_current && current >= 0 && current < p.face_count) {
    if (cache->face != current) cache->build(p, current);
    typename P::Scalar w[3];
    if (detail::fast_home_weights<P>(*cache, tool_point, axis, reach, w)) return detail::fast_home_track(p, current, w);
  }
  return detail::track_contact_watertight(p, current, tool_point, axis, face_on_current, reach);
}

}  // namespace hapticsim::core
