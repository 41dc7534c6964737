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
    s.spring_i.push_back(x.i);
    s.spring_j.push_back(x.j);
    s.ks.push_back(x.ks);
    s.kd.push_back(x.kd);
    s.rest.push_back(x.rest);
  }
  validate(s, source);
  build_adjacency(s);
  return s;
}

}  // namespace hapticsim::physics
