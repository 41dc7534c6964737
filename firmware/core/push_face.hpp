// The desired push face node locations ([0100]): where the three nodes of the contact face must go
// so that the tool point touches the face without penetrating it.
//
// With b the barycentric weights of the tool-mesh intersection point X = sum b_i x_i and D = p - X
// (p the tool point; D lies along the tool axis), moving node i by c_i * D puts the face point with
// the same weights at X + D * sum b_i c_i, which is p when sum b_i c_i = 1. Of all such moves the
// smallest (least squares over the three nodes) is
//     c_i = b_i / sum_j b_j^2,
// so a node moves in proportion to its weight: the node nearest the intersection moves most
// ([0089], "determined by some suitable metric (e.g. distance) ... subject to the constraint").
// At a vertex (b = 1, 0, 0) only that node moves, fully: the technique meets the sticky node there,
// and across an edge the weight of the node left behind goes to zero, so the targets (and the
// force) are continuous when the tool slides from face to face.
#pragma once

#include "core/vec3.hpp"

namespace hapticsim::core {

template <typename T>
inline void push_face_targets(const Vec3<T> (&x)[3], const T (&bary)[3], const Vec3<T>& tool_point,
                              Vec3<T> (&target)[3]) {
  const Vec3<T> intersection = x[0] * bary[0] + x[1] * bary[1] + x[2] * bary[2];
  const Vec3<T> d = tool_point - intersection;
  const T s2 = bary[0] * bary[0] + bary[1] * bary[1] + bary[2] * bary[2];  // >= 1/3 for weights summing to 1
  for (int i = 0; i < 3; ++i) target[i] = x[i] + d * (bary[i] / s2);
}

// The same with some of the three nodes held where they are (`fixed`: ring nodes, whose position the host
// sets): the free nodes move by their own share, c_i = b_i / sum_j b_j^2 over all three, and the fixed
// nodes' share is left to the host (meeting the constraint with the free nodes alone, b_i / sum_{j free}
// b_j^2, would move a free node of small weight by D / b_i). Nothing moves with no weight on a free node.
template <typename T>
inline void push_face_targets(const Vec3<T> (&x)[3], const T (&bary)[3], const Vec3<T>& tool_point,
                              const bool (&fixed)[3], Vec3<T> (&target)[3]) {
  const Vec3<T> intersection = x[0] * bary[0] + x[1] * bary[1] + x[2] * bary[2];
  const Vec3<T> d = tool_point - intersection;
  T s2 = T(0), free_weight = T(0);
  for (int i = 0; i < 3; ++i) {
    s2 += bary[i] * bary[i];
    free_weight += fixed[i] ? T(0) : bary[i];
  }
  const bool none = !(s2 > T(0)) || !(free_weight > T(0));
  for (int i = 0; i < 3; ++i) target[i] = (fixed[i] || none) ? x[i] : x[i] + d * (bary[i] / s2);
}

}  // namespace hapticsim::core
