// Procedural surfaces, each with a resolution parameter. They return node and index arrays
// ([0033]-[0035]) for build_mesh(), so every generated surface goes through the same validation.
// Bad parameters throw MeshError (kBadParameter) naming the parameter ("generator.<name>").
#pragma once

#include <utility>
#include <vector>

#include "hapticsim/mesh/build.hpp"

namespace hapticsim::mesh {

struct Surface {
  std::vector<Vec3d> nodes;
  std::vector<Triangle> faces;
};

// Rectangular grid in the z = 0 plane centred on the origin, faces counter-clockwise seen from +z.
// nx * ny cells of width/nx by height/ny, (nx + 1)(ny + 1) nodes, 2 nx ny faces; the cell diagonal
// alternates like a chequerboard so the mesh has no preferred shear direction. 1 <= nx, ny <= 4096.
[[nodiscard]] Surface make_grid(unsigned nx, unsigned ny, double width, double height);

// The disc of Fig. 1A ([0022]) in the z = 0 plane, normals +z: a centre node and `rings` concentric
// rings, ring k holding 6k nodes at radius k * radius / rings, so triangles are close to equilateral.
// 1 + 3 rings (rings + 1) nodes, 6 rings^2 faces. 1 <= rings <= 1024.
[[nodiscard]] Surface make_disc(double radius, unsigned rings);

// Sphere from a regular icosahedron subdivided `subdivisions` times (each face into four), nodes on
// the sphere, faces counter-clockwise seen from outside. 10 * 4^s + 2 nodes, 20 * 4^s faces. s <= 9.
[[nodiscard]] Surface make_icosphere(double radius, unsigned subdivisions);

// A layered organ ([0130], fourth bullet: "multiple nested surface meshes interconnected by
// mesh-connecting springs"): an outer ellipsoid with semi-axes `radii` and an inner one scaled by
// inner_scale (0 < inner_scale < 1), same icosphere topology, and one connecting pair per node
// (outer node i, inner node i), radially between them.
struct LayeredOrgan {
  Surface outer, inner;
  std::vector<std::pair<Index, Index>> links;  // (outer node, inner node)
};
[[nodiscard]] LayeredOrgan make_layered_organ(const Vec3d& radii, double inner_scale, unsigned subdivisions);

// The same two layers for any closed surface (an organ read from an OBJ, [0130] fourth bullet): the inner
// surface is the outer one with every node moved `depth` m inwards along its area-weighted normal, same
// topology and orientation, one connecting pair per node. Throws MeshError (kBadParameter,
// "inner_depth") when depth is not > 0 or when it folds an inner face over (its normal turns against its
// outer face's: the organ is thinner than about twice the depth there), naming the face.
[[nodiscard]] LayeredOrgan make_inner_layer(const Surface& outer, double depth);

}  // namespace hapticsim::mesh
