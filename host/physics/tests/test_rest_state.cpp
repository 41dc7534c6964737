// The scene starts at rest: with the pre-tension settled at load (mesh/physical.hpp), no node of any example
// scene, nor of a closed organ, moves over 1 s of whole-mesh integration without a tool.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/forces.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"

namespace hm = hapticsim::mesh;
namespace hp = hapticsim::physics;
namespace fs = std::filesystem;

namespace {

// Largest distance any node gets from where it started over `seconds` of symplectic Euler on every node and
// spring of the scene (no propagation thresholds: nothing is left out).
double max_motion(const hm::Scene& sc, double seconds) {
  hp::SpringSystem s = hp::scene_spring_system(sc);
  const std::vector<hp::Vec3d> start = s.position;
  std::vector<hp::Vec3d> f(s.node_count());
  constexpr double dt = 1e-4;
  double worst = 0;
  for (int step = 0; step < static_cast<int>(seconds / dt); ++step) {
    hp::all_forces(s, dt, hp::DampingModel::kVelocity, f);
    for (std::size_t i = 0; i < s.node_count(); ++i) {
      s.velocity[i] += f[i] * (dt * s.inv_mass[i]);
      s.prev_position[i] = s.position[i];
      s.position[i] += s.velocity[i] * dt;
      worst = std::max(worst, hapticsim::core::norm(s.position[i] - start[i]));
    }
  }
  return worst;
}

// The same scene with the home anchors put back on the geometry: what loading did before it settled.
hm::Scene unsettled(hm::Scene sc) {
  for (hm::SceneObject& o : sc.objects) o.mesh.home = o.mesh.position;
  return sc;
}

const char* kClosedOrgan = R"(
[scene]
name = "closed-organ"
features = ["deformation"]
[solver]
dt = 1e-3
[[object]]
name = "organ"
mesh = { generator = "icosphere", radius = 0.04, subdivisions = 3, translate = [0.01, 0.02, 0.0] }
[object.material]
areal_density = 1.2
youngs_modulus = 5e4
thickness = 2e-3
kr = 0.95
home_stiffness = 2e4
damping_ratio = 0.2
)";

}  // namespace

TEST(RestState, EveryExampleSceneSitsStillForOneSecond) {
  std::size_t scenes = 0;
  for (const auto& e : fs::directory_iterator(HAPTICSIM_SCENES_DIR)) {
    if (e.path().extension() != ".toml") continue;
    const hm::Scene sc = hm::load_scene(e.path());
    if (!sc.solver.settle_pretension) continue;  // a scene that keeps its homes on the loaded surface
    ++scenes;
    EXPECT_LT(max_motion(sc, 1.0), 1e-9) << e.path();
  }
  EXPECT_GE(scenes, 4u);
}

TEST(RestState, AClosedPreTensionedOrganSitsStillAndWouldShrinkUnsettled) {
  const hm::Scene sc = hm::parse_scene(kClosedOrgan, "closed-organ.toml", ".");
  EXPECT_EQ(sc.settle.nodes_moved, sc.objects[0].mesh.node_count());  // every node of a sphere is pulled inward
  EXPECT_GT(sc.settle.max_shift, 0.0);
  EXPECT_LT(max_motion(sc, 1.0), 1e-9);
  EXPECT_GT(max_motion(unsettled(sc), 1.0), 1e-5);  // without the settled anchors it shrinks
}

TEST(RestState, PreTensionedDiscWouldMoveUnsettled) {
  hm::Scene sc = hm::load_scene(fs::path(HAPTICSIM_SCENES_DIR) / "default.toml");
  EXPECT_FALSE(sc.solver.settle_pretension);  // the default scene's cut follows its home surface (README)
  EXPECT_EQ(sc.settle.nodes_moved, 0u);
  EXPECT_GT(max_motion(sc, 0.2), 1e-5);
}
