// The whole mesh's physics in the running host: one spring system and one method-300 propagator (Fig. 6,
// [0050]-[0066]) per body, a body being the scene objects that mesh-connecting springs join ([0130]: a
// layered organ's outer and inner surface propagate as one system) or one object alone. Built from the meshes
// as they are (positions, velocities, homes, per-edge and per-node constants) at start and again after every
// topology change, so a cut's new nodes and springs take part. The physics positions are the state; the
// scene's meshes are synced from them only where a mesh is read (patch building, cutting). Callers speak of
// objects and object node indices; the body offset is applied here.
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

// One body's spring system and its propagator (which keeps a reference to the system: never moved).
struct BodyPhysics {
  std::vector<std::size_t> objects;  // scene objects in the body; objects[k]'s nodes start at offset[k]
  std::vector<std::size_t> offset;
  physics::SpringSystem sys;
  std::unique_ptr<physics::Propagator> prop;
  // The body's nodes propagate() may have moved since the mesh last got them (sync_mesh), each once.
  std::vector<std::uint32_t> moved;
  std::vector<std::uint8_t> moved_flag;  // per body node (grown on demand)
};

// The scene's solver.policy applied to `config` against the engine's explicit step bound on the whole
// scene (the decision hapticsim-scene-info prints), logged as one line "hapticsim: stability: ..." on
// stderr. Throws SessionError when the policy refuses the scene.
[[nodiscard]] physics::StabilityDecision apply_scene_stability(const mesh::Scene& scene,
                                                               const physics::PropagationConfig& config);

// Throws SessionError naming the scene file, the objects and the problem.
[[nodiscard]] std::unique_ptr<BodyPhysics> make_body_physics(const mesh::Scene& scene, std::span<const std::size_t> objects,
                                                             const physics::PropagationConfig& config);

// What a mesh node's connectors add where the board sees no far end, per node (N/m, N s/m), for the patch
// to fold into the node's home spring: each connector k_c in series with the far node's home spring k_h,
// k_c k_h / (k_c + k_h) (damping scaled alike).
// What the last rebuild() of an object changed, for the parts that mirror the mesh (contact search, the
// force reference): `everything`, or the object's nodes whose springs, constants, faces or data may differ
// from before (every node whose springs changed, the new nodes and the cut's displaced nodes among them).
struct TopologyChange {
  bool everything = true;
  std::vector<mesh::Index> nodes;
  std::size_t visited = 0;  // nodes rebuild()'s walk compared with the mesh (its cost, O(changed x degree))
};

struct ConnectorLoad {
  std::vector<double> ks;
  std::vector<double> kd;
};

class MeshPhysics {
 public:
  // The scene's solver settings (physics::scene_propagation_config: block 360's thresholds and level cap
  // from [solver]) with the scene's stability policy applied (apply_scene_stability) before building the
  // bodies' physics: every body runs the decided integrator and substeps. Throws SessionError when it refuses.
  explicit MeshPhysics(mesh::Scene& scene);
  // The bodies under `config` as given (a second copy, such as the force reference).
  MeshPhysics(mesh::Scene& scene, const physics::PropagationConfig& config);
  [[nodiscard]] const physics::PropagationConfig& config() const { return config_; }

  [[nodiscard]] std::size_t object_count() const { return body_of_.size(); }
  [[nodiscard]] std::size_t body_count() const { return bodies_.size(); }
  // The body object o belongs to, and where o's nodes start in it.
  [[nodiscard]] BodyPhysics& body(std::size_t o) { return *bodies_[body_of_[o]]; }
  [[nodiscard]] std::uint32_t offset(std::size_t o) const { return offset_[o]; }
  // The objects of o's body (o among them): a rebuild of o moves all their position views.
  [[nodiscard]] std::span<const std::size_t> body_objects(std::size_t o) const { return bodies_[body_of_[o]]->objects; }
  [[nodiscard]] std::span<const mesh::Vec3d> positions(std::size_t o) const;
  [[nodiscard]] const ConnectorLoad& connector_load(std::size_t o) const { return load_[o]; }
  // How far propagation reached ([0060]): the most nodes moving after one step, and the deepest
  // level of connectedness to the displaced set among them, over the run.
  [[nodiscard]] std::size_t peak_active_nodes() const { return peak_active_; }
  [[nodiscard]] std::uint32_t peak_level() const { return peak_level_; }

