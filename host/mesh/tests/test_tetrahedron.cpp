// The tetrahedron of Fig. 3A built from the index array of [0035] must reproduce the records of
// [0042]-[0047] exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <array>
#include <cstdint>
#include <vector>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/invariants.hpp"

namespace hm = hapticsim::mesh;
using hm::Index;

namespace {

std::vector<hm::Vec3d> tet_nodes() { return {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}; }

// The edge joining a and b, found by brute force over the edge arrays (independent of the adjacency).
Index edge(const hm::Mesh& m, Index a, Index b) {
  for (Index e = 0; e < m.edge_count(); ++e) {
    const Index x = m.hs_origin[2 * e], y = m.hs_origin[2 * e + 1];
    if ((x == a && y == b) || (x == b && y == a)) return e;
  }
  return hm::kNone;
}

// The half-spring a -> b.
Index half(const hm::Mesh& m, Index a, Index b) {
  const Index e = edge(m, a, b);
  return m.hs_origin[2 * e] == a ? 2 * e : 2 * e + 1;
}

std::vector<Index> sorted(std::vector<Index> v) {
  std::sort(v.begin(), v.end());
  return v;
}

hm::Mesh build_tet(bool delimited) {
  hm::Material mat;
  mat.kr = 0.9;
  mat.ks = 40;
  mat.kd = 0.25;
  const std::vector<hm::Vec3d> nodes = tet_nodes();
  if (delimited) {
    const std::vector<std::int64_t> idx{0, 1, 3, -1, 0, 3, 2, -1, 0, 2, 1, -1, 1, 2, 3};  // [0035]
    return hm::build_mesh_delimited(nodes, idx, mat);
  }
  const std::vector<hm::Triangle> faces{{0, 1, 3}, {0, 3, 2}, {0, 2, 1}, {1, 2, 3}};  // [0035]
  return hm::build_mesh(nodes, faces, mat);
}

class Tetrahedron : public ::testing::TestWithParam<bool> {
 protected:
  hm::Mesh m = build_tet(GetParam());
};

TEST_P(Tetrahedron, CountsAndInvariants) {
  EXPECT_EQ(m.node_count(), 4u);
  EXPECT_EQ(m.edge_count(), 6u);
  EXPECT_EQ(m.half_spring_count(), 12u);
  EXPECT_EQ(m.face_count(), 4u);
  EXPECT_TRUE(hm::check_invariants(m).empty());
  for (Index h = 0; h < m.half_spring_count(); ++h) EXPECT_NE(m.hs_face[h], hm::kNone) << "closed surface: no boundary";
}

// [0042]: E01 joins V0 and V1, lies between faces F2 and F0, rest length k_r |home(V0) - home(V1)|, k_s, k_d.
TEST_P(Tetrahedron, EdgeRecordE01) {
  const Index e = edge(m, 0, 1);
  ASSERT_NE(e, hm::kNone);
  EXPECT_EQ(sorted({m.hs_origin[2 * e], m.hs_origin[2 * e + 1]}), (std::vector<Index>{0, 1}));
  EXPECT_EQ(sorted({m.hs_face[2 * e], m.hs_face[2 * e + 1]}), (std::vector<Index>{0, 2}));
  // Directed: V0 -> V1 has F0 = (V0, V1, V3) on its left, its return spring V1 -> V0 has F2.
  const Index h01 = half(m, 0, 1);
  EXPECT_EQ(m.hs_face[h01], 0u);
  EXPECT_EQ(hm::right_face(m, h01), 2u);
  EXPECT_EQ(hm::terminal_node(m, h01), 1u);
  EXPECT_EQ(m.hs_origin[hm::return_spring(h01)], 1u);
  EXPECT_DOUBLE_EQ(m.rest_length[e], 0.9 * 1.0);
  EXPECT_DOUBLE_EQ(m.ks[e], 40.0);
  EXPECT_DOUBLE_EQ(m.kd[e], 0.25);
  // Rest lengths of the slanted edges: |home(V1) - home(V2)| = sqrt(2).
  EXPECT_DOUBLE_EQ(m.rest_length[edge(m, 1, 2)], 0.9 * std::sqrt(2.0));
}

// [0045]: V1 has edge springs E10, E12, E13 and faces F2, F0, F3.
TEST_P(Tetrahedron, NodeRecordV1) {
  std::vector<Index> edges, faces, nbrs;
  hm::node_edges(m, 1, edges);
  hm::node_faces(m, 1, faces);
  hm::node_neighbours(m, 1, nbrs);
  EXPECT_EQ(sorted(edges), sorted({edge(m, 1, 0), edge(m, 1, 2), edge(m, 1, 3)}));
  EXPECT_EQ(sorted(faces), (std::vector<Index>{0, 2, 3}));
  EXPECT_EQ(sorted(nbrs), (std::vector<Index>{0, 2, 3}));
  // node_faces is counter-clockwise seen from outside: F2, F3, F0 up to rotation. (The patent's list
  // F2, F0, F3 is the same cycle walked clockwise.) Check it geometrically too: each face's normal and
  // the turn from one face centroid to the next around V1 agree with the outward direction.
  ASSERT_EQ(faces.size(), 3u);
  const auto at = std::find(faces.begin(), faces.end(), 2u) - faces.begin();
  EXPECT_EQ(faces[static_cast<std::size_t>(at + 1) % 3], 3u);
  EXPECT_EQ(faces[static_cast<std::size_t>(at + 2) % 3], 0u);
  const auto centroid = [&](Index f) {
    return (m.home[m.face_nodes[f][0]] + m.home[m.face_nodes[f][1]] + m.home[m.face_nodes[f][2]]) / 3.0;
  };
  const hm::Vec3d outward = m.home[1] - hm::Vec3d{0.25, 0.25, 0.25};
  for (std::size_t i = 0; i < 3; ++i) {
    const hm::Vec3d a = centroid(faces[i]) - m.home[1], b = centroid(faces[(i + 1) % 3]) - m.home[1];
    EXPECT_GT(hapticsim::core::dot(hapticsim::core::cross(a, b), outward), 0.0) << "face " << faces[i] << " -> " << faces[(i + 1) % 3];
  }
  EXPECT_DOUBLE_EQ(m.mass[1], hm::Material{}.node_mass);
  EXPECT_EQ(m.home[1], (hm::Vec3d{1, 0, 0}));
}

// [0047]: F2 has edges E02, E21, E10 (counter-clockwise) and nodes V0, V2, V1.
TEST_P(Tetrahedron, FaceRecordF2) {
  EXPECT_EQ(m.face_nodes[2], (std::array<Index, 3>{0, 2, 1}));
  const std::array<Index, 3> hs = hm::face_springs(m, 2);
  EXPECT_EQ(hs[0], half(m, 0, 2));
  EXPECT_EQ(hs[1], half(m, 2, 1));
  EXPECT_EQ(hs[2], half(m, 1, 0));
  for (Index h : hs) EXPECT_EQ(m.hs_face[h], 2u);
  // The clockwise springs 432B'' of F2 are the return springs, each with F2 as right face.
  for (Index h : hs) EXPECT_EQ(hm::right_face(m, hm::return_spring(h)), 2u);
}

// [0109]-[0110]: on a tetrahedron every other face is both an edge and a node neighbour.
TEST_P(Tetrahedron, FaceNeighbours) {
  const std::array<Index, 3> en = hm::edge_neighbour_faces(m, 2);
  // Across E02 lies F1 = (0, 3, 2), across E21 lies F3 = (1, 2, 3), across E10 lies F0.
  EXPECT_EQ(en, (std::array<Index, 3>{1, 3, 0}));
  std::vector<Index> nn;
  hm::node_neighbour_faces(m, 2, nn);
  EXPECT_EQ(sorted(nn), (std::vector<Index>{0, 1, 3}));
}

// The Fig. 8A derived springs around a face and a node agree with the stored ones.
TEST_P(Tetrahedron, DerivedNavigation) {
  for (Index h = 0; h < m.half_spring_count(); ++h) {
    EXPECT_EQ(m.hs_origin[m.hs_next[h]], hm::terminal_node(m, h));
    EXPECT_EQ(m.hs_origin[hm::next_around_node(m, h)], m.hs_origin[h]);
    EXPECT_EQ(hm::prev_around_node(m, hm::next_around_node(m, h)), h);
  }
}

INSTANTIATE_TEST_SUITE_P(IndexForms, Tetrahedron, ::testing::Values(false, true),
                         [](const auto& param_info) { return param_info.param ? std::string("Delimited") : std::string("Triples"); });

TEST(TetrahedronForms, BothIndexFormsGiveTheSameMesh) {
  const hm::Mesh a = build_tet(false), b = build_tet(true);
  EXPECT_EQ(a.hs_origin, b.hs_origin);
  EXPECT_EQ(a.hs_face, b.hs_face);
  EXPECT_EQ(a.hs_next, b.hs_next);
  EXPECT_EQ(a.hs_prev, b.hs_prev);
  EXPECT_EQ(a.face_spring, b.face_spring);
}

// [0034]: starting the face at another corner (F1 = (3, 2, 0)) describes the same surface.
TEST(TetrahedronForms, RotatedCornersSameTopology) {
  const std::vector<hm::Triangle> faces{{0, 1, 3}, {3, 2, 0}, {2, 1, 0}, {1, 2, 3}};
  const hm::Mesh m = hm::build_mesh(tet_nodes(), faces, hm::Material{});
  EXPECT_TRUE(hm::check_invariants(m).empty());
  std::vector<Index> f;
  hm::node_faces(m, 1, f);
  EXPECT_EQ(sorted(f), (std::vector<Index>{0, 2, 3}));
}

}  // namespace
