// Blocks 520-540 on the whole mesh: the grid's candidates and the contact found through them equal
// brute force for random meshes, boxes and rays; adjacency; face tracking; validation messages.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "hapticsim/contact/contact_search.hpp"
#include "test_meshes.hpp"

namespace hcn = hapticsim::contact;
namespace tm_ = hapticsim::contact::testing;
using hcn::Vec3;

TEST(BroadPhase, CandidatesAndContactEqualBruteForceOnRandomMeshes) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(0, 1);
  int contacts = 0, queries = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    tm_::Surface s = seed % 2 ? tm_::bumpy_grid(30, 0.01, 0.3, seed) : tm_::uv_sphere(0.1, 16 + static_cast<int>(seed), 24);
    const hcn::SurfaceView view{s.p, s.t};
    hcn::ContactSearch search;
    // Cell sizes from a fraction to several times the edge length.
    search.build(view, (0.3 + 2.0 * u(rng)) * 0.01);
    for (int q = 0; q < 300; ++q) {
      const Vec3 c = s.p[static_cast<std::size_t>(rng() % s.p.size())];
      const Vec3 tip = c + Vec3{(u(rng) - 0.5) * 0.02, (u(rng) - 0.5) * 0.02, (u(rng) - 0.6) * 0.02};
      Vec3 axis{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
      if (seed % 2) axis.z = std::fabs(axis.z) + 0.2;  // height field: from below the surface upward
      else axis = tip;                                  // sphere: outward from inside
      axis = axis / hapticsim::core::norm(axis);
      const double r = 0.003 + 0.02 * u(rng);
      const hcn::Aabb box{tip - Vec3{r, r, r * 0.7}, tip + Vec3{r * 1.3, r, r}};
      const hcn::ContactHit got = search.find(view, box, tip, axis, 0.05);
      // Candidate nodes = brute-force nodes in the box.
      std::vector<std::int32_t> cand(search.candidate_nodes().begin(), search.candidate_nodes().end());
      std::sort(cand.begin(), cand.end());
      std::vector<std::int32_t> brute;
      for (std::size_t n = 0; n < s.p.size(); ++n)
        if (box.contains(s.p[n])) brute.push_back(static_cast<std::int32_t>(n));
      ASSERT_EQ(cand, brute);
      // Candidate faces each once.
      std::set<std::int32_t> faces(search.candidate_faces().begin(), search.candidate_faces().end());
      EXPECT_EQ(faces.size(), search.candidate_faces().size());
      // The contact equals brute force over the faces with a corner in the box.
      const hcn::ContactHit ref = hcn::find_contact_brute(view, tip, axis, 0.05, &box);
      ASSERT_EQ(got.hit, ref.hit);
      if (got.hit) {
        EXPECT_EQ(got.face, ref.face);
        EXPECT_EQ(got.t, ref.t);
        ++contacts;
      }
      ++queries;
    }
  }
  EXPECT_GT(contacts, queries / 5);  // the sample really exercises contacts
}

TEST(BroadPhase, LargeBoxEqualsGlobalBruteForceAndHugeBoxScans) {
  const tm_::Surface s = tm_::uv_sphere(0.1, 20, 30);
  const hcn::SurfaceView view{s.p, s.t};
  hcn::ContactSearch search;
  search.build(view);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int q = 0; q < 200; ++q) {
    const Vec3 tip{u(rng) * 0.05, u(rng) * 0.05, u(rng) * 0.05};
    Vec3 axis{u(rng), u(rng), u(rng)};
    axis = axis / hapticsim::core::norm(axis);
    const hcn::Aabb box{Vec3{-0.2, -0.2, -0.2}, Vec3{0.2, 0.2, 0.2}};
    const auto got = search.find(view, box, tip, axis, 1.0);
    const auto ref = hcn::find_contact_brute(view, tip, axis, 1.0);
    ASSERT_TRUE(ref.hit);  // from inside a closed surface the axis always leaves through one face
    EXPECT_EQ(got.face, ref.face);
  }
  const hcn::Aabb huge{Vec3{-1e3, -1e3, -1e3}, Vec3{1e3, 1e3, 1e3}};
  std::vector<std::int32_t> all;
  search.grid().query(huge, all);
  EXPECT_EQ(all.size(), s.p.size());
}

