// The bridge from the mesh library (hapticsim::mesh, the half-spring mesh of Fig. 9A) to the
// engine's flat SpringSystem: one spring per edge (edge e is half-springs 2e and 2e + 1, ks the full
// edge spring constant), the per-node home constants of [0044], plus optional mesh-connecting
// springs ([0130], e.g. the links of a layered organ). Built only when host/mesh is part of the build.
#pragma once

#include <cstddef>
#include <span>
#include <vector>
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

// The objects that mesh-connecting springs join into one body ([0130]: a layered organ's two surfaces),
// each body's objects in ascending scene order; an object without connectors is a body of its own.
// Every object is in exactly one body. O(objects + connectors).
std::vector<std::vector<std::size_t>> scene_bodies(const mesh::Scene& scene);

// The given objects as one system: objects[k]'s node i at the sum of the node counts of objects[0..k)
// plus i, and every mesh-connecting spring whose two ends are among them as an extra spring. Throws
// PhysicsError naming the scene file when a connector names a node the object's mesh no longer has.
// O(the objects' nodes + edges + connectors).
SpringSystem body_spring_system(const mesh::Scene& scene, std::span<const std::size_t> objects);

// The whole scene as one system (body_spring_system of every object in scene order), for its stability.
// Connectors only add stiffness, so its bound also holds for each body and object alone.
SpringSystem scene_spring_system(const mesh::Scene& scene);

// Where the scene's nodes may go while it runs: the box of every node's home and position at load, grown on
// every side by its largest extent (at least kMinBoundsMargin). No press or cut carries tissue that far,
// while an exploding run gets there within a few steps: the propagation's run-time bounds guard. O(N).
inline constexpr double kMinBoundsMargin = 0.01;  // m
Bounds scene_bounds(const mesh::Scene& scene);

// The scene's solver settings (dt, substeps, integrator, block 360's thresholds and level cap) and its
// bounds as a propagation configuration, and its policy.
PropagationConfig scene_propagation_config(const mesh::Scene& scene);
StabilityPolicy scene_stability_policy(const mesh::Scene& scene);

// The load-time stability decision for `config` on the scene under the scene's own solver.policy, with
// the message starting with the scene file: what hapticsim-scene-info prints and the host applies.
// kRefused is returned, not thrown. O(explicit_step_bound on the scene system).
StabilityDecision scene_stability(const mesh::Scene& scene, const PropagationConfig& config);

}  // namespace hapticsim::physics
