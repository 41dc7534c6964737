// Method 500 (Fig. 10A) over every object of the scene, on the physics positions: per object host/contact's
// ContactSearch (block 520's uniform grid, [0081]; block 530's watertight line test), queried with the
// motion-shaped box of [0080] (core/motion_box.hpp: longer along the tool's motion, larger when it moves fast).
//
// The grid holds the positions of its last refit, so the box is grown by how far a node may have drifted since
// (max_drift, m; the caller refits at least that often) and by the longest edge (a face can cross the line
// with every corner an edge length away from it). Cost per query: the cells the box covers and the faces of
// the nodes in them; refit O(N) per object; rebuild after a topology change O(N + F log F).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/motion_box.hpp"
#include "hapticsim/contact/contact_search.hpp"
#include "hapticsim/contact/patch_region.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::app {

struct SceneHit {
  bool hit = false;
  std::size_t object = 0;
  mesh::Index face = mesh::kNone;
  double t = 0;  // m along the axis (tool point -> handle) from the tool point: > 0 pressed in, < 0 still ahead
  std::array<double, 3> bary{};
  mesh::Vec3d point{};
};

class SceneContact {
 public:
  explicit SceneContact(double max_drift = 0.005) : max_drift_(max_drift) {}

  // Every object's search over `positions[o]` (which must stay where they are until the next rebuild).
  void build(const mesh::Scene& scene, std::span<const std::span<const mesh::Vec3d>> positions);
  // Object o's topology changed: its triangles, adjacency and grid again.
  void rebuild(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions);
  // Object o's topology changed locally (MeshPhysics::rebuild's `change`): the faces around the changed nodes,
  // the faces the edit appended or dropped and their corners go into the triangles, the adjacency, the patch
  // selection's edge lists and the grid (as loose nodes until the next refit); `change.everything`: rebuild().
  // Answers as rebuild() would. O(changed nodes x degree), never O(mesh).
  void update(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions, const TopologyChange& change);
  // The positions moved (same topology): every grid again.
  void refit();

  // The tool's motion for the box of [0080] (t in s).
  void track_motion(const mesh::Vec3d& tool_point, double t);

  // The face nearest the tool point that the line along the unit-normalised `axis` (tool point -> handle)
  // leaves the surface through, with -approach <= t <= reach, over every object; ties to the lower object.
  [[nodiscard]] SceneHit find(const mesh::Vec3d& tool_point, const mesh::Vec3d& axis, double reach, double approach);

  // The local patch's extent around face `face` of object o (host/contact's one patch selection).
  void region(std::size_t o, mesh::Index face, contact::PatchRegion& out);

  [[nodiscard]] std::size_t face_count(std::size_t o) const { return obj_[o].tris.size(); }
  [[nodiscard]] std::size_t last_candidates() const { return last_candidates_; }

 private:
  struct PerObject {
    std::vector<contact::Triangle> tris;
    std::span<const mesh::Vec3d> pos;
    contact::ContactSearch search;
    contact::PatchRegionFinder regions;
    double longest_edge = 0;
  };
  double max_drift_;
  std::vector<PerObject> obj_;
  core::MotionHistory<double> motion_{};
  double last_motion_t_ = 0;
  core::MotionBoxParams<double> box_{};
  std::size_t last_candidates_ = 0;
  std::vector<std::uint32_t> node_mark_, face_mark_;  // update(): stamps
  std::uint32_t epoch_ = 0;
  std::vector<std::int32_t> nodes_, faces_;
};

// A surface point for a scripted tool to press, on the up-facing face (+z) of the first object nearest its
// centroid seen from above: inside that face off its centre (so the tool starts on no node or edge), or
// exactly on its first node ("node"), or in the middle of its first edge ("edge"). For the demo, the fidelity
// benchmark and the tests.
enum class ContactKind : std::uint8_t { kFace = 0, kNode = 1, kEdge = 2 };
[[nodiscard]] mesh::Vec3d suggest_contact_point(const mesh::Scene& scene, ContactKind kind = ContactKind::kFace);

}  // namespace hapticsim::app
