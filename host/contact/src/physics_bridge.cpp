#include "hapticsim/contact/physics_bridge.hpp"

#include <string>

#include "hapticsim/physics/energy.hpp"

namespace hapticsim::contact {

physics::SpringSystem spring_system_from(const SpringMesh& m, std::string_view source) {
  validate_spring_mesh(m, std::string(source));
  physics::SpringSystem s;
  const std::size_t n = m.position.size();
  s.position = m.position;
  s.prev_position = m.position;
  s.velocity.assign(n, Vec3{});
  s.home = m.home;
  s.mass = m.mass;
  s.inv_mass.resize(n);
  s.home_ks.resize(n);
  s.home_kd.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.inv_mass[i] = 1.0 / m.mass[i];
    s.home_ks[i] = m.home_spring[i].ks;
    s.home_kd[i] = m.home_spring[i].kd;
  }
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    s.spring_i.push_back(static_cast<std::uint32_t>(m.edges[e][0]));
    s.spring_j.push_back(static_cast<std::uint32_t>(m.edges[e][1]));
    s.ks.push_back(m.edge_params[e].ks);
    s.kd.push_back(m.edge_params[e].kd);
    s.rest.push_back(m.edge_params[e].rest);
  }
  s.edge_spring_count = m.edges.size();
  physics::validate(s, source);
  physics::build_adjacency(s);
  return s;
}

PhysicsBridge::PhysicsBridge(SpringMesh& mesh, physics::SpringSystem system, const physics::PropagationConfig& config)
    : mesh_(mesh), sys_(std::make_unique<physics::SpringSystem>(std::move(system))) {
  if (sys_->node_count() != mesh_.position.size()) {
    throw physics::PhysicsError("physics bridge: the system has " + std::to_string(sys_->node_count()) +
                                " nodes: expected the mesh's " + std::to_string(mesh_.position.size()));
  }
  prop_ = std::make_unique<physics::Propagator>(*sys_, config);
  in_x_.assign(mesh_.position.size(), 0);
  for (std::size_t i = 0; i < mesh_.pinned.size(); ++i)
    if (mesh_.pinned[i] != 0) pinned_.push_back(static_cast<std::uint32_t>(i));
}

void PhysicsBridge::attach(ContactWorld& world) {
  world_ = &world;
  world.set_propagate([this](PropagateEvent ev, std::span<const std::int32_t> nodes, SpringMesh&) { on_event(ev, nodes); });
}

void PhysicsBridge::collect_held(std::span<const std::int32_t> extra) {
  for (const std::uint32_t g : x_) in_x_[g] = 0;
  x_.clear();
  x_pos_.clear();
  auto add = [&](std::uint32_t g) {
    if (in_x_[g] != 0) return;
    in_x_[g] = 1;
    x_.push_back(g);
    x_pos_.push_back(mesh_.position[g]);
  };
  for (const std::int32_t g : extra) add(static_cast<std::uint32_t>(g));
  if (world_ != nullptr) {
    for (const std::int32_t g : world_->held_nodes()) add(static_cast<std::uint32_t>(g));
  }
  for (const std::uint32_t g : pinned_) add(g);
}

void PhysicsBridge::on_event(PropagateEvent ev, std::span<const std::int32_t> nodes) {
  if (ev == PropagateEvent::kInContact) {
    // Block 310: the patch result is X, held while the wave runs outward (blocks 320-380).
    collect_held(nodes);
    prop_->displace(x_, x_pos_);
    prop_->step();
    write_back();
    return;
  }
  // [0106]: the released nodes start from where the technique left them, at rest, and relax; the
  // nodes other tool points still hold (and pinned ones) stay held.
  for (const std::int32_t g : nodes) {
    const auto i = static_cast<std::size_t>(g);
    sys_->position[i] = mesh_.position[i];
    sys_->prev_position[i] = mesh_.position[i];
    sys_->velocity[i] = Vec3{};
  }
  collect_held({});
  prop_->displace(x_, x_pos_);
  std::vector<std::uint32_t> freed;
  freed.reserve(nodes.size());
  for (const std::int32_t g : nodes)
    if (in_x_[static_cast<std::size_t>(g)] == 0) freed.push_back(static_cast<std::uint32_t>(g));
  prop_->activate(freed);
}

bool PhysicsBridge::step() {
  const bool running = prop_->step();
  write_back();
  return running;
}

void PhysicsBridge::write_back() {
  for (const std::uint32_t g : prop_->touched_nodes()) mesh_.position[g] = sys_->position[g];
}

double PhysicsBridge::energy() const { return physics::potential_energy(*sys_) + physics::kinetic_energy(*sys_); }

}  // namespace hapticsim::contact
