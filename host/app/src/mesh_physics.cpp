#include "hapticsim/app/mesh_physics.hpp"

#include <algorithm>
#include <cstdio>

#include "hapticsim/app/session_error.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::app {

physics::PropagationConfig propagation_config(const mesh::Scene& scene, double min_displacement) {
  physics::PropagationConfig pc;
  pc.integrator = static_cast<physics::Integrator>(static_cast<int>(scene.solver.integrator));
  pc.dt = scene.solver.dt;
  pc.substeps = static_cast<int>(scene.solver.substeps);
  pc.groups[0].min_displacement = min_displacement;
  return pc;
}

std::unique_ptr<ObjectPhysics> make_object_physics(const mesh::Scene& scene, std::size_t object,
                                                   const physics::PropagationConfig& config) {
  const auto& ob = scene.objects[object];
  auto op = std::make_unique<ObjectPhysics>();
  try {
    op->sys = physics::from_mesh(ob.mesh, physics::ForceLaw::kHooke, 2.0, {}, scene.file + ": object " + ob.name);
    op->prop = std::make_unique<physics::Propagator>(op->sys, config);
  } catch (const std::exception& e) {
    throw SessionError(scene.file + ": object[" + std::to_string(object) + "] '" + ob.name + "': " + e.what());
  }
  return op;
}

physics::StabilityDecision apply_scene_stability(const mesh::Scene& scene, const physics::PropagationConfig& config) {
  physics::StabilityDecision d;
  try {
    d = physics::scene_stability(scene, config);
  } catch (const std::exception& e) {
    throw SessionError(scene.file + ": stability: " + e.what());
  }
  std::fprintf(stderr, "hapticsim: stability: %s\n", d.message.c_str());
  if (d.action == physics::StabilityAction::kRefused) throw SessionError(d.message);
  return d;
}

MeshPhysics::MeshPhysics(mesh::Scene& scene)
    : scene_(scene), config_(apply_scene_stability(scene, propagation_config(scene, kMinDisplacement)).config) {
  for (std::size_t o = 0; o < scene_.objects.size(); ++o) objects_.push_back(make_object_physics(scene_, o, config_));
}

void MeshPhysics::propagate(std::size_t o, std::span<const std::uint32_t> nodes, std::span<const mesh::Vec3d> at) {
  auto& op = *objects_[o];
  op.prop->displace(nodes, at);
  (void)op.prop->step();
}

void MeshPhysics::release(std::size_t o) { objects_[o]->prop->release(); }

void MeshPhysics::rebuild(std::size_t o, std::span<const std::uint32_t> displaced) {
  objects_[o] = make_object_physics(scene_, o, config_);
  if (!displaced.empty()) objects_[o]->prop->activate(displaced);
}

void MeshPhysics::sync_mesh(std::size_t o) {
  auto& m = scene_.objects[o].mesh;
  const auto& sys = objects_[o]->sys;
  const std::size_t n = std::min(m.node_count(), sys.node_count());
  for (std::size_t i = 0; i < n; ++i) m.position[i] = sys.position[i];
  if (m.velocity.size() == m.node_count()) {
    for (std::size_t i = 0; i < n; ++i) m.velocity[i] = sys.velocity[i];
  }
}

bool MeshPhysics::stale(std::size_t o) const { return scene_.objects[o].mesh.node_count() != objects_[o]->sys.node_count(); }

}  // namespace hapticsim::app
