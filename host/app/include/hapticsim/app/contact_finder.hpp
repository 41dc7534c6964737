// Global contact search while the tool is free (method 500, Fig. 10A, blocks 520-530): the line through
// the tool point along the tool axis against the faces of every object, with the watertight core test
// (firmware/core/line_triangle.hpp) the board uses too. Brute force over faces: O(F) per query, which is
// what a free tool costs the host (a few us on the example scenes); host/contact's broad phase is the
// seam for large meshes.
#pragma once
#include <cstdint>
#include <vector>

#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::app {

struct ContactHit {
  bool hit = false;
  std::size_t object = 0;
  mesh::Index face = mesh::kNone;
  double distance = 0;  // m along -axis from the tool point to the face (negative: the point is below it)
  mesh::Vec3d point{};
};

// `axis` points from the tool point to the handle; the tool touches what lies along -axis. Faces from
// `behind` m behind the point (it may already be inside) to `ahead` m ahead count; the nearest to the
// tool point wins.
[[nodiscard]] ContactHit find_contact(const std::vector<mesh::SceneObject>& objects, const mesh::Vec3d& tool_point,
                                      const mesh::Vec3d& axis, double ahead, double behind);

// A surface point for a scripted tool to press: the centre of the face nearest the first object's
// centroid seen from above (+z), lifted to the face. For the demo and the tests.
[[nodiscard]] mesh::Vec3d suggest_contact_point(const mesh::Scene& scene);

}  // namespace hapticsim::app
