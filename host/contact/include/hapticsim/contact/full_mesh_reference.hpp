// The converged whole-mesh contact force, the reference bounded board iterations and propagation
// settings are measured against (DESIGN.md "Report error against run time").
//
// Per sample the tool point gets one ContactWorld tick (block 530/540 and method 600 on the region
// patch with the technique iterated to convergence), then the static equilibrium of the WHOLE mesh
// with every constrained node (and pinned node) held where the technique put it (physics'
// Newton solver, relative residual 1e-12), then the tick is repeated at the same instant (dt = 0
// keeps the tool velocity for friction) until the force stops changing. For sticky node and shrink
// face the constrained nodes sit on the tool point, so the second round already agrees; push face
// targets depend on the face, so it takes a few rounds. Not in contact, the mesh goes back to its
// unloaded equilibrium (home, or the equilibrium with the pinned nodes held). Cost per round: one
// sparse factorisation of the whole mesh; this is a reference, not a real-time path.
#pragma once

#include <cstdint>
#include <vector>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::contact {

struct ReferenceOptions {
  int max_rounds = 40;             // tick + equilibrium rounds per sample
  double force_abs_tol = 1e-10;    // N: rounds stop when |F_k - F_k-1| <= abs + rel |F_k|
  double force_rel_tol = 1e-8;
  double newton_rel_tol = 1e-12;   // of physics::solve_static_equilibrium
};

struct ReferenceSample {
  PointResult point;
  int rounds = 0;
  bool converged = false;  // force settled (or not in contact)
};

class FullMeshReference {
 public:
  // `world` must be built on `mesh`; `system` numbers nodes like `mesh` (spring_system_from).
  // The reference replaces the world's propagate seam (it does its own whole-mesh solve).
  FullMeshReference(SpringMesh& mesh, ContactWorld& world, physics::SpringSystem system, ReferenceOptions opt = {});

  ReferenceSample sample(ToolPointSession& s, const Vec3& tool_point, const Vec3& axis, double dt);

 private:
  void equilibrium();

  SpringMesh& mesh_;
  ContactWorld& world_;
  physics::SpringSystem sys_;
  ReferenceOptions opt_;
  std::vector<std::uint32_t> pinned_, held_;
  std::vector<Vec3> held_pos_;
  bool at_rest_ = true;
};

}  // namespace hapticsim::contact
