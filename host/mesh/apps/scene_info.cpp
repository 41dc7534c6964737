// hapticsim-scene-info: load a scene, validate it, print per-object mesh statistics, the
// mesh-connecting springs and the stability decision (DESIGN.md "Numerics"): the engine's one explicit
// step bound (host/physics stability.hpp) on the whole scene and what the scene's solver.policy does
// with it, the same decision the host applies at start-up. Built with host/physics.
// Exit 0: valid scene (its step is within the bound, or its policy copes). 2: bad command line or invalid
// scene (one line on stderr). 3: the step exceeds the bound under policy "refuse".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/mesh/stats.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"
#include "hapticsim/cli.hpp"

using namespace hapticsim::mesh;

namespace {

void print_object(const SceneObject& o, const MeshQuality& q) {
  const MeshStats s = compute_stats(o.mesh);
  std::printf("object '%s': %s\n", o.name.c_str(), o.source.c_str());
  std::printf("  %s\n", format_quality(q).c_str());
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
  constexpr const char* kProg = "hapticsim-scene-info";
  hapticsim::cli::help_on_request(argc, argv,
                                  "usage: hapticsim-scene-info SCENE.toml\n"
                                  "Loads and validates a scene (host/scenes/README.md), prints each object's mesh statistics (nodes,\n"
                                  "faces, edges, lengths in m, masses in kg, stiffness in N/m), the mesh-connecting springs, the tools and\n"
                                  "the stability decision the host applies at start-up (step dt in s against the explicit bound).\n"
                                  "No options.\n"
                                  "exit status: 0 valid scene (its step within the bound, or its policy copes), 2 bad command line or\n"
                                  "invalid scene (one line on stderr), 3 the step exceeds the bound under solver.policy \"refuse\".\n");
  if (argc != 2) hapticsim::cli::usage_error(kProg, "expected one argument, the scene file SCENE.toml");
  if (argv[1][0] == '-') hapticsim::cli::usage_error(kProg, std::string("unknown option '") + argv[1] + "'");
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
  for (std::size_t i = 0; i < sc.objects.size(); ++i) print_object(sc.objects[i], sc.quality[i]);
  std::printf("rest state: %zu home anchor(s) moved to hold the pre-tension (largest move %.3g m, largest net force at home "
              "%.3g N)%s\n", sc.settle.nodes_moved, sc.settle.max_shift, sc.settle.max_force,
              sc.settle.unsettled > 0 ? (", " + std::to_string(sc.settle.unsettled) + " node(s) without a home spring still pulled").c_str() : "");
  if (sc.contact_point)
    std::printf("contact point: %.6f,%.6f,%.6f (scene.contact_point, on the surface straight down)\n", sc.contact_point->x,
                sc.contact_point->y, sc.contact_point->z);
  print_connectors(sc);
  for (const ToolSpec& t : sc.tools)
    std::printf("tool '%s': %s, technique %s, device %u\n", t.name.c_str(), t.kind.c_str(), t.technique.c_str(), t.device);

  namespace hp = hapticsim::physics;
  hp::StabilityDecision d;
  try {
    d = hp::scene_stability(sc, hp::scene_propagation_config(sc));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  std::printf("stability: %s\n", d.message.c_str());
  const char* verdict = d.action == hp::StabilityAction::kKept ? "PASS" : d.action == hp::StabilityAction::kRefused ? "FAIL" : "FIXED";
  std::printf("  %s: %s, run as %s x %d substeps of %.6g s\n", verdict, std::string(to_string(d.action)).c_str(),
              std::string(to_string(d.config.integrator)).c_str(), d.config.substeps, d.config.dt / d.config.substeps);
  if (d.action == hp::StabilityAction::kRefused) {
    const double need = d.bound.dt_max > 0.0 ? std::floor(sc.solver.dt / d.bound.dt_max) + 1.0 : 0.0;
    std::fprintf(stderr,
                 "error: %s: solver.dt: step %.6g s exceeds the explicit stability bound dt_max %.6g s under policy refuse; "
                 "expected dt / substeps < dt_max (%s)\n",
                 sc.file.c_str(), sc.solver.dt / sc.solver.substeps, d.bound.dt_max,
                 need > 0.0 && need <= 1e9 ? ("use substeps >= " + std::to_string(static_cast<long long>(need))).c_str()
                                           : "no explicit step is stable: use implicit_euler");
    return 3;
  }
  return 0;
}
