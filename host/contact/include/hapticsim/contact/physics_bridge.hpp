// The seam between contact and the deformation engine (host/physics): method 300 (Fig. 6) beyond
// the region patch, on the whole mesh.
//
// While a tool point is in contact, every ContactWorld tick hands the patch's free nodes (the
// "originally displaced nodes" of [0093], the technique just moved them) to the bridge, which holds
// them, with every node a tool point holds and every pinned node, as the displaced set X of block
// 310, and runs one host step of the Propagator: the wave moves outward level by level, the level-two
// ring included, and the next tick reads the ring where the engine put it. So step 640 of method 600
// ("propagation with the sticky node held") runs on the whole mesh. When contact ends the released
// nodes are freed into the active set ([0106]) and relax home through method 300 on later step()
// calls. Positions are mirrored between the SpringMesh (what contact reads and writes) and the
// SpringSystem (what physics integrates): only the nodes the propagation touched are copied, so the
// cost per tick is O(patch + active region), independent of the mesh size.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/spring_mesh.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::contact {

// The physics system for a SpringMesh, node i = node i and spring s = edge s (home springs with rest
// length 0, [0037]). Throws physics::PhysicsError naming `source` on bad constants. O(N + E).
physics::SpringSystem spring_system_from(const SpringMesh& m, std::string_view source = "mesh");

class PhysicsBridge {
 public:
  // `system` numbers nodes like `mesh` (spring_system_from(mesh), or physics::from_mesh of the Mesh
  // the SpringMesh came from). Keeps references to `mesh`; owns the system and the propagator.
  PhysicsBridge(SpringMesh& mesh, physics::SpringSystem system, const physics::PropagationConfig& config);
  PhysicsBridge(const PhysicsBridge&) = delete;
  PhysicsBridge& operator=(const PhysicsBridge&) = delete;

  // Makes this bridge the world's propagate seam (world must use the same mesh).
  void attach(ContactWorld& world);

  // One host step of method 300 without a contact tick (after a release, or between ticks of a
  // slower contact loop); copies the moved nodes into the mesh. Returns true while nodes still move.
  bool step();

  physics::Propagator& propagator() { return *prop_; }
  const physics::SpringSystem& system() const { return *sys_; }
  // Kinetic + spring potential energy of the whole system (O(N); tests and reports).
  double energy() const;

 private:
  void on_event(PropagateEvent ev, std::span<const std::int32_t> nodes);
  void collect_held(std::span<const std::int32_t> extra);
  void write_back();

  SpringMesh& mesh_;
  ContactWorld* world_ = nullptr;
  std::unique_ptr<physics::SpringSystem> sys_;
  std::unique_ptr<physics::Propagator> prop_;
  std::vector<std::uint32_t> x_;      // block 310 set X
  std::vector<Vec3> x_pos_;
  std::vector<std::uint8_t> in_x_;
  std::vector<std::uint32_t> pinned_;
};

}  // namespace hapticsim::contact
