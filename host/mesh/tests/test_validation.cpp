// Every validation error of build_mesh / validate_input, each triggered by a crafted bad input, and
// the message naming element, index, value and expectation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/invariants.hpp"

namespace hm = hapticsim::mesh;
using hm::IssueKind;

namespace {

// Two triangles sharing edge 0-1 (a square), valid.
std::vector<hm::Vec3d> square() { return {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}; }
std::vector<hm::Triangle> square_faces() { return {{0, 1, 2}, {0, 2, 3}}; }

// Builds and expects a MeshError with an issue of `kind`; returns that issue's formatted message.
std::string expect_issue(const std::vector<hm::Vec3d>& nodes, const std::vector<hm::Triangle>& faces, IssueKind kind,
                         const hm::Material& mat = {}) {
  try {
    (void)hm::build_mesh(nodes, faces, mat, {"crafted.obj", "thing"});
  } catch (const hm::MeshError& e) {
    for (const hm::Issue& i : e.issues())
      if (i.kind == kind) {
        const std::string msg = hm::format_issue(i, e.context());
        EXPECT_NE(msg.find("crafted.obj"), std::string::npos) << msg;
        EXPECT_NE(msg.find("object 'thing'"), std::string::npos) << msg;
        EXPECT_NE(msg.find("expected"), std::string::npos) << msg;
        EXPECT_NE(std::string(e.what()).find(hm::to_string(kind)), std::string::npos) << e.what();
        return msg;
      }
    ADD_FAILURE() << "no issue of kind " << hm::to_string(kind) << " in: " << e.what();
    return {};
  }
  ADD_FAILURE() << "built without error";
  return {};
}

TEST(Validation, ValidSquareBuilds) {
  const hm::Mesh m = hm::build_mesh(square(), square_faces(), {});
  EXPECT_TRUE(hm::check_invariants(m).empty());
  EXPECT_TRUE(hm::validate_input(square(), square_faces(), {}).empty());
}

TEST(Validation, NonManifoldEdge) {
  std::vector<hm::Vec3d> n = square();
  n.push_back({0.5, -1, 0.5});
  std::vector<hm::Triangle> f = square_faces();
  f.push_back({2, 0, 4});  // a third face on edge 0-2
  const std::string msg = expect_issue(n, f, IssueKind::kNonManifoldEdge);
  EXPECT_NE(msg.find("edge (2, 0)"), std::string::npos) << msg;  // as first met, in face 0
  EXPECT_NE(msg.find("found 3"), std::string::npos) << msg;
}

TEST(Validation, InconsistentOrientation) {
  const std::string msg = expect_issue(square(), {{0, 1, 2}, {0, 3, 2}}, IssueKind::kInconsistentOrientation);
  EXPECT_NE(msg.find("face 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("edge (2, 0)"), std::string::npos) << msg;
}

TEST(Validation, ZeroAreaFaceRepeatedCorner) {
  const std::string msg = expect_issue(square(), {{0, 1, 2}, {0, 2, 2}}, IssueKind::kZeroAreaFace);
  EXPECT_NE(msg.find("face 1 = (0, 2, 2)"), std::string::npos) << msg;
}

TEST(Validation, ZeroAreaFaceCollinear) {
  // Collinear at millimetre scale: the test is relative, so this must still be caught.
  const std::vector<hm::Vec3d> n{{0, 0, 0}, {1e-3, 0, 0}, {2e-3, 0, 0}, {0, 1e-3, 0}};
  const std::string msg = expect_issue(n, {{0, 1, 2}, {0, 1, 3}}, IssueKind::kZeroAreaFace);
  EXPECT_NE(msg.find("face 0"), std::string::npos) << msg;
}

TEST(Validation, TinyButValidFaceIsAccepted) {
  // A micrometre triangle is small, not degenerate.
  const std::vector<hm::Vec3d> n{{0, 0, 0}, {1e-6, 0, 0}, {0, 1e-6, 0}};
  EXPECT_NO_THROW((void)hm::build_mesh(n, std::vector<hm::Triangle>{{0, 1, 2}}, {}));
}

TEST(Validation, DuplicateFaceEitherOrientation) {
  std::string msg = expect_issue(square(), {{0, 1, 2}, {0, 2, 3}, {1, 2, 0}}, IssueKind::kDuplicateFace);
  EXPECT_NE(msg.find("face 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("face 0"), std::string::npos) << msg;
  msg = expect_issue(square(), {{0, 1, 2}, {0, 2, 3}, {2, 1, 0}}, IssueKind::kDuplicateFace);
}

TEST(Validation, IndexOutOfRange) {
  const std::string msg = expect_issue(square(), {{0, 1, 2}, {0, 2, 7}}, IssueKind::kIndexOutOfRange);
  EXPECT_NE(msg.find("face 1 = (0, 2, 7)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("below the node count 4"), std::string::npos) << msg;
}

TEST(Validation, UnusedNode) {
  std::vector<hm::Vec3d> n = square();
  n.push_back({9, 9, 9});
  const std::string msg = expect_issue(n, square_faces(), IssueKind::kUnusedNode);
  EXPECT_NE(msg.find("node 4"), std::string::npos) << msg;
}

TEST(Validation, NanAndInfCoordinates) {
  std::vector<hm::Vec3d> n = square();
  n[2].y = std::numeric_limits<double>::quiet_NaN();
  std::string msg = expect_issue(n, square_faces(), IssueKind::kNonFiniteCoordinate);
  EXPECT_NE(msg.find("node 2"), std::string::npos) << msg;
  n = square();
  n[3].z = -std::numeric_limits<double>::infinity();
  msg = expect_issue(n, square_faces(), IssueKind::kNonFiniteCoordinate);
  EXPECT_NE(msg.find("node 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("inf"), std::string::npos) << msg;
}

TEST(Validation, NonManifoldNodeTwoBoundaryFans) {
  // Two triangles touching only at node 0 (a bow tie).
  const std::vector<hm::Vec3d> n{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  const std::string msg = expect_issue(n, {{0, 1, 2}, {0, 3, 4}}, IssueKind::kNonManifoldNode);
  EXPECT_NE(msg.find("node 0"), std::string::npos) << msg;
}

TEST(Validation, NonManifoldNodeTwoClosedFans) {
  // Two tetrahedra sharing only node 0: every edge has two faces, but node 0 has two closed fans.
  const std::vector<hm::Vec3d> n{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  const std::vector<hm::Triangle> f{{0, 1, 3}, {0, 3, 2}, {0, 2, 1}, {1, 2, 3},
                                    {0, 4, 6}, {0, 6, 5}, {0, 5, 4}, {4, 5, 6}};
  const std::string msg = expect_issue(n, f, IssueKind::kNonManifoldNode);
  EXPECT_NE(msg.find("node 0"), std::string::npos) << msg;
}

TEST(Validation, MaterialRanges) {
  const auto bad = [](auto set, const char* field) {
    hm::Material m;
    set(m);
    const std::string msg = expect_issue(square(), square_faces(), IssueKind::kBadParameter, m);
    EXPECT_NE(msg.find(std::string("material.") + field), std::string::npos) << msg;
  };
  bad([](hm::Material& m) { m.kr = 0.0; }, "kr");
  bad([](hm::Material& m) { m.kr = 1.0000001; }, "kr");
  bad([](hm::Material& m) { m.kr = std::nan(""); }, "kr");
  bad([](hm::Material& m) { m.node_mass = 0.0; }, "node_mass");
  bad([](hm::Material& m) { m.node_mass = -1.0; }, "node_mass");
  bad([](hm::Material& m) { m.ks = 0.0; }, "ks");
  bad([](hm::Material& m) { m.ks = -5.0; }, "ks");
  bad([](hm::Material& m) { m.ks = std::numeric_limits<double>::infinity(); }, "ks");
  bad([](hm::Material& m) { m.kd = -0.1; }, "kd");
  bad([](hm::Material& m) { m.home_ks = -1.0; }, "home_ks");
  bad([](hm::Material& m) { m.friction = -0.5; }, "friction");
  hm::Material edge;
  edge.kr = 1.0;  // the upper bound is included ([0042] allows k_r = 1 here: rest length = home distance)
  EXPECT_NO_THROW((void)hm::build_mesh(square(), square_faces(), edge));
}

TEST(Validation, NoFaces) {
  EXPECT_THROW((void)hm::build_mesh(square(), std::vector<hm::Triangle>{}, {}), hm::MeshError);
}

TEST(Validation, DelimitedArrayErrors) {
  std::vector<hm::Issue> issues;
  (void)hm::triangles_from_delimited(std::vector<std::int64_t>{0, 1, -1, 0, 1, 2}, issues);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].kind, IssueKind::kBadDelimitedIndex);
  EXPECT_EQ(issues[0].index, 0u);  // the face starts at array position 0
  issues.clear();
  (void)hm::triangles_from_delimited(std::vector<std::int64_t>{0, 1, -7, 2}, issues);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].index, 2u);
  EXPECT_EQ(issues[0].value, "-7");
  issues.clear();
  // A quad becomes a fan of two triangles; a trailing -1 is fine.
  const auto tris = hm::triangles_from_delimited(std::vector<std::int64_t>{0, 1, 2, 3, -1}, issues);
  EXPECT_TRUE(issues.empty());
  ASSERT_EQ(tris.size(), 2u);
  EXPECT_EQ(tris[1], (hm::Triangle{0, 2, 3}));
  EXPECT_THROW((void)hm::build_mesh_delimited(square(), std::vector<std::int64_t>{0, 1, -1}, {}), hm::MeshError);
}

TEST(Validation, ManyErrorsAreCappedAndAllReported) {
  // Thousands of out-of-range faces: a bounded list, not a million strings.
  std::vector<hm::Triangle> f(5000, hm::Triangle{0, 1, 99});
  try {
    (void)hm::build_mesh(square(), f, {});
    FAIL();
  } catch (const hm::MeshError& e) {
    EXPECT_EQ(e.issues().size(), hm::kMaxIssues);
    EXPECT_TRUE(e.has(IssueKind::kIndexOutOfRange));
    EXPECT_NE(std::string(e.what()).find("more"), std::string::npos);
  }
}

}  // namespace
