// The simulated tool: one or more tool points on a tool axis ([0078], [0085]) and its kind.
// The axis is a unit vector pointing from the tool point back towards the handle, so "the tool axis
// extends from the tool point through the contact face" ([0079]) is a ray from the point along +axis.
#pragma once

#include "core/status.hpp"
#include "core/vec3.hpp"

namespace hapticsim::core {

enum class ToolKind : unsigned char {
  kBluntProbe = 0,  // deforms, never cuts ([0085])
  kGrasper = 1,     // two jaw points ([0014]); deforms
  kCuttingTool = 2, // deforms and cuts above the cutting force threshold ([0111]-[0112]), e.g. cautery
};

// A tool with up to MaxPoints tool points sharing one axis. Each point contacts the mesh on its own;
// the tool's haptic force is the sum over its points.
template <typename T, int MaxPoints = 4>
struct Tool {
  static_assert(MaxPoints >= 1, "a tool has at least one tool point");
  static constexpr int kMaxPoints = MaxPoints;

  ToolKind kind = ToolKind::kBluntProbe;
  Vec3<T> axis{T(0), T(0), T(1)};  // unit, tool point -> handle
  Vec3<T> points[MaxPoints]{};      // world positions of the tool points (set by the kinematics)
  int point_count = 1;
  T cut_threshold = T(0);           // normal force (N) above which a cutting tool cuts; 0: never

  // Checks the contract: finite points, a finite non-zero axis (normalised in place).
  Status normalise() {
    const T n = norm(axis);
    if (!is_finite(axis) || !(n > T(0))) return {StatusCode::kDegenerate, Field::kToolAxis, -1};
    axis = axis / n;
    if (point_count < 1 || point_count > MaxPoints) return {StatusCode::kBadIndex, Field::kToolPoint, point_count};
    for (int i = 0; i < point_count; ++i) {
      if (!is_finite(points[i])) return {StatusCode::kBadValue, Field::kToolPoint, i};
    }
    return {};
  }
};

}  // namespace hapticsim::core
