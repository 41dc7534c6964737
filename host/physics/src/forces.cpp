#include "hapticsim/physics/forces.hpp"

#include <algorithm>

#include "hapticsim/physics/energy.hpp"

namespace hapticsim::physics {

void all_forces(const SpringSystem& s, double dt, DampingModel model, std::span<Vec3d> out) {
  const std::size_t n = s.node_count();
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = detail::spring_force_on(s.position[i], s.home[i], -s.velocity[i], s.home[i] - s.prev_position[i],
                                     s.home_params(static_cast<std::uint32_t>(i)), dt, model, s.law, s.power);
  }
  const std::size_t m = s.spring_count();
  const std::uint32_t* si = s.spring_i.data();
  const std::uint32_t* sj = s.spring_j.data();
  for (std::size_t k = 0; k < m; ++k) {
    const std::uint32_t i = si[k];
    const std::uint32_t j = sj[k];
    const Vec3d f = detail::spring_force_on(s.position[i], s.position[j], s.velocity[j] - s.velocity[i],
                                            s.prev_position[j] - s.prev_position[i], {s.ks[k], s.kd[k], s.rest[k]},
                                            dt, model, s.law, s.power);
    out[i] += f;
    out[j] -= f;
  }
}

Vec3d elastic_node_force(const SpringSystem& s, std::uint32_t n) {
  const Vec3d xi = s.position[n];
  // With k_d = 0 neither dt nor the damping model matter; pass a unit dt.
  Vec3d f = detail::spring_force_on(xi, s.home[n], {}, {}, {s.home_ks[n], 0.0, 0.0}, 1.0, DampingModel::kVelocity, s.law,
                                    s.power);
  for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
    const std::uint32_t sp = s.adj_spring[k];
    f += detail::spring_force_on(xi, s.position[s.adj_node[k]], {}, {}, {s.ks[sp], 0.0, s.rest[sp]}, 1.0,
                                 DampingModel::kVelocity, s.law, s.power);
  }
  return f;
}

double potential_energy(const SpringSystem& s) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    e += spring_potential(s.home_ks[i], core::norm(s.position[i] - s.home[i]), s.law, s.power);
  }
  for (std::size_t k = 0; k < s.spring_count(); ++k) {
    const double len = core::norm(s.position[s.spring_j[k]] - s.position[s.spring_i[k]]);
    e += spring_potential(s.ks[k], len - s.rest[k], s.law, s.power);
  }
  return e;
}

double kinetic_energy(const SpringSystem& s) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.node_count(); ++i) e += 0.5 * s.mass[i] * core::norm_squared(s.velocity[i]);
  return e;
}

double region_energy(const SpringSystem& s, std::span<const std::uint32_t> nodes, std::span<std::uint8_t> mark) {
  double e = 0.0;
  for (const std::uint32_t n : nodes) mark[n] = 1;
  for (const std::uint32_t n : nodes) {
    e += 0.5 * s.mass[n] * core::norm_squared(s.velocity[n]);
    e += spring_potential(s.home_ks[n], core::norm(s.position[n] - s.home[n]), s.law, s.power);
    for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
      const std::uint32_t j = s.adj_node[k];
      // A spring between two region nodes is counted from its lower-numbered end only.
      if (mark[j] != 0 && j < n) continue;
      const std::uint32_t sp = s.adj_spring[k];
      const double len = core::norm(s.position[j] - s.position[n]);
      e += spring_potential(s.ks[sp], len - s.rest[sp], s.law, s.power);
    }
  }
  for (const std::uint32_t n : nodes) mark[n] = 0;
  return e;
}

}  // namespace hapticsim::physics
