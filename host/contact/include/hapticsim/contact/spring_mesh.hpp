// The whole-mesh state the host-side contact code reads and writes, as flat arrays: node positions
// (current and home), masses and home springs; edge springs with their forward and return
// half-spring parameters; faces with their friction coefficients. The physics engine owns the real
// arrays; this struct is the seam (host/physics or hapticsim_mesh fill it, or point their arrays
// into it) so contact does not depend on their types.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/spring_force.hpp"
#include "hapticsim/contact/surface.hpp"

namespace hapticsim::contact {

using Params = core::SpringParams<double>;

struct SpringMesh {
  std::vector<Vec3> position, home;
  std::vector<double> mass;
  std::vector<Params> home_spring;
  std::vector<std::array<std::int32_t, 2>> edges;
  std::vector<Params> edge_params;  // the spring as the mesh defines it (drives displacement)
  std::vector<Params> edge_return;  // return half-springs ([0130]); empty: equal to edge_params
  std::vector<Triangle> triangles;
  std::vector<double> face_friction;  // empty: no friction
  // Nodes no technique may move (a patch's level-two ring downloaded as a JSON patch, a clamped
  // boundary): fixed in every region patch and held by the physics bridge. Empty: none; else one
  // flag (0/1) per node.
  std::vector<std::uint8_t> pinned;

  SurfaceView current() const { return {position, triangles}; }
  SurfaceView undeformed() const { return {home, triangles}; }
};

// Checks array sizes, indices and values; throws std::invalid_argument naming `source`, the field,
// the element index, the value and what was expected.
void validate_spring_mesh(const SpringMesh& m, const std::string& source);

// A mesh from a triangle surface: one edge spring per unique edge (rest length = home length),
// uniform material. For tests, benchmarks and simple scenes.
SpringMesh make_spring_mesh(const std::vector<Vec3>& positions, const std::vector<Triangle>& triangles, double ks,
                            double kd, double home_ks, double mass, double friction = 0);

// A flat nx x ny grid of cells of size h in the plane z (faces counter-clockwise from +z).
SpringMesh make_grid_mesh(int nx, int ny, double h, double z, double ks, double home_ks, double mass);

}  // namespace hapticsim::contact
