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

template <class P>
inline ContactTrack<typename P::Scalar> track_contact(const P& p, int current, const Vec3<typename P::Scalar>& tool_point,
                                                      const Vec3<typename P::Scalar>& axis, bool face_on_current,
                                                      typename P::Scalar reach) {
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

}  // namespace hapticsim::core
