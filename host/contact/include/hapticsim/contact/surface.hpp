// The flat view of a triangle surface the contact search works on: node positions and
// counter-clockwise triangles (outward normals), as plain arrays so the search does not depend on
// the mesh library's types. hapticsim_mesh's Mesh::position / face_nodes map onto it directly.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "core/vec3.hpp"

namespace hapticsim::contact {

using Vec3 = core::Vec3<double>;
using Triangle = std::array<std::int32_t, 3>;

struct SurfaceView {
  std::span<const Vec3> positions;
  std::span<const Triangle> triangles;
};

// Checks indices and coordinates; throws std::invalid_argument naming `source`, the field, the
// element index, the bad value and what was expected.
void validate_surface(const SurfaceView& s, const std::string& source);

}  // namespace hapticsim::contact
