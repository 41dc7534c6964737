// LocalRemesher on its own: bad input is rejected with the mesh unchanged; a rip splits nodes; ids stay dense.
#include <gtest/gtest.h>

#include "cut_test_util.hpp"
#include "hapticsim/cutting/error.hpp"

namespace hapticsim::cutting::test {
namespace {

bool same(const Mesh& a, const Mesh& b) {
  return a.face_nodes == b.face_nodes && a.hs_origin == b.hs_origin && a.hs_face == b.hs_face &&
         a.hs_next == b.hs_next && a.hs_prev == b.hs_prev && a.node_spring == b.node_spring &&
         a.position == b.position;
}

TEST(LocalRemesh, RejectsBadInputAndLeavesMeshUnchanged) {
  Star s = make_star();
  const Mesh before = s.m;
  LocalRemesher r;
  RemeshResult out;
  const EdgeMaterial mat{};
  const std::vector<EdgeMaterial> mats{mat};
  auto expect_error = [&](std::vector<Index> remove, std::vector<Tri> add, const char* fragment) {
    try {
      r.apply(s.m, remove, add, {}, mats, out);
      ADD_FAILURE() << "no error for " << fragment;
    } catch (const CutError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_TRUE(same(s.m, before));
  };
  expect_error({99}, {}, "removed face 0 = 99");
  expect_error({0, 0}, {}, "each face listed once");
  expect_error({0}, {{0, 1, 77}}, "nodes below");
  expect_error({0}, {{0, 1, 1}}, "three distinct nodes");
  // Side B->A is used by face BAX, which stays: an orientation clash.
  expect_error({0}, {{1, 0, 2}}, "that stays");
  expect_error({0}, {{0, 1, 2}, {0, 1, 2}}, "same direction");
  EXPECT_THROW(r.apply(s.m, std::vector<Index>{0}, std::vector<Tri>{{0, 1, 2}}, {}, {}, out), CutError);
}

TEST(LocalRemesh, RipAlongTwoEdgesSplitsTheMiddleNode) {
  // Cut ABC from a new node D inside to C: D's edge to C is cut, and when CBY and ACZ are split
  // too, C has two fans.
  Star s = make_star();
  Mesh& m = s.m;
  const Index d = static_cast<Index>(m.node_count());
  m.position.push_back(v2(0.5, 0.3));
  m.home.push_back(v2(0.5, 0.3));
  m.velocity.push_back({});
  m.mass.push_back(1e-3);
  m.home_ks.push_back(1.0);
  m.home_kd.push_back(0.0);
  m.node_spring.push_back(kNone);
  LocalRemesher r;
  RemeshResult out;
  const std::vector<EdgeMaterial> mats{EdgeMaterial{}};
  const std::vector<Index> remove{0};
  const std::vector<Tri> add{{d, 0, 1}, {d, 1, 2}, {d, 2, 0}};
  const std::vector<NodePair> cut{{d, 2}};
  r.apply(m, remove, add, cut, mats, out);
  ASSERT_MESH_VALID(m);
  EXPECT_EQ(out.faces.size(), 3u);
  EXPECT_EQ(out.faces[0], 0u);  // the removed face's id is reused
  // C sits on the open boundary, so cutting D-C separates its fan: one copy.
  EXPECT_EQ(out.split_nodes.size(), 1u);
  EXPECT_EQ(m.face_count(), 6u);
  EXPECT_EQ(m.node_count(), 8u);
}

TEST(LocalRemesh, RemovingFacesKeepsArraysDense) {
  Star s = make_star();
  Mesh& m = s.m;
  LocalRemesher r;
  RemeshResult out;
  const std::vector<EdgeMaterial> mats{EdgeMaterial{}};
  // Remove BAX (face 1): face 3 moves into slot 1, edges AX and BX die, node X is left isolated.
  r.apply(m, std::vector<Index>{1}, std::vector<Tri>{}, {}, mats, out);
  ASSERT_MESH_VALID(m);
  EXPECT_EQ(m.face_count(), 3u);
  EXPECT_EQ(out.removed_edges, 2u);
  ASSERT_EQ(out.moved_faces.size(), 1u);
  EXPECT_EQ(out.moved_faces[0], (NodePair{3, 1}));
  EXPECT_EQ(m.node_spring[3], kNone);
}

}  // namespace
}  // namespace hapticsim::cutting::test
