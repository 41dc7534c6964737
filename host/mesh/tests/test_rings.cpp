// Level-n rings ([0052], [0064]) against a brute-force breadth-first search over an adjacency built
// straight from the face list (no half-springs involved), on random meshes and random seed sets.
#include <gtest/gtest.h>

#include <algorithm>
#include <queue>
#include <random>
#include <set>
#include <stdexcept>
#include <vector>

#include "hapticsim/mesh/edit.hpp"
#include "hapticsim/mesh/rings.hpp"
#include "random_meshes.hpp"

namespace hm = hapticsim::mesh;
using hm::Index;

namespace {

// Distance in edges from the seed set, -1 if unreachable or beyond max_level.
std::vector<int> brute_levels(std::size_t n, const std::vector<hm::Triangle>& faces, const std::vector<Index>& seeds) {
  std::vector<std::set<Index>> adj(n);
  for (const hm::Triangle& t : faces)
    for (int c = 0; c < 3; ++c) {
      adj[t[static_cast<std::size_t>(c)]].insert(t[static_cast<std::size_t>((c + 1) % 3)]);
      adj[t[static_cast<std::size_t>((c + 1) % 3)]].insert(t[static_cast<std::size_t>(c)]);
    }
  std::vector<int> d(n, -1);
  std::queue<Index> q;
  for (Index s : seeds)
    if (d[s] < 0) {
      d[s] = 0;
      q.push(s);
    }
  while (!q.empty()) {
    const Index v = q.front();
    q.pop();
    for (Index w : adj[v])
      if (d[w] < 0) {
        d[w] = d[v] + 1;
        q.push(w);
      }
  }
  return d;
}

void expect_rings_match(const hm::Rings& r, const std::vector<int>& d, std::uint32_t max_level) {
  // Each level holds exactly the nodes at that distance, each node once.
  std::vector<int> got(d.size(), -1);
  for (std::size_t k = 0; k < r.levels(); ++k) {
    EXPECT_FALSE(r.level(k).empty()) << "level " << k << " empty";
    for (Index v : r.level(k)) {
      EXPECT_EQ(got[v], -1) << "node " << v << " twice";
      got[v] = static_cast<int>(k);
    }
  }
  for (std::size_t v = 0; v < d.size(); ++v) {
    const int want = (d[v] >= 0 && static_cast<std::uint32_t>(d[v]) <= max_level) ? d[v] : -1;
    EXPECT_EQ(got[v], want) << "node " << v;
  }
}

TEST(Rings, MatchBruteForceBfsOnRandomMeshes) {
  std::mt19937 rng(20261214);
  hm::RingFinder finder;  // reused across meshes of different sizes on purpose
  hm::Rings rings;
  for (int trial = 0; trial < 60; ++trial) {
    const hm::Surface s = hm::testing::random_surface(rng);
    const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    for (int q = 0; q < 8; ++q) {
      std::vector<Index> seeds;
      const unsigned count = std::uniform_int_distribution<unsigned>(1, 5)(rng);
      for (unsigned i = 0; i < count; ++i)
        seeds.push_back(std::uniform_int_distribution<Index>(0, static_cast<Index>(m.node_count() - 1))(rng));
      seeds.push_back(seeds.front());  // a duplicate seed must not appear twice
      const std::uint32_t max_level = q == 0 ? hm::kAllLevels : std::uniform_int_distribution<std::uint32_t>(0, 6)(rng);
      finder.find(m, seeds, max_level, rings);
      expect_rings_match(rings, brute_levels(m.node_count(), s.faces, seeds), max_level);
      ASSERT_FALSE(::testing::Test::HasFailure()) << "trial " << trial << " query " << q;
    }
  }
}

TEST(Rings, LevelOneIsTheLevelOneConnectedNodes) {
  // [0052]: on the tetrahedron the level-one-connected nodes of V0 are V1, V2, V3.
  const std::vector<hm::Vec3d> n{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const hm::Mesh m = hm::build_mesh(n, std::vector<hm::Triangle>{{0, 1, 3}, {0, 3, 2}, {0, 2, 1}, {1, 2, 3}}, {});
  hm::RingFinder f;
  hm::Rings r;
  const std::vector<Index> x{0};
  f.find(m, x, 5, r);
  ASSERT_EQ(r.levels(), 2u);
  std::vector<Index> l1(r.level(1).begin(), r.level(1).end());
  std::sort(l1.begin(), l1.end());
  EXPECT_EQ(l1, (std::vector<Index>{1, 2, 3}));
}

TEST(Rings, DiscRingsAreTheConcentricRings) {
  // From the disc centre, level k is exactly generator ring k (6k nodes).
  const hm::Surface s = hm::make_disc(1.0, 6);
  const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
  hm::RingFinder f;
  hm::Rings r;
  const std::vector<Index> x{0};
  f.find(m, x, hm::kAllLevels, r);
  ASSERT_EQ(r.levels(), 7u);
  for (std::size_t k = 1; k < 7; ++k) {
    EXPECT_EQ(r.level(k).size(), 6 * k);
    for (Index v : r.level(k)) EXPECT_NEAR(norm(m.home[v]), static_cast<double>(k) / 6.0, 1e-12);
  }
}

TEST(Rings, WorkIsProportionalToTheRingNotTheMesh) {
  // The same level-2 query on a small and a 100x larger grid touches the same number of nodes; the
  // finder's output size is the measure of its work (it visits only ring nodes' half-springs).
  hm::RingFinder f;
  hm::Rings small_r, big_r;
  const hm::Surface a = hm::make_grid(10, 10, 1, 1), b = hm::make_grid(100, 100, 1, 1);
  const hm::Mesh ma = hm::build_mesh(a.nodes, a.faces, {}), mb = hm::build_mesh(b.nodes, b.faces, {});
  const std::vector<Index> xa{5 * 11 + 5}, xb{50 * 101 + 50};
  f.find(ma, xa, 2, small_r);
  f.find(mb, xb, 2, big_r);
  EXPECT_EQ(small_r.nodes.size(), big_r.nodes.size());
}

TEST(Rings, StillCorrectAfterEdgeSplits) {
  std::mt19937 rng(7);
  hm::Surface s = hm::make_grid(6, 5, 1, 1);
  hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
  for (int i = 0; i < 40; ++i) {
    const Index h = std::uniform_int_distribution<Index>(0, static_cast<Index>(m.half_spring_count() - 1))(rng);
    (void)hm::split_edge(m, h, 0.5, 1e-3);
  }
  std::vector<hm::Triangle> faces(m.face_nodes.begin(), m.face_nodes.end());
  hm::RingFinder f;
  hm::Rings r;
  const std::vector<Index> x{0, static_cast<Index>(m.node_count() - 1)};
  f.find(m, x, 4, r);
  expect_rings_match(r, brute_levels(m.node_count(), faces, x), 4);
}

TEST(Rings, SpringsOfANodeSetMatchBruteForce) {
  std::mt19937 rng(42);
  hm::RingFinder f;
  hm::Rings r;
  std::vector<Index> inner, crossing;
  for (int trial = 0; trial < 30; ++trial) {
    const hm::Surface s = hm::testing::random_surface(rng);
    const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    // A patch-like set: a random node and its level-one ring, listed with a duplicate.
    const std::vector<Index> seed{std::uniform_int_distribution<Index>(0, static_cast<Index>(m.node_count() - 1))(rng)};
    f.find(m, seed, 1, r);
    std::vector<Index> set(r.nodes.begin(), r.nodes.end());
    set.push_back(set.back());
    f.springs_of(m, set, inner, crossing);
    std::vector<char> member(m.node_count(), 0);
    for (Index v : set) member[v] = 1;
    std::vector<Index> want_inner, want_cross;
    for (Index e = 0; e < m.edge_count(); ++e) {
      const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
      if (member[a] != 0 && member[b] != 0) want_inner.push_back(e);
      if (member[a] != 0 && member[b] == 0) want_cross.push_back(2 * e);
      if (member[b] != 0 && member[a] == 0) want_cross.push_back(2 * e + 1);
    }
    std::vector<Index> got_inner = inner, got_cross = crossing;
    std::sort(got_inner.begin(), got_inner.end());
    std::sort(got_cross.begin(), got_cross.end());
    EXPECT_EQ(got_inner, want_inner) << "trial " << trial;
    EXPECT_EQ(got_cross, want_cross) << "trial " << trial;
    for (Index h : crossing) EXPECT_EQ(member[hm::terminal_node(m, h)], 0);
  }
}

TEST(Rings, BadSeedIsAClearError) {
  const hm::Surface s = hm::make_grid(2, 2, 1, 1);
  const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
  hm::RingFinder f;
  hm::Rings r;
  const std::vector<Index> x{1, 9};
  try {
    f.find(m, x, 1, r);
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("seed 1 = node 9"), std::string::npos) << e.what();
  }
  const std::vector<Index> none;
  f.find(m, none, 3, r);
  EXPECT_EQ(r.levels(), 0u);
}

}  // namespace
