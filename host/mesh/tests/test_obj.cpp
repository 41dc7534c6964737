// Wavefront OBJ: exact round trip through write_obj + read_obj (tinyobjloader), polygons, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/invariants.hpp"
#include "hapticsim/mesh/obj_io.hpp"
#include "random_meshes.hpp"

namespace fs = std::filesystem;
namespace hm = hapticsim::mesh;

namespace {

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("hapticsim_mesh_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" + name);
}

TEST(Obj, RoundTripKeepsTopologyExactlyAndCoordinatesToAFewUlp) {
  std::mt19937 rng(5);
  for (int i = 0; i < 6; ++i) {
    hm::Surface s = hm::testing::random_surface(rng);
    // Awkward doubles: not representable in float, tiny and large exponents.
    s.nodes[0] = {0.1 + 1e-17, -1.2345678901234567e-8, 3.0e5 / 7.0};
    const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    const fs::path p = temp_file("round_trip.obj");
    hm::write_obj(p, m);
    const hm::Surface back = hm::read_obj(p);
    fs::remove(p);
    ASSERT_EQ(back.nodes.size(), m.node_count());
    ASSERT_EQ(back.faces.size(), m.face_count());
    // 17 significant digits identify a double, but tinyobjloader's own number parser is not correctly
    // rounded: it lands within a few units in the last place. Topology comes back exactly.
    const auto close = [](double a, double b) { return std::abs(a - b) <= 8 * std::numeric_limits<double>::epsilon() * std::abs(b); };
    for (std::size_t v = 0; v < back.nodes.size(); ++v) {
      const hm::Vec3d a = back.nodes[v], b = m.position[v];
      EXPECT_TRUE(close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z)) << v;
    }
    for (std::size_t f = 0; f < back.faces.size(); ++f) EXPECT_EQ(back.faces[f], m.face_nodes[f]) << f;
    const hm::Mesh again = hm::build_mesh(back.nodes, back.faces, {});
    EXPECT_EQ(again.hs_next, m.hs_next);
    EXPECT_EQ(again.hs_face, m.hs_face);
  }
}

TEST(Obj, PolygonsGroupsAndExtrasAreHandled) {
  const std::string text =
      "# a quad and a triangle, with normals and texture coordinates that are ignored\n"
      "o thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0.5 0\n"
      "vn 0 0 1\nvt 0 0\n"
      "g part1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n"
      "g part2\nf 2 5 3\n";
  const hm::Surface s = hm::parse_obj(text, "inline.obj");
  ASSERT_EQ(s.nodes.size(), 5u);
  ASSERT_EQ(s.faces.size(), 3u);
  EXPECT_EQ(s.faces[0], (hm::Triangle{0, 1, 2}));
  EXPECT_EQ(s.faces[1], (hm::Triangle{0, 2, 3}));
  EXPECT_EQ(s.faces[2], (hm::Triangle{1, 4, 2}));
  EXPECT_TRUE(hm::check_invariants(hm::build_mesh(s.nodes, s.faces, {})).empty());
}

TEST(Obj, MissingFileNamesTheFile) {
  try {
    (void)hm::read_obj("definitely/not/here.obj");
    FAIL();
  } catch (const hm::MeshError& e) {
    EXPECT_TRUE(e.has(hm::IssueKind::kFileError));
    EXPECT_NE(std::string(e.what()).find("definitely/not/here.obj"), std::string::npos) << e.what();
  }
}

TEST(Obj, OutOfRangeVertexIsAnError) {
  try {
    (void)hm::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "bad.obj");
    FAIL();
  } catch (const hm::MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.obj"), std::string::npos) << e.what();
  }
}

TEST(Obj, DuplicateVerticesWarnOnceNamingTheFirstAndTheCount) {
  // Vertices 4 and 5 repeat 2 and 3 (an unwelded seam); -0 is the same position as 0. The surface is
  // still read: a warning, not an error.
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 -0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 4 6 5\n";
  ::testing::internal::CaptureStderr();
  const hm::Surface s = hm::parse_obj(text, "seam.obj");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(s.nodes.size(), 6u);
  EXPECT_EQ(err,
            "warning: seam.obj: vertex 4 = (1, -0, 0): duplicate vertex; expected each vertex at its own position "
            "(vertex 2 is there too: faces on the two are not joined) (and 1 more)\n");
}

TEST(Obj, DistinctVerticesGiveNoWarning) {
  ::testing::internal::CaptureStderr();
  (void)hm::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1e-300\nf 1 2 3\nf 2 4 3\n", "clean.obj");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(Obj, WriteToUnwritablePathIsAnError) {
  const hm::Surface s = hm::make_grid(1, 1, 1, 1);
  EXPECT_THROW(hm::write_obj(fs::path("no/such/dir/out.obj"), s), hm::MeshError);
}

}  // namespace
