#include "hapticsim/mesh/stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hapticsim::mesh {

std::vector<double> node_stiffness(const Mesh& m) {
  std::vector<double> k(m.home_ks.begin(), m.home_ks.end());
  for (std::size_t e = 0; e < m.edge_count(); ++e) {
    k[m.hs_origin[2 * e]] += m.ks[e];
    k[m.hs_origin[2 * e + 1]] += m.ks[e];
  }
  return k;
}

StabilityReport check_stability(const Scene& scene, std::size_t worst_count) {
  std::vector<std::vector<double>> k;
  k.reserve(scene.objects.size());
  for (const SceneObject& o : scene.objects) k.push_back(node_stiffness(o.mesh));
  for (const ConnectorSpring& c : scene.connector_springs) {
    k[c.object_a][c.node_a] += c.ks;
    k[c.object_b][c.node_b] += c.ks;
  }
  StabilityReport r;
  r.dt_crit = std::numeric_limits<double>::infinity();
  const auto worse = [](const NodeStability& a, const NodeStability& b) { return a.dt_crit < b.dt_crit; };
  for (std::size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const Mesh& m = scene.objects[oi].mesh;
    for (std::size_t v = 0; v < m.node_count(); ++v) {
      const double kk = k[oi][v];
      const double dt = kk > 0 ? 2.0 * std::sqrt(m.mass[v] / kk) : std::numeric_limits<double>::infinity();
      r.dt_crit = std::min(r.dt_crit, dt);
      const NodeStability ns{static_cast<Index>(oi), static_cast<Index>(v), m.mass[v], kk, dt};
      // Keep the worst_count smallest in a sorted vector: worst_count is tiny.
      if (r.worst.size() < worst_count || (worst_count > 0 && worse(ns, r.worst.back()))) {
        r.worst.insert(std::upper_bound(r.worst.begin(), r.worst.end(), ns, worse), ns);
        if (r.worst.size() > worst_count) r.worst.pop_back();
      }
    }
  }
  r.step = scene.solver.dt / scene.solver.substeps;
  r.bound_applies = scene.solver.integrator != Integrator::kImplicitEuler;
  if (std::isfinite(r.dt_crit) && r.dt_crit > 0) {
    const double need = std::floor(scene.solver.dt / r.dt_crit) + 1.0;
    r.substeps_needed = need > 1e9 ? 1000000000u : static_cast<unsigned>(need);
  }
  r.passes = !r.bound_applies || r.step < r.dt_crit;
  return r;
}

}  // namespace hapticsim::mesh
