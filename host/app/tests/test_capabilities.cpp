#include <gtest/gtest.h>

#include "hapticsim/app/capabilities.hpp"
#include "scene_fixture.hpp"

namespace fb = hapticsim::protocol::feature_bits;
using namespace hapticsim::app;

TEST(Capabilities, DefaultSceneDrivesTheCauteryAndNeedsCutting) {
  const auto scene = hapticsim::mesh::load_scene(scene_path("default.toml"));
  const auto r = requirements_of(scene, "");
  EXPECT_EQ(scene.tools[r.tool].name, "cautery");
  EXPECT_TRUE(r.cutting);
  EXPECT_FALSE(r.friction);
  EXPECT_EQ(r.features, fb::kPushFace | fb::kCutting);
  // The grasper neither cuts nor pushes faces.
  const auto g = requirements_of(scene, "grasper");
  EXPECT_EQ(g.features, fb::kStickyNode);
  EXPECT_THROW((void)requirements_of(scene, "scalpel"), std::invalid_argument);
}

TEST(Capabilities, GridSceneNeedsFrictionNotCutting) {
  const auto scene = hapticsim::mesh::load_scene(scene_path("grid.toml"));
  const auto r = requirements_of(scene, "");
  EXPECT_TRUE(r.friction);
  EXPECT_FALSE(r.cutting);
  EXPECT_EQ(r.features & fb::kCutting, 0);
}

TEST(Capabilities, MismatchNamesTheMissingFeature) {
  Requirements r;
  r.features = fb::kPushFace | fb::kCutting;
  hapticsim::protocol::Identity id{};
  id.version_major = hapticsim::protocol::kProtocolVersionMajor;
  id.features = fb::kPushFace | fb::kStickyNode;
  const std::string p = capability_problem(r, id);
  EXPECT_NE(p.find("lacks feature(s) cutting"), std::string::npos) << p;
  id.features = fb::kAll;
  EXPECT_EQ(capability_problem(r, id), "");
  id.version_major = static_cast<std::uint8_t>(id.version_major + 1);
  EXPECT_NE(capability_problem(r, id).find("protocol version"), std::string::npos);
}
