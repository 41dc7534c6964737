// The scene-level stability decision (what hapticsim-scene-info prints and the host applies) on the
// shipped scenes and on a light-node scene, through the library and through the command.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <sys/wait.h>

#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hp = hapticsim::physics;
namespace hm = hapticsim::mesh;
namespace fs = std::filesystem;

namespace {

struct CommandRun {
  int exit_code = -1;
  std::string out;
};

CommandRun scene_info(const fs::path& scene) {
  CommandRun r;
  const std::string cmd = std::string(HAPTICSIM_SCENE_INFO) + " '" + scene.string() + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) r.out += buf.data();
  const int st = pclose(p);
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// Whether the scene's system, run as given (no policy, no guard) for `steps` steps from a small
// perturbation of every node, blows its energy up.
bool diverges_as_given(const hm::Scene& sc, int steps) {
  hp::SpringSystem s = hp::scene_spring_system(sc);
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    // A deterministic pattern with every sign: excites the top modes.
    const double a = 1e-9 * std::sin(12.9898 * static_cast<double>(i) + 1.0);
    s.position[i] = s.home[i] + hp::Vec3d{a, -a, 0.5 * a};
    s.prev_position[i] = s.position[i];
  }
  // Relative to the pre-tensioned start, measure from the perturbed state's energy.
  hp::PropagationConfig cfg = hp::scene_propagation_config(sc);
  cfg.mode = hp::PropagationMode::kFullMesh;
  cfg.groups[0].min_displacement = -1.0;
  cfg.energy_check_interval = 0;
  cfg.guard = hp::GuardAction::kRecordOnly;
  hp::Propagator prop(s, cfg);
  std::vector<std::uint32_t> all(s.node_count());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  prop.activate(all);
  const double e0 = hp::potential_energy(s) + hp::kinetic_energy(s);
  for (int i = 0; i < steps; ++i) {
    prop.step();
    const double e = hp::potential_energy(s) + hp::kinetic_energy(s);
    if (!(e < 1e3 * e0 + 1.0) || prop.stats().non_finite_events > 0) return true;
  }
  return false;
}

}  // namespace

TEST(SceneStability, ShippedScenesAreWithinTheBoundAndSceneInfoSaysPass) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(HAPTICSIM_SCENES_DIR)) {
    if (entry.path().extension() != ".toml") continue;
    ++n;
    const hm::Scene sc = hm::load_scene(entry.path());
    const hp::StabilityDecision d = hp::scene_stability(sc, hp::scene_propagation_config(sc));
    EXPECT_EQ(d.action, hp::StabilityAction::kKept) << d.message;
    const CommandRun r = scene_info(entry.path());
    EXPECT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("stability: " + d.message), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("  PASS: kept"), std::string::npos) << r.out;
    std::printf("[scene] %s\n", d.message.c_str());
  }
  EXPECT_GE(n, 4);
}

// Light nodes: every node is within the per-node formula 2 sqrt(m / sum k) (by a margin of more than
// 1.5), but the mesh's damped bound is below dt, and run as given the scene does blow up. scene-info
// says so: substeps under policy substep, exit 3 under refuse.
TEST(SceneStability, LightNodeSceneIsCaughtBySceneInfo) {
  const fs::path dir = HAPTICSIM_PHYSICS_TEST_SCENES;
  const hm::Scene sc = hm::load_scene(dir / "light_nodes.toml");
  const hp::SpringSystem sys = hp::scene_spring_system(sc);
  double per_node = 1e300;
  for (std::uint32_t i = 0; i < sys.node_count(); ++i) {
    double k = sys.home_ks[i];
    for (std::uint32_t a = sys.adj_begin[i]; a < sys.adj_end[i]; ++a) k += sys.ks[sys.adj_spring[a]];
    per_node = std::min(per_node, 2.0 * std::sqrt(sys.mass[i] / k));
  }
  EXPECT_GT(per_node, 1.5 * sc.solver.dt);

  const hp::StabilityDecision d = hp::scene_stability(sc, hp::scene_propagation_config(sc));
  EXPECT_EQ(d.action, hp::StabilityAction::kSubstepped) << d.message;
  EXPECT_LT(d.bound.dt_max, sc.solver.dt);
  EXPECT_TRUE(diverges_as_given(sc, 3000)) << "the bound says it diverges at " << sc.solver.dt << " s: " << d.message;
  hm::Scene fixed = sc;
  fixed.solver.substeps = static_cast<unsigned>(d.config.substeps);
  EXPECT_FALSE(diverges_as_given(fixed, 3000)) << d.message;

  const CommandRun sub = scene_info(dir / "light_nodes.toml");
  EXPECT_EQ(sub.exit_code, 0) << sub.out;
  EXPECT_NE(sub.out.find("FIXED: substepped, run as symplectic_euler x " + std::to_string(d.config.substeps) + " substeps"),
            std::string::npos)
      << sub.out;
  const CommandRun refuse = scene_info(dir / "light_nodes_refuse.toml");
  EXPECT_EQ(refuse.exit_code, 3) << refuse.out;
  EXPECT_NE(refuse.out.find("FAIL: refused"), std::string::npos) << refuse.out;
  EXPECT_NE(refuse.out.find("exceeds the symplectic_euler explicit bound"), std::string::npos) << refuse.out;
  std::printf("[scene] %s\n", d.message.c_str());
}

// The scene system holds every object and the connectors; connectors only add stiffness.
TEST(SceneStability, ConnectorsAreInTheSceneSystem) {
  const hm::Scene sc = hm::load_scene(fs::path(HAPTICSIM_SCENES_DIR) / "tetrahedron.toml");
  ASSERT_FALSE(sc.connector_springs.empty());
  const hp::SpringSystem all = hp::scene_spring_system(sc);
  std::size_t nodes = 0, edges = 0;
  for (const hm::SceneObject& o : sc.objects) {
    nodes += o.mesh.node_count();
    edges += o.mesh.edge_count();
  }
  EXPECT_EQ(all.node_count(), nodes);
  EXPECT_EQ(all.edge_spring_count, edges);
  EXPECT_EQ(all.spring_count(), edges + sc.connector_springs.size());
  hm::Scene without = sc;
  without.connector_springs.clear();
  const hp::StepBound a = hp::explicit_step_bound(all, hp::Integrator::kSymplecticEuler);
  const hp::StepBound b = hp::explicit_step_bound(hp::scene_spring_system(without), hp::Integrator::kSymplecticEuler);
  EXPECT_GE(a.omega_gershgorin, b.omega_gershgorin);
}
