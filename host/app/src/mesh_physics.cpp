#include "hapticsim/app/mesh_physics.hpp"

#include <algorithm>
#include <cstdio>

#include "hapticsim/app/session_error.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::app {

std::unique_ptr<BodyPhysics> make_body_physics(const mesh::Scene& scene, std::span<const std::size_t> objects,
                                               const physics::PropagationConfig& config) {
  auto bp = std::make_unique<BodyPhysics>();
  bp->objects.assign(objects.begin(), objects.end());
  std::size_t n = 0;
  std::string names;
  for (const std::size_t o : objects) {
    bp->offset.push_back(n);
    n += scene.objects[o].mesh.node_count();
    names += (names.empty() ? "object[" : ", object[") + std::to_string(o) + "] '" + scene.objects[o].name + "'";
  }
  try {
    bp->sys = objects.size() == 1 ? physics::from_mesh(scene.objects[objects[0]].mesh, physics::ForceLaw::kHooke, 2.0, {},
                                                       scene.file + ": object " + scene.objects[objects[0]].name)
                                  : physics::body_spring_system(scene, objects);
    bp->prop = std::make_unique<physics::Propagator>(bp->sys, config);
  } catch (const std::exception& e) {
    throw SessionError(scene.file + ": " + names + ": " + e.what());
  }
  return bp;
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
    : MeshPhysics(scene, apply_scene_stability(scene, physics::scene_propagation_config(scene)).config) {}

MeshPhysics::MeshPhysics(mesh::Scene& scene, const physics::PropagationConfig& config) : scene_(scene), config_(config) {
  const std::size_t n = scene_.objects.size();
  body_of_.assign(n, 0);
  offset_.assign(n, 0);
  count_.assign(n, 0);
  load_.resize(n);
  for (const auto& objects : physics::scene_bodies(scene_)) {
    for (const std::size_t o : objects) body_of_[o] = bodies_.size();
    bodies_.emplace_back();
    build(bodies_.size() - 1, objects);
  }
}

void MeshPhysics::build(std::size_t b, std::vector<std::size_t> objects) {
  bodies_[b] = make_body_physics(scene_, objects, config_);
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const std::size_t o = objects[k];
    offset_[o] = static_cast<std::uint32_t>(bodies_[b]->offset[k]);
    count_[o] = scene_.objects[o].mesh.node_count();
    load_[o].ks.assign(count_[o], 0.0);
    load_[o].kd.assign(count_[o], 0.0);
  }
  // Each connector seen from one end: in series with the home spring that holds its far end (the far
  // layer moves with the pressed one, so its edge springs add little); a far end without one adds nothing.
  auto add = [&](std::size_t obj, mesh::Index node, std::size_t far_obj, mesh::Index far_node, const mesh::ConnectorSpring& c) {
    const auto& far = scene_.objects[far_obj].mesh;
    if (body_of_[obj] != b || node >= load_[obj].ks.size() || far_node >= far.node_count()) return;
    const double kh = far.home_ks[far_node];
    const double share = kh > 0 ? kh / (c.ks + kh) : 0.0;
    load_[obj].ks[node] += c.ks * share;
    load_[obj].kd[node] += c.kd * share;
  };
  for (const mesh::ConnectorSpring& c : scene_.connector_springs) {
    add(c.object_a, c.node_a, c.object_b, c.node_b, c);
    add(c.object_b, c.node_b, c.object_a, c.node_a, c);
  }
}

std::span<const mesh::Vec3d> MeshPhysics::positions(std::size_t o) const {
  const BodyPhysics& bp = *bodies_[body_of_[o]];
  return std::span<const mesh::Vec3d>(bp.sys.position).subspan(offset_[o], count_[o]);
}

void MeshPhysics::to_body(std::size_t o, std::span<const std::uint32_t> nodes) {
  scratch_.resize(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) scratch_[k] = offset_[o] + nodes[k];
}

void MeshPhysics::propagate(std::size_t o, std::span<const std::uint32_t> nodes, std::span<const mesh::Vec3d> at) {
  auto& bp = body(o);
  if (offset_[o] == 0) {
    bp.prop->displace(nodes, at);
  } else {
    to_body(o, nodes);
    bp.prop->displace(scratch_, at);
  }
  (void)bp.prop->step();
  const auto active = bp.prop->active_nodes();
  if (active.size() < peak_active_) return;
  peak_active_ = active.size();
  for (const std::uint32_t n : active) {
    const std::uint32_t l = bp.prop->level(n);
    if (l != physics::kNoLevelCap) peak_level_ = std::max(peak_level_, l);  // a node relaxing with no level
  }
}

void MeshPhysics::release(std::size_t o) { body(o).prop->release(); }

void MeshPhysics::rebuild(std::size_t o, std::span<const std::uint32_t> displaced) {
  // The nodes still moving keep moving in the new system (an inner layer relaxing while the outer one is cut):
  // each as (object, node of the object), renumbered by the new offsets after the build.
  const BodyPhysics& old = body(o);
  std::vector<std::pair<std::size_t, std::uint32_t>> moving;
  for (const std::uint32_t n : old.prop->active_nodes()) {
    for (std::size_t k = 0; k < old.objects.size(); ++k) {
      const std::size_t q = old.objects[k];
      if (n >= old.offset[k] && n < old.offset[k] + count_[q]) {
        moving.emplace_back(q, static_cast<std::uint32_t>(n - old.offset[k]));
        break;
      }
    }
  }
  build(body_of_[o], old.objects);
  to_body(o, displaced);
  for (const auto& [q, local] : moving)
    if (local < count_[q]) scratch_.push_back(offset_[q] + local);
  if (!scratch_.empty()) body(o).prop->activate(scratch_);
}

void MeshPhysics::sync_mesh(std::size_t o) {
  auto& m = scene_.objects[o].mesh;
  const auto& sys = body(o).sys;
  const std::size_t n = std::min(m.node_count(), count_[o]);
  const std::size_t base = offset_[o];
  for (std::size_t i = 0; i < n; ++i) m.position[i] = sys.position[base + i];
  if (m.velocity.size() == m.node_count()) {
    for (std::size_t i = 0; i < n; ++i) m.velocity[i] = sys.velocity[base + i];
  }
}

bool MeshPhysics::stale(std::size_t o) const { return scene_.objects[o].mesh.node_count() != count_[o]; }

}  // namespace hapticsim::app
