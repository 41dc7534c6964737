// How far a cut lies from the tool's path: the Hausdorff distance between two polylines (issue item "exact
// geometry": in the home configuration the cut polyline lies within 0.25 mean edge lengths of the tool's path
// projected on the surface), and the mean edge length it is measured in.
#pragma once

#include <span>

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::cutting {

// The symmetric Hausdorff distance between polylines a and b (points in order; one point is a point): the
// largest distance from a point of either to the other. Each segment is sampled at most `spacing` apart (its ends
// included), so the result is within spacing / 2 below the exact one. Infinity when either is empty.
[[nodiscard]] double hausdorff_distance(std::span<const mesh::Vec3d> a, std::span<const mesh::Vec3d> b, double spacing);

// The largest distance from a point of polyline a (sampled at most `spacing` apart) to polyline b: how far a
// strays from b. Infinity when either is empty.
[[nodiscard]] double directed_distance(std::span<const mesh::Vec3d> a, std::span<const mesh::Vec3d> b, double spacing);

// The distance from point p to polyline b (infinity for an empty b).
[[nodiscard]] double distance_to_polyline(const mesh::Vec3d& p, std::span<const mesh::Vec3d> b);

// The mean length of the mesh's edges in its home configuration (0 for a mesh without edges). O(edges).
[[nodiscard]] double mean_home_edge_length(const mesh::Mesh& m);

}  // namespace hapticsim::cutting
