// The mesh-quality report of a loaded surface, the same in C++ and in tools/hapticsim/scene_check.py
// (word for word; a test compares them): counts, slivers (smallest corner angle), edge lengths, open
// boundaries, components and genus. What the engine cannot run is an error at validation (build.hpp);
// this is what it can run but a user should know about.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "hapticsim/mesh/build.hpp"

namespace hapticsim::mesh {

struct MeshQuality {
  std::size_t nodes = 0, faces = 0, edges = 0;
  double min_angle_deg = 180.0;  // smallest corner angle of any face
  std::size_t min_angle_face = 0;
  std::size_t sliver_faces = 0;  // faces with a corner under kSliverAngleDeg
  double edge_min = 0, edge_mean = 0, edge_max = 0;
  std::size_t edge_min_a = 0, edge_min_b = 0;  // the nodes of the shortest edge
  std::size_t boundary_edges = 0, boundary_loops = 0, components = 0;
  long genus = 0;  // total over components: (2 C - (V - E + F) - B) / 2
};

inline constexpr double kSliverAngleDeg = 10.0;  // a corner under this is a sliver
inline constexpr double kShortEdgeShare = 0.1;   // an edge under this share of the mean is warned about

// Of a valid surface (build_mesh accepted it). Edges in order of first appearance walking the faces.
// O(N + F log F).
[[nodiscard]] MeshQuality mesh_quality(std::span<const Vec3d> nodes, std::span<const Triangle> faces);

// "quality: 1170 nodes, 2336 faces, 3504 edges, min angle 21.4 deg, edges 0.0012 .. 0.0031 m (mean 0.0022),
// closed, 1 component(s), genus 0" (three significant digits).
[[nodiscard]] std::string format_quality(const MeshQuality& q);

// The warnings (without the "warning: " prefix), each naming `where` first: slivers, a short edge.
[[nodiscard]] std::vector<std::string> quality_warnings(const MeshQuality& q, const std::string& where);

}  // namespace hapticsim::mesh
