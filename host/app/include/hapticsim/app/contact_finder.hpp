// Global contact search while the tool is free (method 500, Fig. 10A, blocks 520-530): the line through
// the tool point along the tool axis against the faces near it, with the watertight core test
// (firmware/core/line_triangle.hpp) the board uses too.
//
// ContactFinder is the broad phase (block 520, [0081] voxels): one host/contact UniformGrid per object
// over a snapshot of its node positions and the node -> faces lists of host/contact's FaceAdjacency.
// A query takes the box around the searched piece of the line, grown by the longest edge (a face can
// cross the line with every corner an edge length away from it) plus the drift allowed since the
// snapshot, collects the faces of the nodes in it (each once) and line-tests them on the CURRENT
// positions. The grid's cells are half that padding wide, so a query covers a few dozen cells. Cost: O(cells covered + candidate faces) per query instead of O(F); refit() is O(N) and is
// called at a low rate (the drift bound) and after every topology change (rebuild()).
// find_contact() is the brute-force reference the tests compare with and the benchmark's baseline.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/contact/face_adjacency.hpp"
#include "hapticsim/contact/uniform_grid.hpp"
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
// tool point wins. Brute force over every face of every object: O(F).
[[nodiscard]] ContactHit find_contact(const std::vector<mesh::SceneObject>& objects, const mesh::Vec3d& tool_point,
                                      const mesh::Vec3d& axis, double ahead, double behind);

// The same search on explicit current positions per object (`positions[o]` has the object's node
// count), brute force. For callers whose positions live outside the mesh (the physics state).
[[nodiscard]] ContactHit find_contact(const std::vector<mesh::SceneObject>& objects,
                                      std::span<const std::span<const mesh::Vec3d>> positions,
                                      const mesh::Vec3d& tool_point, const mesh::Vec3d& axis, double ahead,
                                      double behind);

class ContactFinder {
 public:
  // `max_drift` (m): how far a node may move from the snapshot before refit() must be called; the
  // caller keeps that promise (the host refits at a low rate and after every cut).
  explicit ContactFinder(double max_drift = 0.005) : max_drift_(max_drift) {}

  // Snapshots every object's positions (`positions[o]`) and builds its grid and face lists. O(N + F log F).
  void build(const std::vector<mesh::SceneObject>& objects, std::span<const std::span<const mesh::Vec3d>> positions);
  // Object o's topology changed (a cut): its face lists and grid again. O(N_o + F_o log F_o).
  void rebuild(std::size_t o, const mesh::Mesh& m, std::span<const mesh::Vec3d> positions);
  // Positions moved (same topology): new snapshot and grid for object o. O(N_o).
  void refit(std::size_t o, std::span<const mesh::Vec3d> positions);

  // As find_contact(), on the current `positions`; equal to it while no node drifted more than
  // max_drift from the snapshot. No allocation once the scratch vectors have grown.
  [[nodiscard]] ContactHit find(const std::vector<mesh::SceneObject>& objects,
                                std::span<const std::span<const mesh::Vec3d>> positions, const mesh::Vec3d& tool_point,
                                const mesh::Vec3d& axis, double ahead, double behind);

  // Faces line-tested by the last find() (for the benchmark and the tests).
  [[nodiscard]] std::size_t last_candidates() const { return last_candidates_; }
  [[nodiscard]] double max_drift() const { return max_drift_; }

 private:
  struct PerObject {
    std::vector<contact::Vec3> snapshot;  // the grid's positions (UniformGrid keeps a view of them)
    std::vector<contact::Triangle> tris;
    contact::UniformGrid grid;
    contact::FaceAdjacency adj;
    double longest_edge = 0;
    std::vector<std::uint32_t> stamp;
    std::uint32_t epoch = 0;
  };
  double max_drift_;
  std::vector<PerObject> obj_;
  std::vector<std::int32_t> nodes_;
  std::size_t last_candidates_ = 0;
};

// A surface point for a scripted tool to press: the centre of the face nearest the first object's
// centroid seen from above (+z), lifted to the face. For the demo and the tests.
[[nodiscard]] mesh::Vec3d suggest_contact_point(const mesh::Scene& scene);

}  // namespace hapticsim::app
