// A closed organ that stays an organ when cut ([0130] fourth bullet): the OBJ organ of host/scenes/organ_cm.toml
// with and without `inner_depth` (an inner surface 1 cm inside, one mesh-connecting spring per node). The same
// stroke cuts the outer surface of both; the whole body's converged equilibrium (FullMeshReference on the
// object and its connected layer) then gives how far the cut moves the surface at rest and the force of
// the same press beside the cut, before and after.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "press_reference.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

namespace {

// organ_cm.toml, its OBJ by absolute path, with `extra` added to its mesh table (and the layers feature).
mesh::Scene organ_scene(const std::string& extra, const std::string& tag) {
  std::ifstream in(scene_path("organ_cm.toml"));
  std::ostringstream read;
  read << in.rdbuf();
  std::string text = read.str();
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text = std::string(text, 0, at).append(to).append(text, at + from.size());
  };
  std::string obj = std::string(1, '"');
  obj.append(scene_path("meshes/organ_cm.obj").string()).append(1, '"').append(extra);
  replace("\"meshes/organ_cm.obj\"", obj);
  replace("features = [\"deformation\", \"contact\", \"haptics\"]", "features = [\"deformation\", \"contact\", \"layers\", \"haptics\"]");
  const auto file = std::filesystem::temp_directory_path() / ("hapticsim-closed-organ-" + tag + "-" + std::to_string(::getpid()) + ".toml");
  std::ofstream(file) << text;
  mesh::Scene s = mesh::load_scene(file);
  std::filesystem::remove(file);
  return s;
}

// A 3 cm stroke along x at y = 0 across the top of the organ's outer surface (objects[0]).
void cut_stroke(mesh::Mesh& m) {
  cutting::CutSession s(m);
  const auto [face, start] = app::test::face_below(m, -0.015, 0.0);
  ASSERT_NE(face, mesh::kNone);
  s.begin(face, start);
  for (int i = 1; i <= 30; ++i) {
    const auto p = app::test::face_below(m, -0.015 + 0.001 * i, 0.0);
    if (p.first != mesh::kNone) s.advance(p.second);
  }
  s.end();
}

struct Measure {
  double move = 0;   // m: the farthest any outer node of before the cut stands from where it stood, at rest
  double force = 0;  // N: the press beside the cut
};

// The body's static equilibrium with nothing touching it, and the push-face press 3 mm deep at (0, 0.003): 3 mm
// beside the stroke, on its lip.
Measure measure(mesh::Scene& sc, const std::vector<mesh::Vec3d>& before) {
  std::vector<std::size_t> body{0};
  for (const auto& b : physics::scene_bodies(sc))
    if (b.size() > 1 && b[0] == 0) body = b;
  Measure r;
  const auto rest = physics::solve_static_equilibrium(physics::body_spring_system(sc, body), {}, {});
  EXPECT_TRUE(rest.converged);
  for (std::size_t i = 0; i < before.size(); ++i) r.move = std::max(r.move, core::norm(rest.position[i] - before[i]));
  auto sm = contact::spring_mesh_of_body(sc, body);
  contact::ContactWorld world(sm, "organ");
  const auto [face, p] = app::test::face_below(sc.objects[0].mesh, 0.0, 0.003);
  EXPECT_NE(face, mesh::kNone);
  r.force = app::test::press_force(sm, world, physics::body_spring_system(sc, body), p, 0.003);
  return r;
}

}  // namespace

TEST(ClosedOrgan, AnInnerLayerHoldsACutOrganAndKeepsItsFeel) {
  const std::string layer = "\ninner_depth = 0.01\nconnector_ks = 20.0\nconnector_kd = 0.02\nconnector_kr = 1.0";
  Measure out[2][2];  // [shell, layered][before, after the cut]
  for (int layered = 0; layered < 2; ++layered) {
    mesh::Scene sc = organ_scene(layered ? layer : "", layered ? "layered" : "shell");
    ASSERT_EQ(sc.objects.size(), layered ? 2u : 1u);
    if (layered) {
      EXPECT_EQ(sc.objects[0].name, "organ/outer");
      EXPECT_EQ(sc.connector_springs.size(), sc.objects[0].mesh.node_count());
    }
    const std::vector<mesh::Vec3d> before = sc.objects[0].mesh.position;
    out[layered][0] = measure(sc, before);
    cut_stroke(sc.objects[0].mesh);
    ASSERT_GT(sc.objects[0].mesh.node_count(), before.size()) << "the stroke cut nothing";
    out[layered][1] = measure(sc, before);
  }
  for (int layered = 0; layered < 2; ++layered)
    std::printf("%s: at rest the surface moves %.3f mm before the cut, %.3f mm after; a 3 mm press 3 mm beside the cut "
                "%.4f N before, %.4f N after (%+.1f %%)\n",
                layered ? "with inner layer" : "hollow shell    ", 1e3 * out[layered][0].move, 1e3 * out[layered][1].move,
                out[layered][0].force, out[layered][1].force, 100 * (out[layered][1].force / out[layered][0].force - 1));
  // Both start at rest; the inner layer holds the opened outer surface: the cut moves it less than the shell's.
  EXPECT_LT(out[0][0].move, 1e-6);
  EXPECT_LT(out[1][0].move, 1e-6);
  EXPECT_LT(out[1][1].move, out[0][1].move);
  // The press on the cut's lip keeps most of its force, and more than the hollow shell has there. (The cut's new
  // nodes get no connector of their own, so the lip loses a larger share than the shell's lip does.)
  EXPECT_GT(out[1][1].force, 0.75 * out[1][0].force);
  EXPECT_GT(out[1][1].force, out[0][1].force);
}
