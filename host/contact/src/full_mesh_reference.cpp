#include "hapticsim/contact/full_mesh_reference.hpp"

#include <algorithm>
#include <cmath>

#include "hapticsim/physics/reference_solver.hpp"

namespace hapticsim::contact {

FullMeshReference::FullMeshReference(SpringMesh& mesh, ContactWorld& world, physics::SpringSystem system,
                                     ReferenceOptions opt)
    : mesh_(mesh), world_(world), sys_(std::move(system)), opt_(opt) {
  if (sys_.node_count() != mesh_.position.size()) {
    throw physics::PhysicsError("full-mesh reference: the system has " + std::to_string(sys_.node_count()) +
                                " nodes: expected the mesh's " + std::to_string(mesh_.position.size()));
  }
  for (std::size_t i = 0; i < mesh_.pinned.size(); ++i)
    if (mesh_.pinned[i] != 0) pinned_.push_back(static_cast<std::uint32_t>(i));
  world_.set_propagate(ContactWorld::Propagate{});  // no propagation inside a tick: the solve below is it
}

void FullMeshReference::equilibrium() {
  held_.clear();
  held_pos_.clear();
  for (const std::int32_t g : world_.held_nodes()) held_.push_back(static_cast<std::uint32_t>(g));
  for (const std::uint32_t g : pinned_)
    if (std::find(held_.begin(), held_.end(), g) == held_.end()) held_.push_back(g);
  for (const std::uint32_t g : held_) held_pos_.push_back(mesh_.position[g]);
  if (held_.empty()) {  // unloaded, nothing held: the equilibrium is the home configuration
    mesh_.position = mesh_.home;
    return;
  }
  // Warm start from the previous equilibrium: along a trajectory it is close, and a quasi-static
  // path stays on its branch.
  const physics::ReferenceResult rr =
      physics::solve_static_equilibrium_from(sys_, held_, held_pos_, mesh_.position, opt_.newton_rel_tol, 80);
  mesh_.position = rr.position;
}

ReferenceSample FullMeshReference::sample(ToolPointSession& s, const Vec3& tool_point, const Vec3& axis, double dt) {
  ReferenceSample out;
  double prev = 0;
  for (int round = 0; round < opt_.max_rounds; ++round) {
    out.point = world_.tick(s, tool_point, axis, round == 0 ? dt : 0.0);
    out.rounds = round + 1;
    if (!out.point.out.status.ok()) return out;
    if (!out.point.in_contact) {
      if (!at_rest_) {
        equilibrium();  // released: the unloaded equilibrium ([0106], converged)
        world_.refit();
        at_rest_ = true;
      }
      out.converged = true;
      return out;
    }
    at_rest_ = false;
    equilibrium();
    const double f = core::norm(out.point.out.force);
    if (round > 0 && std::fabs(f - prev) <= opt_.force_abs_tol + opt_.force_rel_tol * f) {
      out.converged = true;
      break;
    }
    prev = f;
  }
  return out;
}

}  // namespace hapticsim::contact