TEST(Adjacency, EdgeAndNodeNeighbours) {
  const tm_::Surface s = tm_::bumpy_grid(8, 0.01, 0.2, 4);
  const hcn::FaceAdjacency adj(s.p.size(), s.t);
  int boundary = 0;
  for (std::int32_t f = 0; f < static_cast<std::int32_t>(s.t.size()); ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::int32_t g = adj.edge_neighbour(f, k);
      if (g < 0) {
        ++boundary;
        continue;
      }
      bool back = false;
      for (int m = 0; m < 3; ++m) back = back || adj.edge_neighbour(g, m) == f;
      EXPECT_TRUE(back);
    }
    std::vector<std::int32_t> nn;
    adj.node_neighbours(s.t, f, nn);
    for (const std::int32_t g : nn) {
      int shared = 0;
      for (const auto a : s.t[static_cast<std::size_t>(g)])
        for (const auto b : s.t[static_cast<std::size_t>(f)]) shared += a == b;
      EXPECT_EQ(shared, 1);
    }
  }
  EXPECT_EQ(boundary, 4 * 8);  // the open border of an 8 x 8 grid
}

TEST(ContactSearch, ApproachFindsTheFaceAheadOfAFreeToolAndTheNearestWins) {
  const tm_::Surface s = tm_::bumpy_grid(10, 0.01, 0.001, 5);
  const hcn::SurfaceView view{s.p, s.t};
  hcn::ContactSearch search;
  search.build(view);
  const Vec3 up{0, 0, 1};
  // About 7 mm above the surface: no contact, but a face within 10 mm ahead.
  const Vec3 tip{0.031, 0.042, 0.004 + 0.002};
  const hcn::Aabb box{tip - Vec3{0.02, 0.02, 0.02}, tip + Vec3{0.02, 0.02, 0.02}};
  EXPECT_FALSE(search.find(view, box, tip, up, 0.02).hit);
  const auto ahead = search.find(view, box, tip, up, 0.02, 0.01);
  ASSERT_TRUE(ahead.hit);
  EXPECT_LT(ahead.t, 0.0);
  EXPECT_EQ(ahead.face, hcn::find_contact_brute(view, tip, up, 0.02, nullptr, 0.01).face);
  EXPECT_FALSE(search.find(view, box, tip, up, 0.02, 0.001).hit);  // not that close
  // Pressed in: the face just above the tool point (smallest |t|), not one further along the line.
  const Vec3 in{0.031, 0.042, -0.003};
  const auto pressed = search.find(view, box, in, up, 0.02, 0.01);
  ASSERT_TRUE(pressed.hit);
  EXPECT_GT(pressed.t, 0.0);
  EXPECT_EQ(pressed.face, hcn::find_contact_brute(view, in, up, 0.02).face);
  // Random points and approach ranges: the grid search equals the brute force over every face.
  std::uint32_t r = 12345u;
  auto uni = [&r](double lo, double hi) {
    r = r * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(r >> 8) / 16777216.0;
  };
  for (int k = 0; k < 200; ++k) {
    const Vec3 p{uni(0.0, 0.09), uni(0.0, 0.09), uni(-0.01, 0.01)};
    const double approach = uni(0.0, 0.008);
    const hcn::Aabb b{p - Vec3{0.03, 0.03, 0.03}, p + Vec3{0.03, 0.03, 0.03}};
    const auto g = search.find(view, b, p, up, 0.02, approach);
    const auto f = hcn::find_contact_brute(view, p, up, 0.02, nullptr, approach);
    ASSERT_EQ(g.hit, f.hit) << k;
    if (g.hit) {
      EXPECT_EQ(g.face, f.face) << k;
    }
  }
}

TEST(Validation, BadSurfacesNameFileFieldIndexValueAndExpectation) {
  tm_::Surface s = tm_::bumpy_grid(3, 0.01, 0, 1);
  s.t[3][1] = 99;
  hcn::ContactSearch search;
  try {
    search.build({s.p, s.t}, 0, "liver.obj");
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "liver.obj: triangles[3][1] = 99: expected a node index in [0, 16)");
  }
  s = tm_::bumpy_grid(3, 0.01, 0, 1);
  s.p[5].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(search.build({s.p, s.t}, 0, "x"), std::invalid_argument);
  s = tm_::bumpy_grid(3, 0.01, 0, 1);
  s.t[0][2] = s.t[0][0];
  EXPECT_THROW(search.build({s.p, s.t}, 0, "x"), std::invalid_argument);
  hcn::UniformGrid g;
  EXPECT_THROW(g.build(s.p, 0.0), std::invalid_argument);
}
