// Method 500 (Fig. 10A) on the whole mesh, the host's job while a tool point is free.
//   Block 520: the motion-history bounding box (core/motion_box.hpp) over the uniform grid gives the
//              contact candidate nodes (list 502);
//   block 530: their faces (list 503, each once) and the watertight line-triangle test
//              (core/line_triangle.hpp) along the tool axis from the tool point. A contact event
//              ([0079]) is a face the axis leaves the surface through (outward normal along the
//              axis) with the tool point on or inside it (0 <= t <= reach); the nearest such face is
//              the current contact face and the crossing the tool-mesh intersection point 506. A
//              search with `approach` > 0 also takes faces up to that far ahead of a free tool point
//              (-approach <= t < 0), so a patch can reach the board before the tool touches; the face
//              nearest the tool point (smallest |t|) wins;
//   block 540 (face tracking in contact) is the core's, on the patch (core/face_tracking.hpp).
// Cost of a search: a grid query plus O(candidate faces) line tests; no allocation once warm.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/contact/face_adjacency.hpp"
#include "hapticsim/contact/surface.hpp"
#include "hapticsim/contact/uniform_grid.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::contact {

struct ContactHit {
  bool hit = false;
  std::int32_t face = -1;
  double t = 0;           // distance from the tool point along the axis (axis is unit)
  double bary[3]{};
  Vec3 point{};           // tool-mesh intersection point 506
};

// The block 530 test on one face: the line through the tool point along the unit axis (tool point -> handle)
// crosses it, leaving the surface (outward normal along the axis), at -approach <= t <= reach.
ContactHit test_face(const SurfaceView& s, std::int32_t face, const Vec3& tool_point, const Vec3& axis, double reach,
                     double approach = 0);

// Brute force over every face (the reference the broad phase must equal, and the benchmark
// baseline). If `box` is given only faces with a corner inside it count, as in blocks 520-530.
ContactHit find_contact_brute(const SurfaceView& s, const Vec3& tool_point, const Vec3& axis, double reach,
                              const Aabb* box = nullptr, double approach = 0);

class ContactSearch {
 public:
  // Builds the grid over the current positions (cell_size <= 0: the longest edge) and the
  // adjacency. Validates the surface first (std::invalid_argument naming `source`).
  void build(const SurfaceView& s, double cell_size = 0, const std::string& source = "surface");
  // The same with the adjacency taken from host/mesh's half-spring mesh (`topology` has the
  // triangles of `s`).
  void build(const SurfaceView& s, const mesh::Mesh& topology, double cell_size = 0,
             const std::string& source = "surface");
  // After a local edit of `topology` (a cut) whose triangles `s` has: `nodes` (every node whose faces, edges or
  // position the edit changed) and `faces` (every face whose corners it changed, the new ones included) go
  // into the adjacency, the nodes into the grid as loose nodes until the next refit, and the longest edge
  // takes the changed faces' edges. Queries then answer as after a build. O(nodes' degrees + faces).
  void update(const SurfaceView& s, const mesh::Mesh& topology, std::span<const std::int32_t> nodes,
              std::span<const std::int32_t> faces);
  // Rebuilds only the grid, for positions that moved (same array, same triangles). O(N).
  void refit(const SurfaceView& s);

  // Blocks 520-530 for a box around the tool point. Also fills candidate_nodes()/candidate_faces().
  // The box must hold a corner of every face the searched piece of the line can cross (the grid holds the
  // positions of the last build or refit).
  ContactHit find(const SurfaceView& s, const Aabb& box, const Vec3& tool_point, const Vec3& axis, double reach,
                  double approach = 0);

  std::span<const std::int32_t> candidate_nodes() const { return cand_nodes_; }
  std::span<const std::int32_t> candidate_faces() const { return cand_faces_; }
  const FaceAdjacency& adjacency() const { return adj_; }
  const UniformGrid& grid() const { return grid_; }
  double longest_edge() const { return longest_edge_; }

 private:
  void build_grid(const SurfaceView& s, double cell_size);

  UniformGrid grid_;
  FaceAdjacency adj_;
  double longest_edge_ = 0;
  std::vector<std::int32_t> cand_nodes_, cand_faces_;
  std::vector<std::uint32_t> face_stamp_;
  std::uint32_t stamp_ = 0;
};

}  // namespace hapticsim::contact
