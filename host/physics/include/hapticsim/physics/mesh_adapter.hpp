// The bridge from the mesh library (hapticsim::mesh, the half-spring mesh of Fig. 9A) to the
// engine's flat SpringSystem: one spring per edge (edge e is half-springs 2e and 2e + 1, ks the full
// edge spring constant), the per-node home constants of [0044], plus optional mesh-connecting
// springs ([0130], e.g. the links of a layered organ). Built only when host/mesh is part of the build.
#pragma once

#include <span>
#include <string_view>

#include "hapticsim/mesh/mesh.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

// Copies positions, homes, velocities, masses and constants; p(n-1) = p. Throws PhysicsError (with
// `source`) on invalid constants or extra springs. O(N + E).
SpringSystem from_mesh(const mesh::Mesh& m, ForceLaw law = ForceLaw::kHooke, double power = 2.0,
                       std::span<const ExtraSpring> extra = {}, std::string_view source = "mesh");

}  // namespace hapticsim::physics
