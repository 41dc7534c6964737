// The few flat meshes the physics tests, benchmarks and reports are built on, generated in this one
// place: a square grid, a disc cut from a triangular lattice, and the tetrahedron of Fig. 3A / Fig. 5.
// (Scenes from files come through the hapticsim::mesh adapter.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

struct TriangleMesh {
  std::vector<Vec3d> positions;
  std::vector<Triangle> triangles;
};

// nx * ny nodes in the z = 0 plane, spacing `edge` (m), each square split by alternating diagonals so
// the mesh has no preferred direction on average. Node (ix, iy) has index iy * nx + ix. O(nx ny).
TriangleMesh make_grid(std::uint32_t nx, std::uint32_t ny, double edge);

// The nodes of a triangular lattice (edge length `edge`) within `radius` of the origin, z = 0, with
// every lattice triangle whose three corners are inside. Node 0 is the centre.
TriangleMesh make_disc(double radius, double edge);

// A square grid or a disc with about `nodes` nodes (the report sizes 10k, 100k, 1M).
TriangleMesh make_grid_with_nodes(std::size_t nodes, double edge);
TriangleMesh make_disc_with_nodes(std::size_t nodes, double edge);

// The tetrahedron 210 of Fig. 3A: V0 at the apex, V1..V3 the base, unit-ish edges.
TriangleMesh make_tetrahedron(double edge);

// The node nearest to `p` (first one on ties). O(N).
std::uint32_t nearest_node(const TriangleMesh& mesh, const Vec3d& p);

}  // namespace hapticsim::physics
