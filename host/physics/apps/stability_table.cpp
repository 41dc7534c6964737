// hapticsim-stability-table: the one explicit step bound (stability.hpp) against the step at which the
// engine really diverges, on scenes, with the per-node sum bound the project used before as a baseline.
//
//   hapticsim-stability-table [SCENE.toml ...]
//
// Per row: the scene's step h = dt / substeps; dt_max, the bound by power iteration with damping (what
// scene-info, the engine and the host use); the old per-node sum bound min_i 2 sqrt(m_i / sum_j k_ij),
// which ignores damping and the coupling of neighbouring nodes; the measured limit, by bisection on the
// engine run as given (measured_divergence_step); and the verdict of each check at h against the truth
// (h below the measured limit or not). Without arguments: the shipped scenes, the light-node scene of
// the tests, and variants of the default disc (nodes of 2e-4 kg, 5000 N/m edge springs, a finer mesh).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "hapticsim/cli.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/grid_meshes.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hp = hapticsim::physics;
namespace hm = hapticsim::mesh;
namespace fs = std::filesystem;

namespace {

struct Row {
  std::string name;
  hp::SpringSystem sys;
  hp::Integrator integrator = hp::Integrator::kSymplecticEuler;
  double h = 0.0;
};

// The check the project had before the one bound: each node alone on the sum of its springs, undamped.
double sum_bound(const hp::SpringSystem& s) {
  std::vector<double> k(s.home_ks.begin(), s.home_ks.end());
  for (std::size_t e = 0; e < s.spring_count(); ++e) {
    k[s.spring_i[e]] += s.ks[e];
    k[s.spring_j[e]] += s.ks[e];
  }
  double b = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.node_count(); ++i)
    if (k[i] > 0.0) b = std::min(b, 2.0 * std::sqrt(s.mass[i] / k[i]));
  return b;
}

Row scene_row(const std::string& name, const hm::Scene& sc) {
  return {name, hp::scene_spring_system(sc), static_cast<hp::Integrator>(static_cast<int>(sc.solver.integrator)),
          sc.solver.dt / sc.solver.substeps};
}

const char* verdict(bool pass) { return pass ? "pass" : "FAIL"; }

}  // namespace

int main(int argc, char** argv) {
  constexpr const char* kProg = "hapticsim-stability-table";
  hapticsim::cli::help_on_request(
      argc, argv,
      "usage: hapticsim-stability-table [SCENE.toml ...]\n"
      "Prints, per scene, the step h = dt / substeps (s), the explicit bound dt_max by power iteration with damping\n"
      "(s; what scene-info, the engine and the host apply), the old per-node sum bound min 2 sqrt(m / sum k) (s), the\n"
      "measured divergence step by bisection on the engine (s), their ratios, and which check passes h and whether h\n"
      "is really stable. Without arguments: the shipped scenes (host/scenes), the light-node test scene and variants\n"
      "of the default disc (2e-4 kg nodes, 5000 N/m springs, a finer mesh). Takes tens of seconds.\n"
      "exit status: 0 done, 2 bad command line or a scene that does not load (one line on stderr).\n");
  std::vector<Row> rows;
  try {
    if (argc > 1) {
      for (int i = 1; i < argc; ++i) {
        if (argv[i][0] == '-') hapticsim::cli::usage_error(kProg, std::string("unknown option '") + argv[i] + "'");
        rows.push_back(scene_row(fs::path(argv[i]).filename().string(), hm::load_scene(argv[i])));
      }
    } else {
      const fs::path root = fs::path(__FILE__).parent_path().parent_path().parent_path();
      for (const char* s : {"default.toml", "grid.toml", "layered_organ.toml", "organ_cm.toml"})
        rows.push_back(scene_row(s, hm::load_scene((root / "scenes" / s).string())));
      rows.push_back(scene_row("light_nodes.toml", hm::load_scene((root / "physics" / "tests" / "scenes" / "light_nodes.toml").string())));
      hm::Scene stiff = hm::load_scene((root / "scenes" / "default.toml").string());
      for (auto& o : stiff.objects) std::fill(o.mesh.ks.begin(), o.mesh.ks.end(), 5000.0);
      rows.push_back(scene_row("default, ks 5000 N/m", stiff));
      // The default disc's material on a mesh of half its edge length, node mass scaled with the area.
      hp::Material fine;
      fine.node_mass = 1e-3 / 4.0;
      fine.edge_ks = 50.0;
      fine.edge_kd = 0.1;
      fine.home_ks = 10.0;
      fine.home_kd = 0.05;
      const hp::TriangleMesh m = hp::make_disc(0.05, 0.05 / 24);
      rows.push_back({"default disc, 24 rings", hp::build_spring_system(m.positions, m.triangles, fine),
                      hp::Integrator::kSymplecticEuler, 1e-3});
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProg, e.what());
    return 2;
  }
  std::printf("%-24s %6s %10s %10s %10s %10s %8s %8s %6s %6s %7s\n", "scene", "nodes", "h (s)", "dt_max", "old sum",
              "measured", "max/meas", "old/meas", "new", "old", "truth");
  for (const Row& r : rows) {
    const hp::StepBound b = hp::explicit_step_bound(r.sys, r.integrator);
    const double old = sum_bound(r.sys);
    if (!hp::is_explicit(r.integrator) || !(b.dt_max > 0.0)) {
      std::printf("%-24s %6zu %10.4g %10s %10.4g %10s (%s: no explicit limit)\n", r.name.c_str(), r.sys.node_count(), r.h, "-", old, "-",
                  std::string(hp::to_string(r.integrator)).c_str());
      continue;
    }
    double measured = std::numeric_limits<double>::quiet_NaN();
    try {
      measured = hp::measured_divergence_step(r.sys, r.integrator, 0.5 * b.dt_max, 4.0 * b.dt_max);
    } catch (const hp::PhysicsError& e) {
      std::fprintf(stderr, "%s: %s: %s\n", kProg, r.name.c_str(), e.what());
    }
    std::printf("%-24s %6zu %10.4g %10.4g %10.4g %10.4g %8.3f %8.3f %6s %6s %7s\n", r.name.c_str(), r.sys.node_count(), r.h, b.dt_max, old,
                measured, b.dt_max / measured, old / measured, verdict(r.h < b.dt_max), verdict(r.h < old),
                r.h < measured ? "stable" : "DIVERGES");
  }
  std::printf("dt_max: the bound by power iteration with damping; old sum: min 2 sqrt(m / sum k) per node; measured: the step from\n"
              "which the engine diverges (bisection, energy x1e6 within 4000 steps); a check that passes a DIVERGES\n"
              "row is fooled.\n");
  return 0;
}