  // Block 310 then one host step of loop 301: `nodes` (of object o) are the originally displaced nodes X at `at`.
  void propagate(std::size_t o, std::span<const std::uint32_t> nodes, std::span<const mesh::Vec3d> at);
  // Frees the held set of o's body: it relaxes home on the following steps ([0106]).
  void release(std::size_t o);
  // Object o's mesh changed topology (a cut): its body's physics follows the mesh as it is now, `displaced`
  // (of o) activated with the nodes still moving (the cut's new nodes move first, [0115]). The mesh must
  // hold the physics state (sync_mesh before the cut; the cut only appends nodes and edits near its path).
  // Locally: from `displaced`, `seeds` and the new nodes, the nodes whose springs (by end nodes), spring
  // constants, homes, masses or home springs differ from the mesh, found by walking out from them while
  // they differ; their springs are added, retired or updated in place and their node data copied, and the
  // propagator restarts on the same system (Propagator::restart). Cost O(changed nodes x degree), never
  // O(mesh). The result equals rebuild_full() on a synced mesh (same springs, rest lengths and node data;
  // spring ids differ). A body of several objects (mesh-connecting springs) is rebuilt in full.
  void rebuild(std::size_t o, std::span<const std::uint32_t> displaced, std::span<const mesh::Index> seeds = {});
  // The same from the meshes as they are, every node and spring (sync_mesh the body's other objects first to
  // keep their state). O(body nodes + springs).
  void rebuild_full(std::size_t o, std::span<const std::uint32_t> displaced);
  // What the last rebuild of object o changed (everything after rebuild_full or at construction).
  [[nodiscard]] const TopologyChange& last_change(std::size_t o) const { return change_[o]; }
  // The physics positions and velocities into object o's mesh: of the nodes propagate() moved since the last
  // sync_mesh(o) (the propagator's touched region of every step, so a node it only evaluated is copied too);
  // every other node already holds the same in both (the physics was built or rebuilt from the mesh, or synced).
  // O(nodes moved since), never O(mesh) unless that many moved. Whoever moves the body's nodes other than
  // through propagate() (not this class's callers) must sync_mesh_all().
  void sync_mesh(std::size_t o);
  // Every node of object o copied. O(object nodes).
  void sync_mesh_all(std::size_t o);
  // The mesh no longer has the node count the physics was built with.
  [[nodiscard]] bool stale(std::size_t o) const;

 private:
  void build(std::size_t body, std::vector<std::size_t> objects);
  void to_body(std::size_t o, std::span<const std::uint32_t> nodes);
  bool sync_node(BodyPhysics& bp, const mesh::Mesh& m, std::uint32_t v);
  void note_moved(BodyPhysics& bp);

  mesh::Scene& scene_;
  physics::PropagationConfig config_;
  std::vector<std::unique_ptr<BodyPhysics>> bodies_;
  std::vector<std::size_t> body_of_;
  std::vector<std::uint32_t> offset_;
  std::vector<std::size_t> count_;  // object o's node count when its body was built
  std::vector<ConnectorLoad> load_;
  std::vector<std::uint32_t> scratch_;
  std::vector<TopologyChange> change_;
  std::vector<std::uint32_t> visit_, queue_, seen_springs_;  // rebuild(): per-node stamps, walk, matched springs
  std::uint32_t epoch_ = 0;
  std::size_t peak_active_ = 0;
  std::uint32_t peak_level_ = 0;
};

}  // namespace hapticsim::app
