// Scene loading: every shipped scene loads and validates; every crafted bad scene in bad_scenes/
// fails with an error naming its file, line and key path (the Python validator runs the same files).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <random>
#include <string>
#include <vector>

#include "hapticsim/mesh/invariants.hpp"
#include "hapticsim/mesh/scene.hpp"

namespace fs = std::filesystem;
namespace hm = hapticsim::mesh;

namespace {

std::vector<fs::path> toml_files(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".toml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

struct Expectation {
  std::string key, text;
  unsigned line = 0;
};

Expectation read_expectation(const fs::path& p) {
  std::ifstream in(p);
  Expectation e;
  std::string l;
  while (std::getline(in, l) && l.rfind("# ", 0) == 0) {
    const auto value = [&](const char* tag) { return l.substr(std::string(tag).size()); };
    if (l.rfind("# expect-key: ", 0) == 0) e.key = value("# expect-key: ");
    if (l.rfind("# expect-key:", 0) == 0 && l.size() == 13) e.key.clear();
    if (l.rfind("# expect-line: ", 0) == 0) e.line = static_cast<unsigned>(std::stoul(value("# expect-line: ")));
    if (l.rfind("# expect-text: ", 0) == 0) e.text = value("# expect-text: ");
  }
  return e;
}

TEST(Scenes, EveryShippedSceneLoadsValidatesAndPassesStability) {
  const std::vector<fs::path> files = toml_files(HAPTICSIM_SCENES_DIR);
  ASSERT_GE(files.size(), 3u);
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const hm::Scene sc = hm::load_scene(f);
    EXPECT_FALSE(sc.name.empty());
    ASSERT_FALSE(sc.objects.empty());
    for (const hm::SceneObject& o : sc.objects) EXPECT_TRUE(hm::check_invariants(o.mesh).empty()) << o.name;
    for (const hm::ConnectorSpring& c : sc.connector_springs) {
      ASSERT_LT(c.object_a, sc.objects.size());
      ASSERT_LT(c.object_b, sc.objects.size());
      EXPECT_NE(c.object_a, c.object_b);
      EXPECT_LT(c.node_a, sc.objects[c.object_a].mesh.node_count());
      EXPECT_LT(c.node_b, sc.objects[c.object_b].mesh.node_count());
      EXPECT_GT(c.rest_length, 0.0);
    }
  }
}

TEST(Scenes, DefaultIsTheDiscOfFig1A) {
  const hm::Scene sc = hm::load_scene(fs::path(HAPTICSIM_SCENES_DIR) / "default.toml");
  ASSERT_EQ(sc.objects.size(), 1u);
  EXPECT_NE(sc.objects[0].source.find("disc"), std::string::npos);
  // Two tools, a grasper and a cautery ([0014]).
  ASSERT_EQ(sc.tools.size(), 2u);
  EXPECT_EQ(sc.tools[0].kind, "grasper");
  EXPECT_TRUE(sc.tools[1].cuts());
  EXPECT_TRUE(sc.has_feature("cutting"));
  EXPECT_GT(sc.objects[0].material.cut_force_threshold, 0.0);
}

TEST(Scenes, LayeredOrganHasTwoSurfacesAndOneSpringPerNode) {
  const hm::Scene sc = hm::load_scene(fs::path(HAPTICSIM_SCENES_DIR) / "layered_organ.toml");
  ASSERT_EQ(sc.objects.size(), 2u);
  const hm::Index outer = sc.object_index("liver/outer"), inner = sc.object_index("liver/inner");
  ASSERT_NE(outer, hm::kNone);
  ASSERT_NE(inner, hm::kNone);
  EXPECT_EQ(sc.connector_springs.size(), sc.objects[outer].mesh.node_count());
  // Radial: the inner node is the outer node scaled by 0.7, and rest length = kr * distance. (Positions: the
  // geometry as generated; the home anchors hold the pre-tension, physical.hpp.)
  for (const hm::ConnectorSpring& c : sc.connector_springs) {
    const hm::Vec3d a = sc.objects[c.object_a].mesh.position[c.node_a], b = sc.objects[c.object_b].mesh.position[c.node_b];
    EXPECT_NEAR(b.x, 0.7 * a.x, 1e-12);
    EXPECT_NEAR(c.rest_length, 1.0 * norm(a - b), 1e-12);
  }
}

TEST(Scenes, ConnectorNearestPairsEachNodeWithItsNearest) {
  const hm::Scene sc = hm::load_scene(fs::path(HAPTICSIM_SCENES_DIR) / "tetrahedron.toml");
  ASSERT_EQ(sc.connector_springs.size(), 4u);  // one per tetrahedron node
  const hm::Mesh& core = sc.objects[sc.object_index("core")].mesh;
  for (const hm::ConnectorSpring& c : sc.connector_springs) {
    const hm::Vec3d p = sc.objects[c.object_a].mesh.position[c.node_a];
    const double chosen = norm(p - core.position[c.node_b]);
    for (const hm::Vec3d& q : core.position) EXPECT_LE(chosen, norm(p - q) + 1e-15);
    EXPECT_NEAR(c.rest_length, 0.9 * chosen, 1e-15);
  }
}

class BadScene : public ::testing::TestWithParam<fs::path> {};

TEST_P(BadScene, FailsNamingFileLineAndKey) {
  const fs::path& f = GetParam();
  const Expectation want = read_expectation(f);
  ASSERT_FALSE(want.text.empty()) << "bad scene without # expect-text: " << f;
  try {
    (void)hm::load_scene(f);
    FAIL() << "loaded without error: " << f;
  } catch (const hm::SceneError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.file(), f.string());
    EXPECT_EQ(e.line(), want.line) << msg;
    EXPECT_EQ(e.key_path(), want.key) << msg;
    EXPECT_NE(msg.find(f.string() + ":" + std::to_string(want.line) + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(want.text), std::string::npos) << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(Crafted, BadScene, ::testing::ValuesIn(toml_files(HAPTICSIM_BAD_SCENES_DIR)),
                         [](const auto& param_info) { return param_info.param.stem().string(); });



TEST(SceneText, ParseErrorNamesLine) {
  try {
    (void)hm::parse_scene("[scene]\nname = \"x\"\nfeatures = [\n", "inline.toml", ".");
    FAIL();
  } catch (const hm::SceneError& e) {
    EXPECT_EQ(e.file(), "inline.toml");
    EXPECT_GE(e.line(), 3u);
    EXPECT_NE(std::string(e.what()).find("TOML syntax error"), std::string::npos);
  }
}

// Robustness: mutated scene text (characters deleted or replaced by TOML punctuation) must either load
// or fail with a SceneError, never crash or throw anything else. Run under ASan/UBSan too.
TEST(SceneText, MutatedScenesLoadOrFailCleanly) {
  std::mt19937 rng(99);
  const std::string punct = "[]{}=#,.\"'\n 0-";
  int failures = 0, loads = 0;
  for (const fs::path& f : toml_files(HAPTICSIM_SCENES_DIR)) {
    std::ifstream in(f);
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    for (int i = 0; i < 60; ++i) {
      std::string t = text;
      const int edits = 1 + static_cast<int>(rng() % 3);
      for (int k = 0; k < edits && !t.empty(); ++k) {
        const std::size_t at = rng() % t.size();
        if (rng() % 2 == 0) {
          t.erase(at, 1);
        } else {
          t[at] = punct[rng() % punct.size()];
        }
      }
      try {
        (void)hm::parse_scene(t, f.filename().string(), f.parent_path());
        ++loads;
      } catch (const hm::SceneError& e) {
        ++failures;
        EXPECT_EQ(std::string(e.what()).rfind(f.filename().string(), 0), 0u) << e.what();
      }
    }
  }
  EXPECT_GT(failures, 0);
  EXPECT_EQ(failures + loads, 60 * static_cast<int>(toml_files(HAPTICSIM_SCENES_DIR).size()));
}

TEST(SceneText, MissingFileIsAnError) {
  EXPECT_THROW((void)hm::load_scene("no/such/scene.toml"), hm::SceneError);
}

}  // namespace

namespace {

hm::Scene disc_with(const std::string& extra) {
  return hm::parse_scene(
      "[scene]\nname = \"s\"\nfeatures = [\"deformation\"]\n[solver]\ndt = 1e-3\nintegrator = \"symplectic_euler\"\n"
      "[[object]]\nname = \"disc\"\nmesh = { generator = \"disc\", radius = 0.05, rings = 3 }\n[object.material]\n"
      "node_mass = 1e-3\nks = 50.0\nkd = 0.1\nkr = 0.95\nhome_ks = 10.0\nhome_kd = 0.05\n" + extra,
      "inline.toml", ".");
}

}  // namespace

// The spring mechanisms as material fields: [0067]'s half-edge springs at ks/2, [0130]'s power law (squared by
// default), and the return half-springs' scale (claims 10-12, 40-44); none of them unless the scene asks.
TEST(SceneText, SpringMechanismsAreMaterialFields) {
  const hm::Scene plain = disc_with("");
  const hm::Material& m0 = plain.objects[0].material;
  EXPECT_EQ(m0.spring_power, 0.0);
  EXPECT_EQ(m0.return_scale, 0.0);
  EXPECT_FALSE(m0.half_edge_springs);
  EXPECT_DOUBLE_EQ(plain.objects[0].mesh.ks[0], 50.0);
  const hm::Scene half = disc_with("half_edge_springs = true\n");
  for (const double k : half.objects[0].mesh.ks) EXPECT_DOUBLE_EQ(k, 25.0);
  EXPECT_EQ(disc_with("spring_law = \"power\"\n").objects[0].material.spring_power, 2.0);
  EXPECT_EQ(disc_with("spring_law = \"power\"\nspring_power = 3\n").objects[0].material.spring_power, 3.0);
  EXPECT_EQ(disc_with("return_scale = 2\n").objects[0].material.return_scale, 2.0);
}
