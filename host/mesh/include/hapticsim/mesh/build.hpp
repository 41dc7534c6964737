// Building a Mesh from a node array and an index array ([0033]-[0035]) with full validation.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/mesh/issue.hpp"
#include "hapticsim/mesh/material.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

using Triangle = std::array<Index, 3>;

// The variable-length index array of [0035]: faces delimited by -1, e.g. the tetrahedron of Fig. 3A is
// {0,1,3,-1, 0,3,2,-1, 0,2,1,-1, 1,2,3} (a trailing -1 is allowed). A face of more than three nodes is
// split into a fan (v0, vi, vi+1), so it should be convex. Issues (kBadDelimitedIndex) name the
// position in the array: a face with fewer than three nodes, a negative value other than -1, a value
// that does not fit an Index. O(size).
[[nodiscard]] std::vector<Triangle> triangles_from_delimited(std::span<const std::int64_t> indices,
                                                             std::vector<Issue>& issues);

// Every check of the input, without building: material, NaN/Inf coordinates, out-of-range indices,
// zero-area faces (repeated or collinear corners, relative tolerance 1e-12 on the squared area),
// duplicate faces (same three nodes in any order), non-manifold edges (> 2 faces), inconsistent
// orientation (two faces running along an edge the same way), non-manifold nodes (two boundary
// fans meeting at a node) and unused nodes. Returns at most kMaxIssues issues, in that order of checks.
// O(N + F log F) time, O(N + F) memory.
[[nodiscard]] std::vector<Issue> validate_input(std::span<const Vec3d> nodes, std::span<const Triangle> faces,
                                                const Material& mat);

// Validates and builds. Positions and homes are the given nodes, velocities zero, masses and home
// springs from the material, rest lengths k_r * |home(Vi) - home(Vj)|. Edges are numbered in order of
// first appearance walking the faces and their corners; the half-spring of edge e that was met first
// in a face is 2e (so face_spring[f] follows the input order). Throws MeshError(ctx, issues) listing
// what is wrong; on success check_invariants(result) is empty. O(N + F log F) time.
[[nodiscard]] Mesh build_mesh(std::span<const Vec3d> nodes, std::span<const Triangle> faces, const Material& mat,
                              const Context& ctx = {});
// The same from the -1 delimited form of [0035].
[[nodiscard]] Mesh build_mesh_delimited(std::span<const Vec3d> nodes, std::span<const std::int64_t> indices,
                                        const Material& mat, const Context& ctx = {});

}  // namespace hapticsim::mesh
