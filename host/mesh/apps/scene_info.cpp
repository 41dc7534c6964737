// hapticsim-scene-info: load a scene, validate it, print per-object mesh statistics, the
// mesh-connecting springs and the explicit-integration stability check (DESIGN.md "Numerics").
// Exit 0: valid scene (and its dt passes, or its policy copes). 1: usage. 2: invalid scene.
// 3: dt fails the bound under policy "refuse".
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/mesh/stability.hpp"
#include "hapticsim/mesh/stats.hpp"

using namespace hapticsim::mesh;

namespace {

void print_object(const SceneObject& o) {
  const MeshStats s = compute_stats(o.mesh);
  std::printf("object '%s': %s\n", o.name.c_str(), o.source.c_str());
  std::printf("  nodes %zu, edge springs %zu (half-springs %zu), faces %zu, boundary edges %zu in %zu loop(s), V-E+F %ld\n",
              s.nodes, s.edges, s.half_springs, s.faces, s.boundary_edges, s.boundary_loops, s.euler_characteristic);
  std::printf("  edge length min %.6g m, mean %.6g m, max %.6g m\n", s.edge_min, s.edge_mean, s.edge_max);
  std::printf("  mass %.6g kg (%.6g kg per node), bbox (%.4g, %.4g, %.4g) .. (%.4g, %.4g, %.4g) m\n", s.total_mass,
              o.material.node_mass, s.bbox_min.x, s.bbox_min.y, s.bbox_min.z, s.bbox_max.x, s.bbox_max.y, s.bbox_max.z);
  std::printf("  material ks %.6g N/m, kd %.6g N s/m, kr %.6g, home ks %.6g N/m, home kd %.6g N s/m, cut %.6g N, friction %.6g\n",
              o.material.ks, o.material.kd, o.material.kr, o.material.home_ks, o.material.home_kd, o.material.cut_force_threshold,
              o.material.friction);
}

void print_connectors(const Scene& sc) {
  if (sc.connector_springs.empty()) {
    std::printf("mesh-connecting springs: none\n");
    return;
  }
  // Group consecutive springs of the same object pair (that is how the loader emits them).
  std::size_t i = 0;
  while (i < sc.connector_springs.size()) {
    const ConnectorSpring& c0 = sc.connector_springs[i];
    std::size_t j = i;
    double lmin = c0.rest_length, lmax = c0.rest_length;
    while (j < sc.connector_springs.size() && sc.connector_springs[j].object_a == c0.object_a &&
           sc.connector_springs[j].object_b == c0.object_b) {
      lmin = std::min(lmin, sc.connector_springs[j].rest_length);
      lmax = std::max(lmax, sc.connector_springs[j].rest_length);
      ++j;
    }
    std::printf("mesh-connecting springs '%s' <-> '%s': %zu, rest length %.6g .. %.6g m, ks %.6g N/m, kd %.6g N s/m\n",
                sc.objects[c0.object_a].name.c_str(), sc.objects[c0.object_b].name.c_str(), j - i, lmin, lmax, c0.ks, c0.kd);
    i = j;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SCENE.toml\n", argc > 0 ? argv[0] : "hapticsim-scene-info");
    return 1;
  }
  Scene sc;
  try {
    sc = load_scene(argv[1]);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], e.what());
    return 2;
  }
  std::string features;
  for (const std::string& f : sc.features) features += std::string(features.empty() ? "" : ", ") + f;
  std::printf("scene '%s' (%s): features [%s]\n", sc.name.c_str(), sc.file.c_str(), features.c_str());
  std::printf("solver: dt %.6g s, integrator %s, substeps %u, policy %s\n", sc.solver.dt, to_string(sc.solver.integrator),
              sc.solver.substeps, to_string(sc.solver.policy));
  for (const SceneObject& o : sc.objects) print_object(o);
  print_connectors(sc);
  for (const ToolSpec& t : sc.tools)
    std::printf("tool '%s': %s, technique %s, device %u\n", t.name.c_str(), t.kind.c_str(), t.technique.c_str(), t.device);

  const StabilityReport r = check_stability(sc);
  std::printf("stability (explicit bound dt < 2 sqrt(m / sum k)): scene dt_crit %.6g s, step dt/substeps %.6g s\n", r.dt_crit, r.step);
  std::printf("  worst nodes:\n");
  for (const NodeStability& n : r.worst)
    std::printf("    object '%s' node %u: m %.6g kg, sum k %.6g N/m, dt_crit %.6g s\n", sc.objects[n.object].name.c_str(), n.node,
                n.mass, n.stiffness, n.dt_crit);
  if (!r.bound_applies) {
    std::printf("  integrator implicit_euler: unconditionally stable, the bound does not apply: PASS\n");
    return 0;
  }
  if (r.passes) {
    std::printf("  PASS: step %.6g s < dt_crit %.6g s (margin x%.3g)\n", r.step, r.dt_crit, r.dt_crit / r.step);
    return 0;
  }
  std::printf("  FAIL: step %.6g s >= dt_crit %.6g s; needs substeps >= %u\n", r.step, r.dt_crit, r.substeps_needed);
  switch (sc.solver.policy) {
    case StabilityPolicy::kSubstep:
      std::printf("  policy substep: the engine will run %u substeps per step\n", r.substeps_needed);
      return 0;
    case StabilityPolicy::kSwitchIntegrator:
      std::printf("  policy switch_integrator: the engine will use implicit_euler\n");
      return 0;
    case StabilityPolicy::kRefuse:
      std::fprintf(stderr, "error: %s: solver.dt: step %.6g s fails the explicit stability bound dt_crit %.6g s under policy refuse; "
                           "expected dt / substeps < dt_crit (use substeps >= %u)\n", sc.file.c_str(), r.step, r.dt_crit, r.substeps_needed);
      return 3;
  }
  return 0;
}
