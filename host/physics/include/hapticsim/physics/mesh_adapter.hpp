// The bridge from the mesh library (hapticsim::mesh, the half-spring mesh of Fig. 9A) to the
// engine's flat SpringSystem: one spring per edge (edge e is half-springs 2e and 2e + 1, ks the full
// edge spring constant), the per-node home constants of [0044], plus optional mesh-connecting
// springs ([0130], e.g. the links of a layered organ). Built only when host/mesh is part of the build.
#pragma once

#include <span>
#include <string_view>

#include "hapticsim/mesh/mesh.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/spring_system.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::physics {

// Copies positions, homes, velocities, masses and constants; p(n-1) = p. Throws PhysicsError (with
// `source`) on invalid constants or extra springs. O(N + E).
SpringSystem from_mesh(const mesh::Mesh& m, ForceLaw law = ForceLaw::kHooke, double power = 2.0,
                       std::span<const ExtraSpring> extra = {}, std::string_view source = "mesh");

// The whole scene as one system, for its stability: every object's nodes in scene order (object o's
// node i at the sum of the earlier objects' node counts plus i) and the mesh-connecting springs as
// extra springs. Connectors only add stiffness, so its bound also holds for each object alone.
// O(total nodes + edges + connectors).
SpringSystem scene_spring_system(const mesh::Scene& scene);

// The scene's solver settings (dt, substeps, integrator) as a propagation configuration, and its policy.
PropagationConfig scene_propagation_config(const mesh::Scene& scene);
StabilityPolicy scene_stability_policy(const mesh::Scene& scene);

// The load-time stability decision for `config` on the scene under the scene's own solver.policy, with
// the message starting with the scene file: what hapticsim-scene-info prints and the host applies.
// kRefused is returned, not thrown. O(explicit_step_bound on the scene system).
StabilityDecision scene_stability(const mesh::Scene& scene, const PropagationConfig& config);

}  // namespace hapticsim::physics
