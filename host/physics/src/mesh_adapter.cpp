#include "hapticsim/physics/mesh_adapter.hpp"

#include <algorithm>
#include <string>

namespace hapticsim::physics {

SpringSystem from_mesh(const mesh::Mesh& m, ForceLaw law, double power, std::span<const ExtraSpring> extra,
                       std::string_view source) {
  const std::size_t n = m.node_count();
  if (n == 0) throw PhysicsError(std::string(source) + ": the mesh has no nodes");
  SpringSystem s;
  s.law = law;
  s.power = power;
  s.position = m.position;
  s.prev_position = m.position;
  s.home = m.home;
  s.velocity = m.velocity.size() == n ? m.velocity : std::vector<Vec3d>(n);
  s.mass = m.mass;
  s.inv_mass.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.inv_mass[i] = 1.0 / m.mass[i];
  s.home_ks = m.home_ks;
  s.home_kd = m.home_kd;
  const std::size_t e = m.edge_count();
  for (std::size_t k = 0; k < e; ++k) {
    s.spring_i.push_back(m.hs_origin[2 * k]);
    s.spring_j.push_back(m.hs_origin[2 * k + 1]);
    s.ks.push_back(m.ks[k]);
    s.kd.push_back(m.kd[k]);
    s.rest.push_back(m.rest_length[k]);
  }
  s.edge_spring_count = e;
  for (std::size_t k = 0; k < extra.size(); ++k) {
    const ExtraSpring& x = extra[k];
    if (x.i >= n || x.j >= n || x.i == x.j) {
      throw PhysicsError(std::string(source) + ": extra[" + std::to_string(k) + "] = (" + std::to_string(x.i) + ", " +
                         std::to_string(x.j) + "): expected two distinct node indices < " + std::to_string(n));
    }
  }
  append_springs(s, extra);
  validate(s, source);
  build_adjacency(s);
  return s;
}

std::vector<std::vector<std::size_t>> scene_bodies(const mesh::Scene& scene) {
  const std::size_t n = scene.objects.size();
  std::vector<std::size_t> root(n);
  for (std::size_t o = 0; o < n; ++o) root[o] = o;
  auto find = [&](std::size_t o) {
    while (root[o] != o) o = root[o] = root[root[o]];
    return o;
  };
  for (const mesh::ConnectorSpring& c : scene.connector_springs) {
    if (c.object_a >= n || c.object_b >= n) continue;  // body_spring_system reports it
    const std::size_t a = find(c.object_a), b = find(c.object_b);
    if (a != b) root[std::max(a, b)] = std::min(a, b);
  }
  std::vector<std::vector<std::size_t>> bodies;
  std::vector<std::size_t> body_of_root(n, n);
  for (std::size_t o = 0; o < n; ++o) {
    const std::size_t r = find(o);
    if (body_of_root[r] == n) {
      body_of_root[r] = bodies.size();
      bodies.emplace_back();
    }
    bodies[body_of_root[r]].push_back(o);
  }
  return bodies;
}

SpringSystem body_spring_system(const mesh::Scene& scene, std::span<const std::size_t> objects) {
  if (objects.empty()) throw PhysicsError(scene.file + ": a body with no objects");
  constexpr std::size_t kOut = static_cast<std::size_t>(-1);
  std::vector<std::size_t> offset(scene.objects.size(), kOut);
  std::size_t nodes = 0;
  for (const std::size_t o : objects) {
    if (o >= scene.objects.size()) throw PhysicsError(scene.file + ": object " + std::to_string(o) + " does not exist");
    offset[o] = nodes;
    nodes += scene.objects[o].mesh.node_count();
  }
  std::vector<ExtraSpring> links;
  for (std::size_t k = 0; k < scene.connector_springs.size(); ++k) {
    const mesh::ConnectorSpring& c = scene.connector_springs[k];
    if (c.object_a >= offset.size() || c.object_b >= offset.size() || offset[c.object_a] == kOut || offset[c.object_b] == kOut) continue;
    if (c.node_a >= scene.objects[c.object_a].mesh.node_count() || c.node_b >= scene.objects[c.object_b].mesh.node_count()) {
      throw PhysicsError(scene.file + ": connector spring " + std::to_string(k) + " joins node " + std::to_string(c.node_a) +
                         " of '" + scene.objects[c.object_a].name + "' and node " + std::to_string(c.node_b) + " of '" +
                         scene.objects[c.object_b].name + "': expected nodes the meshes have");
    }
    links.push_back({static_cast<std::uint32_t>(offset[c.object_a] + c.node_a), static_cast<std::uint32_t>(offset[c.object_b] + c.node_b),
                     c.ks, c.kd, c.rest_length});
  }
  // [0130]: the material's spring law; one per body (a spring system has one law).
  const mesh::Material& first = scene.objects[objects.front()].material;
  const ForceLaw law = first.spring_power > 0 ? ForceLaw::kPower : ForceLaw::kHooke;
  const double power = first.spring_power > 0 ? first.spring_power : 2.0;
  SpringSystem all;
  all.law = law;
  all.power = power;
  for (const std::size_t o : objects) {
    if (scene.objects[o].material.spring_power != first.spring_power) {
      throw PhysicsError(scene.file + ": object '" + scene.objects[o].name + "' material.spring_power " +
                         std::to_string(scene.objects[o].material.spring_power) + ": expected the law of the objects it is joined to ('" +
                         scene.objects[objects.front()].name + "': " + std::to_string(first.spring_power) + ")");
    }
    const SpringSystem s = from_mesh(scene.objects[o].mesh, law, power, {}, scene.file + ": object " + scene.objects[o].name);
    const auto base = static_cast<std::uint32_t>(offset[o]);
    all.position.insert(all.position.end(), s.position.begin(), s.position.end());
    all.prev_position.insert(all.prev_position.end(), s.prev_position.begin(), s.prev_position.end());
    all.velocity.insert(all.velocity.end(), s.velocity.begin(), s.velocity.end());
    all.home.insert(all.home.end(), s.home.begin(), s.home.end());
    all.mass.insert(all.mass.end(), s.mass.begin(), s.mass.end());
    all.inv_mass.insert(all.inv_mass.end(), s.inv_mass.begin(), s.inv_mass.end());
    all.home_ks.insert(all.home_ks.end(), s.home_ks.begin(), s.home_ks.end());
    all.home_kd.insert(all.home_kd.end(), s.home_kd.begin(), s.home_kd.end());
    for (std::size_t k = 0; k < s.spring_count(); ++k) {
      all.spring_i.push_back(base + s.spring_i[k]);
      all.spring_j.push_back(base + s.spring_j[k]);
    }
    all.ks.insert(all.ks.end(), s.ks.begin(), s.ks.end());
    all.kd.insert(all.kd.end(), s.kd.begin(), s.kd.end());
    all.rest.insert(all.rest.end(), s.rest.begin(), s.rest.end());
  }
  all.edge_spring_count = all.spring_count();
  append_springs(all, links);
  validate(all, scene.file);
  build_adjacency(all);
  return all;
}

SpringSystem scene_spring_system(const mesh::Scene& scene) {
  if (scene.objects.empty()) throw PhysicsError(scene.file + ": the scene has no objects");
  std::vector<std::size_t> all(scene.objects.size());
  for (std::size_t o = 0; o < all.size(); ++o) all[o] = o;
  return body_spring_system(scene, all);
}

Bounds scene_bounds(const mesh::Scene& scene) {
  Vec3d lo{}, hi{};
  bool any = false;
  auto grow = [&](const Vec3d& p) {
    if (!core::is_finite(p)) return;
    lo = any ? Vec3d{std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)} : p;
    hi = any ? Vec3d{std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)} : p;
    any = true;
  };
  for (const mesh::SceneObject& o : scene.objects) {
    for (const Vec3d& p : o.mesh.home) grow(p);
    for (const Vec3d& p : o.mesh.position) grow(p);
  }
  if (!any) return Bounds{};
  const Vec3d ext = hi - lo;
  const double margin = std::max({ext.x, ext.y, ext.z, kMinBoundsMargin});
  const Vec3d m{margin, margin, margin};
  return Bounds{lo - m, hi + m};
}

