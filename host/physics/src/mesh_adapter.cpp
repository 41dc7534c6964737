#include "hapticsim/physics/mesh_adapter.hpp"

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

SpringSystem scene_spring_system(const mesh::Scene& scene) {
  if (scene.objects.empty()) throw PhysicsError(scene.file + ": the scene has no objects");
  std::vector<std::size_t> offset(scene.objects.size() + 1, 0);
  for (std::size_t o = 0; o < scene.objects.size(); ++o) offset[o + 1] = offset[o] + scene.objects[o].mesh.node_count();
  std::vector<ExtraSpring> links;
  links.reserve(scene.connector_springs.size());
  for (const mesh::ConnectorSpring& c : scene.connector_springs) {
    links.push_back({static_cast<std::uint32_t>(offset[c.object_a] + c.node_a), static_cast<std::uint32_t>(offset[c.object_b] + c.node_b),
                     c.ks, c.kd, c.rest_length});
  }
  SpringSystem all;
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    const SpringSystem s = from_mesh(scene.objects[o].mesh, ForceLaw::kHooke, 2.0, {}, scene.file + ": object " + scene.objects[o].name);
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

PropagationConfig scene_propagation_config(const mesh::Scene& scene) {
  PropagationConfig pc;
  pc.integrator = static_cast<Integrator>(static_cast<int>(scene.solver.integrator));
  pc.dt = scene.solver.dt;
  pc.substeps = static_cast<int>(scene.solver.substeps);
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
