#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "hapticsim/app/patch_builder.hpp"
#include "hapticsim/mesh/build.hpp"
#include "protocol/transport.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

namespace {

const mesh::Mesh& disc() {
  static const mesh::Scene s = mesh::load_scene(scene_path("default.toml"));
  return s.objects.front().mesh;
}

}  // namespace

TEST(PatchBuilder, InteriorFacePatchHasLevelOneNodesRingAndHomeSprings) {
  const mesh::Mesh& m = disc();
  app::PatchBuilder b;
  // An interior face: none of its nodes on the boundary.
  mesh::Index face = mesh::kNone;
  for (mesh::Index f = 0; f < m.face_count() && face == mesh::kNone; ++f) {
    bool interior = true;
    for (auto v : m.face_nodes[f]) interior = interior && !mesh::is_boundary_node(m, v);
    if (interior) face = f;
  }
  ASSERT_NE(face, mesh::kNone);
  const auto p = b.build(m, face, PatchSpec{.patch_id = 7, .features = protocol::feature_bits::kPushFace});
  const auto& msg = p.msg;
  EXPECT_EQ(msg.patch_id, 7);
  ASSERT_GE(p.board_nodes.size(), 6u);
  // Level 0 is the face, the contact face is patch face 0 and its corners are patch nodes 0..2.
  EXPECT_EQ(p.faces.front(), face);
  std::set<mesh::Index> corners(m.face_nodes[face].begin(), m.face_nodes[face].end());
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(corners.count(p.board_nodes[static_cast<std::size_t>(k)]));
  // Every ring node is outside the board set; every spring's a is a board node; protocol 2.0: no spring
  // joins a node to itself, the home springs are in the node records with the mesh's per-node constants.
  std::set<mesh::Index> board(p.board_nodes.begin(), p.board_nodes.end());
  for (auto r : p.ring_nodes) EXPECT_FALSE(board.count(r));
  EXPECT_FALSE(p.ring_nodes.empty());
  for (std::size_t s = 0; s < msg.spring_count; ++s) {
    EXPECT_LT(msg.springs[s].a, msg.node_count);
    EXPECT_LT(msg.springs[s].b, msg.node_count + msg.ring_count);
    EXPECT_NE(msg.springs[s].a, msg.springs[s].b) << "spring " << s;
  }
  for (std::size_t k = 0; k < msg.node_count; ++k) {
    EXPECT_EQ(msg.nodes[k].home_k_s, static_cast<float>(m.home_ks[p.board_nodes[k]])) << "node " << k;
    EXPECT_EQ(msg.nodes[k].home_k_d, static_cast<float>(m.home_kd[p.board_nodes[k]])) << "node " << k;
    EXPECT_GT(msg.nodes[k].home_k_s, 0.0f);
    // The host id is the mesh node, so the board can carry its state across a swap (protocol 2.2).
    EXPECT_EQ(msg.nodes[k].id, static_cast<std::uint32_t>(p.board_nodes[k])) << "node " << k;
  }
  for (std::size_t f = 0; f < msg.face_count; ++f) {
    for (auto v : msg.faces[f].n) EXPECT_LT(v, msg.node_count + msg.ring_count);
    EXPECT_EQ(msg.faces[f].id, static_cast<std::uint32_t>(p.faces[f])) << "face " << f;
  }
  // Positions are relative to the origin at the contact face (small numbers).
  for (std::size_t k = 0; k < msg.node_count; ++k) {
    EXPECT_LT(std::abs(msg.nodes[k].home[0]), 0.05f);
    EXPECT_GT(msg.nodes[k].mass, 0.0f);
  }
  // It encodes (the capacities and ranges of the wire format hold).
  std::uint8_t tid = 0;
  int frames = 0;
  const auto r = protocol::send(msg, protocol::Profile::kFd, tid, [&](const protocol::Frame&) { ++frames; });
  EXPECT_EQ(r.error, protocol::Error::kOk);
  EXPECT_GT(frames, 1);
}

TEST(PatchBuilder, PerNodeHomeSpringsFollowTheMeshNotOneGlobalValue) {
  // [0044]: each node may carry its own home spring. Stiff and zero extremes on neighbouring nodes must
  // reach the board unchanged, and a node without a home spring sends zeros rather than a stand-in.
  mesh::Mesh m = disc();
  app::PatchBuilder b;
  const mesh::Index face = 0;
  const auto& fn = m.face_nodes[face];
  m.home_ks[fn[0]] = 1.0e5;
  m.home_kd[fn[0]] = 3.5;
  m.home_ks[fn[1]] = 0.0;
  m.home_kd[fn[1]] = 0.0;
  const auto p = b.build(m, face, PatchSpec{.patch_id = 2, .features = protocol::feature_bits::kPushFace});
  bool seen_stiff = false, seen_zero = false;
  for (std::size_t k = 0; k < p.msg.node_count; ++k) {
    const mesh::Index v = p.board_nodes[k];
    EXPECT_EQ(p.msg.nodes[k].home_k_s, static_cast<float>(m.home_ks[v]));
    EXPECT_EQ(p.msg.nodes[k].home_k_d, static_cast<float>(m.home_kd[v]));
    seen_stiff = seen_stiff || (v == fn[0] && p.msg.nodes[k].home_k_s == 1.0e5f);
    seen_zero = seen_zero || (v == fn[1] && p.msg.nodes[k].home_k_s == 0.0f);
  }
  EXPECT_TRUE(seen_stiff);
  EXPECT_TRUE(seen_zero);
}

TEST(PatchBuilder, BoundaryFaceAndRepeatedBuildsAreConsistent) {
  const mesh::Mesh& m = disc();
  app::PatchBuilder b;
  const auto last = static_cast<mesh::Index>(m.face_count() - 1);
  const auto a = b.build(m, last, PatchSpec{.patch_id = 1});
  const auto a2 = b.build(m, last, PatchSpec{.patch_id = 1});
  EXPECT_EQ(a.board_nodes, a2.board_nodes);
  EXPECT_EQ(a.ring_nodes, a2.ring_nodes);
  EXPECT_TRUE(a.msg == a2.msg);
}

TEST(PatchBuilder, BadFaceAndOverCapacityAreClearErrors) {
  app::PatchBuilder b;
  const mesh::Mesh& m = disc();
  try {
    (void)b.build(m, static_cast<mesh::Index>(m.face_count()), {});
    FAIL();
  } catch (const app::PatchError& e) {
    EXPECT_NE(std::string(e.what()).find("contact face"), std::string::npos);
  }
  // A fan of 40 triangles: the centre's level-one set exceeds the 32 patch nodes the protocol carries.
  mesh::Mesh fan;
  std::vector<mesh::Vec3d> pts{{0, 0, 0}};
  std::vector<std::array<mesh::Index, 3>> tris;
  const int n = 40;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * i / n;
    pts.push_back({0.01 * std::cos(a), 0.01 * std::sin(a), 0});
  }
  for (int i = 0; i < n; ++i) {
    tris.push_back({0, static_cast<mesh::Index>(1 + i), static_cast<mesh::Index>(1 + (i + 1) % n)});
  }
  fan = mesh::build_mesh(pts, tris, mesh::Material{});
  try {
    (void)b.build(fan, 0, {});
    FAIL();
  } catch (const app::PatchError& e) {
    EXPECT_NE(std::string(e.what()).find("at most 32"), std::string::npos) << e.what();
  }
}