PropagationConfig scene_propagation_config(const mesh::Scene& scene) {
  PropagationConfig pc;
  pc.bounds = scene_bounds(scene);
  pc.integrator = static_cast<Integrator>(static_cast<int>(scene.solver.integrator));
  pc.dt = scene.solver.dt;
  pc.substeps = static_cast<int>(scene.solver.substeps);
  pc.groups[0].min_displacement = scene.solver.min_displacement;
  pc.groups[0].min_force = scene.solver.min_force;
  pc.groups[0].max_level = scene.solver.max_level == 0 ? kNoLevelCap : scene.solver.max_level;
  return pc;
}

StabilityPolicy scene_stability_policy(const mesh::Scene& scene) {
  switch (scene.solver.policy) {
    case mesh::StabilityPolicy::kSubstep: return StabilityPolicy::kSubstep;
    case mesh::StabilityPolicy::kSwitchIntegrator: return StabilityPolicy::kSwitchIntegrator;
    case mesh::StabilityPolicy::kRefuse: return StabilityPolicy::kRefuse;
  }
  return StabilityPolicy::kRefuse;
}

StabilityDecision scene_stability(const mesh::Scene& scene, const PropagationConfig& config) {
  return apply_stability_policy(scene_spring_system(scene), config, scene_stability_policy(scene), kMaxPolicySubsteps, scene.file);
}

}  // namespace hapticsim::physics
