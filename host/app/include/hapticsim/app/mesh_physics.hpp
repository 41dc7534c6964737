// The whole mesh's physics in the running host: one spring system and one method-300 propagator (Fig. 6,
// [0050]-[0066]) per scene object, built from the object's mesh as it is (positions, velocities, homes, per-edge
// and per-node constants) at start and again after every topology change, so a cut's new nodes and springs take
// part. The physics positions are the state; the scene's meshes are synced from them only where a mesh is read
// (patch building, cutting).
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/spring_system.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::app {

// One object's spring system and its propagator (which keeps a reference to the system: never moved).
struct ObjectPhysics {
  physics::SpringSystem sys;
  std::unique_ptr<physics::Propagator> prop;
};

// The scene's solver settings as a propagation configuration; nodes whose step moves less than
// `min_displacement` (m) stop ([0060]).
[[nodiscard]] physics::PropagationConfig propagation_config(const mesh::Scene& scene, double min_displacement);

// The scene's solver.policy applied to `config` against the engine's explicit step bound on the whole
// scene (the decision hapticsim-scene-info prints), logged as one line "hapticsim: stability: ..." on
// stderr. Throws SessionError when the policy refuses the scene.
[[nodiscard]] physics::StabilityDecision apply_scene_stability(const mesh::Scene& scene,
                                                               const physics::PropagationConfig& config);

// Throws SessionError naming the scene file, the object and the problem.
[[nodiscard]] std::unique_ptr<ObjectPhysics> make_object_physics(const mesh::Scene& scene, std::size_t object,
                                                                 const physics::PropagationConfig& config);

class MeshPhysics {
 public:
  // The host's own propagation stops at 0.1 um per step ([0060]): the wavefront then stays near the tool.
  static constexpr double kMinDisplacement = 1e-7;

  // Applies the scene's stability policy (apply_scene_stability) before building the objects' physics:
  // every object runs the decided integrator and substeps. Throws SessionError when it refuses.
  explicit MeshPhysics(mesh::Scene& scene);
  [[nodiscard]] const physics::PropagationConfig& config() const { return config_; }

  [[nodiscard]] std::size_t object_count() const { return objects_.size(); }
  [[nodiscard]] ObjectPhysics& object(std::size_t o) { return *objects_[o]; }
  [[nodiscard]] std::span<const mesh::Vec3d> positions(std::size_t o) const { return objects_[o]->sys.position; }

  // Block 310 then one host step of loop 301: `nodes` are the originally displaced nodes X at `at`.
  void propagate(std::size_t o, std::span<const std::uint32_t> nodes, std::span<const mesh::Vec3d> at);
  // Frees the held set of object o: it relaxes home on the following steps ([0106]).
  void release(std::size_t o);
  // Object o's mesh changed topology: its physics again from the mesh, `displaced` activated (the cut's new
  // nodes move first, [0115]).
  void rebuild(std::size_t o, std::span<const std::uint32_t> displaced);
  // The physics positions and velocities into object o's mesh.
  void sync_mesh(std::size_t o);
  // The mesh no longer has the node count the physics was built with.
  [[nodiscard]] bool stale(std::size_t o) const;

 private:
  mesh::Scene& scene_;
  physics::PropagationConfig config_;
  std::vector<std::unique_ptr<ObjectPhysics>> objects_;
};

}  // namespace hapticsim::app
