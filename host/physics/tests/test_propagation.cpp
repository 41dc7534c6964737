// Method 300 (Fig. 6): the Y set of block 320, level-by-level growth ([0064]), the level cap,
// per-group continue rules, the block 380 completion rule, active-set = full-mesh with zero
// thresholds, symmetry, and cost that does not depend on the mesh size.
#include "hapticsim/physics/propagation.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_util.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

namespace {

hp::PropagationConfig base_config(hp::Integrator integ = hp::Integrator::kSymplecticEuler) {
  hp::PropagationConfig cfg;
  cfg.integrator = integ;
  cfg.dt = 2e-4;
  return cfg;
}

void poke(hp::Propagator& prop, const hp::SpringSystem& s, std::uint32_t node, double depth) {
  const std::uint32_t x[] = {node};
  const Vec3d p[] = {s.home[node] + Vec3d{0, 0, -depth}};
  prop.displace(x, p);
}

// A poke at the grid's centre with a level cap of 3, run until block 380 ends it.
hp::PropagationConfig capped_config() {
  hp::PropagationConfig cfg = base_config();
  cfg.groups[0].max_level = 3;
  cfg.groups[0].min_displacement = 1e-12;
  return cfg;
}

void run_to_completion(hp::Propagator& prop) {
  int steps = 0;
  while (prop.step() && steps < 20000) ++steps;
}

}  // namespace

TEST(Propagation, FirstIterationMovesExactlyYThenOneLevelPerIteration) {
  hp::SpringSystem s = hp::testing::grid_system(21, 21);
  const std::uint32_t c = hp::testing::centre(21, 21);
  const auto bfs = hp::testing::bfs_levels(s, {c});
  hp::PropagationConfig cfg = base_config(hp::Integrator::kPatentEq3);
  hp::Propagator prop(s, cfg);
  poke(prop, s, c, 1e-3);
  for (std::uint32_t it = 1; it <= 4; ++it) {
    prop.step();
    for (std::uint32_t n = 0; n < s.node_count(); ++n) {
      const bool moved = !(s.position[n] == s.home[n]);
      if (bfs[n] > it) {
        EXPECT_FALSE(moved) << "iteration " << it << " node " << n << " level " << bfs[n];
      } else if (bfs[n] == it) {
        // [0064]: after iteration k the level-k nodes have been displaced (blocks 330/335 for k = 1).
        EXPECT_TRUE(moved) << "iteration " << it << " node " << n;
      }
    }
  }
}

TEST(Propagation, StopsExactlyAtTheLevelCap) {
  hp::SpringSystem s = hp::testing::grid_system(25, 25);
  const std::uint32_t c = hp::testing::centre(25, 25);
  const auto bfs = hp::testing::bfs_levels(s, {c});
  hp::Propagator prop(s, capped_config());
  poke(prop, s, c, 1e-3);
  run_to_completion(prop);
  EXPECT_TRUE(prop.stats().complete);
  bool some_level3_moved = false;
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    if (bfs[n] > 3) {
      EXPECT_EQ(s.position[n], s.home[n]) << "node " << n << " at level " << bfs[n];
    } else {
      EXPECT_EQ(prop.level(n), bfs[n]) << "node " << n;
    }
    if (bfs[n] == 3 && !(s.position[n] == s.home[n])) some_level3_moved = true;
  }
  EXPECT_TRUE(some_level3_moved);
  EXPECT_EQ(prop.stats().max_level_reached, 3u);
}

class ActiveEqualsFull : public ::testing::TestWithParam<hp::Integrator> {};

TEST_P(ActiveEqualsFull, ZeroThresholdsGiveTheFullMeshResult) {
  hp::SpringSystem a = hp::testing::grid_system(15, 13);
  hp::SpringSystem b = a;
  const std::uint32_t c = hp::testing::centre(15, 13);
  hp::PropagationConfig ca = base_config(GetParam());
  ca.groups[0].min_displacement = 0.0;
  hp::PropagationConfig cb = ca;
  cb.mode = hp::PropagationMode::kFullMesh;
  hp::Propagator pa(a, ca), pb(b, cb);
  poke(pa, a, c, 1e-3);
  poke(pb, b, c, 1e-3);
  for (int i = 0; i < 60; ++i) {
    pa.step();
    pb.step();
  }
  for (std::uint32_t n = 0; n < a.node_count(); ++n) {
    EXPECT_NEAR(a.position[n].x, b.position[n].x, 1e-14);
    EXPECT_NEAR(a.position[n].y, b.position[n].y, 1e-14);
    EXPECT_NEAR(a.position[n].z, b.position[n].z, 1e-14);
  }
  EXPECT_NEAR(pa.held_force().z, pb.held_force().z, 1e-9);
  EXPECT_EQ(pa.stats().energy_growth_events + pa.stats().non_finite_events, 0) << pa.stats().last_event;
  EXPECT_EQ(pb.stats().energy_growth_events + pb.stats().non_finite_events, 0) << pb.stats().last_event;
  EXPECT_LT(pa.stats().node_iterations, pb.stats().node_iterations);  // the front had not reached the edge early on
}

// The explicit integrators only: an implicit step couples the whole free set at once, so on an active
// set (whose boundary is held for the step) it is a local approximation by design; see the next test.
INSTANTIATE_TEST_SUITE_P(Explicit, ActiveEqualsFull,
                         ::testing::Values(hp::Integrator::kPatentEq3, hp::Integrator::kSymplecticEuler,
                                           hp::Integrator::kVelocityVerlet),
                         [](const auto& param_info) { return std::string(hp::to_string(param_info.param)); });

TEST(Propagation, ImplicitActiveSetReachesTheFullMeshEquilibrium) {
  hp::SpringSystem a = hp::testing::grid_system(9, 9);
  hp::SpringSystem b = a;
  const std::uint32_t c = hp::testing::centre(9, 9);
  hp::PropagationConfig ca = base_config(hp::Integrator::kImplicitEuler);
  ca.dt = 2e-3;
  ca.groups[0].min_displacement = 1e-11;
  hp::PropagationConfig cb = ca;
  cb.mode = hp::PropagationMode::kFullMesh;
  hp::Propagator pa(a, ca), pb(b, cb);
  poke(pa, a, c, 1e-3);
  poke(pb, b, c, 1e-3);
  for (int i = 0; i < 150 && pa.step(); ++i) {
  }
  for (int i = 0; i < 150 && pb.step(); ++i) {
  }
  EXPECT_TRUE(pa.stats().complete);
  for (std::uint32_t n = 0; n < a.node_count(); ++n) EXPECT_NEAR(a.position[n].z, b.position[n].z, 1e-8);
}

TEST(Propagation, CentrePokeIsMirrorSymmetric) {
  const std::uint32_t nx = 17, ny = 17;
  hp::SpringSystem s = hp::testing::grid_system(nx, ny);
  hp::PropagationConfig cfg = base_config();
  cfg.groups[0].min_displacement = 1e-10;
  hp::Propagator prop(s, cfg);
  poke(prop, s, hp::testing::centre(nx, ny), 1e-3);
  for (int i = 0; i < 300 && prop.step(); ++i) {
  }
  for (std::uint32_t iy = 0; iy < ny; ++iy) {
    for (std::uint32_t ix = 0; ix < nx; ++ix) {
      const Vec3d u = s.position[iy * nx + ix] - s.home[iy * nx + ix];
      const Vec3d m = s.position[iy * nx + (nx - 1 - ix)] - s.home[iy * nx + (nx - 1 - ix)];
      const Vec3d t = s.position[ix * nx + iy] - s.home[ix * nx + iy];  // transpose: also a symmetry
      EXPECT_NEAR(u.x, -m.x, 1e-15);
      EXPECT_NEAR(u.y, m.y, 1e-15);
      EXPECT_NEAR(u.z, m.z, 1e-15);
      EXPECT_NEAR(u.z, t.z, 1e-15);
    }
  }
}

TEST(Propagation, CompletesWhenEveryDecisionIsNo) {
  hp::SpringSystem s = hp::testing::grid_system(31, 31);
  hp::PropagationConfig cfg = base_config();
  cfg.groups[0].min_displacement = 1e-8;
  hp::Propagator prop(s, cfg);
  poke(prop, s, hp::testing::centre(31, 31), 1e-3);
  int steps = 0;
  while (prop.step()) ASSERT_LT(++steps, 100000);
  EXPECT_TRUE(prop.stats().complete);
  EXPECT_EQ(prop.stats().active_nodes, 0u);
  EXPECT_TRUE(prop.active_nodes().empty());
  EXPECT_FALSE(prop.step());  // stays complete without new input
  // The poke has been felt: the held force points back up.
  EXPECT_GT(prop.held_force().z, 0.0);
}

TEST(Propagation, ForceThresholdAndPerGroupRules) {
  const std::uint32_t nx = 21, ny = 21;
  hp::SpringSystem s = hp::testing::grid_system(nx, ny);
  hp::PropagationConfig cfg = base_config();
  cfg.groups = {hp::ContinueRule{1e-9, -1.0, hp::kNoLevelCap}, hp::ContinueRule{-1.0, -1.0, 0}};
  cfg.node_group.assign(s.node_count(), 0);
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    if (s.home[n].x > 0.5e-3) cfg.node_group[n] = 1;  // the right half never moves (level cap 0)
  }
  hp::Propagator prop(s, cfg);
  poke(prop, s, hp::testing::centre(nx, ny), 1e-3);
  for (int i = 0; i < 5000 && prop.step(); ++i) {
  }
  bool left_moved = false;
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    if (cfg.node_group[n] == 1) {
      EXPECT_EQ(s.position[n], s.home[n]) << n;
    }
    if (s.home[n].x < -0.5e-3 && !(s.position[n] == s.home[n])) left_moved = true;
  }
  EXPECT_TRUE(left_moved);

  // A force threshold above every force in the mesh: only the block 320 forces are computed and no
  // node continues, so nothing but X moves.
  hp::SpringSystem s2 = hp::testing::grid_system(nx, ny);
  hp::PropagationConfig c2 = base_config();
  c2.groups[0] = hp::ContinueRule{-1.0, 1e6, hp::kNoLevelCap};
  hp::Propagator p2(s2, c2);
  poke(p2, s2, hp::testing::centre(nx, ny), 1e-3);
  EXPECT_FALSE(p2.step());
  for (std::uint32_t n = 0; n < s2.node_count(); ++n) {
    if (n != hp::testing::centre(nx, ny)) {
      EXPECT_EQ(s2.position[n], s2.home[n]);
    }
  }
}

TEST(Propagation, WorkDoesNotGrowWithMeshSize) {
  // The same poke on a 81x81 and a 161x161 grid: identical node iterations (the front never reaches
  // the border), i.e. the cost is proportional to the active set, not the mesh.
  std::uint64_t work[2] = {0, 0};
  int k = 0;
  for (const std::uint32_t side : {81u, 161u}) {
    hp::SpringSystem s = hp::testing::grid_system(side, side);
    hp::PropagationConfig cfg = base_config();
    cfg.groups[0].min_displacement = 1e-8;
    hp::Propagator prop(s, cfg);
    poke(prop, s, hp::testing::centre(side, side), 1e-3);
    for (int i = 0; i < 100000 && prop.step(); ++i) {
    }
    EXPECT_TRUE(prop.stats().complete);
    EXPECT_LT(prop.stats().peak_active_nodes, 81u * 81u / 2u);
    work[k++] = prop.stats().node_iterations;
  }
  EXPECT_EQ(work[0], work[1]);
}

TEST(Propagation, BadConfigurationAndInputAreReported) {
  hp::SpringSystem s = hp::testing::grid_system(4, 4);
  hp::PropagationConfig cfg = base_config();
  cfg.dt = -1.0;
  try {
    hp::Propagator p(s, cfg);
    FAIL();
  } catch (const hp::PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("dt = -1"), std::string::npos);
  }
  cfg = base_config();
  cfg.node_group.assign(16, 0);
  cfg.node_group[5] = 3;
  try {
    hp::Propagator p(s, cfg);
    FAIL();
  } catch (const hp::PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("node_group[5] = 3: expected a group index < 1"), std::string::npos);
  }
  hp::Propagator p(s, base_config());
  const std::uint32_t x[] = {99};
  const Vec3d pos[] = {{0, 0, 0}};
  try {
    p.displace(x, pos);
    FAIL();
  } catch (const hp::PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("nodes[0] = 99: expected a node index < 16"), std::string::npos);
  }
}

// touched_nodes() covers every node that moved since the displace (a caller mirroring positions
// elsewhere, like host/contact's PhysicsBridge, copies only those) and stays local to the wave.
TEST(Propagation, TouchedNodesCoverEveryMovedNode) {
  hp::SpringSystem s = hp::testing::grid_system(31, 31);
  const std::uint32_t c = hp::testing::centre(31, 31);
  hp::PropagationConfig cfg = base_config();
  cfg.groups[0].min_displacement = 1e-9;
  hp::Propagator prop(s, cfg);
  poke(prop, s, c, 1e-3);
  for (int i = 0; i < 6; ++i) prop.step();
  std::vector<bool> touched(s.node_count(), false);
  for (const std::uint32_t n : prop.touched_nodes()) touched[n] = true;
  std::size_t moved = 0;
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    if (!(s.position[n] == s.home[n])) {
      ++moved;
      EXPECT_TRUE(touched[n]) << n;
    }
  }
  EXPECT_GT(moved, 10u);
  EXPECT_LT(prop.touched_nodes().size(), s.node_count() / 4);
}

// A level cap gives levels to nodes just beyond it without touching them. A restart after a topology edit (a
// cut retiring the springs that reached such a node) drops those levels too: the restarted propagator is as a
// new one, whose levels are all unset.
TEST(Propagation, RestartDropsLevelsBeyondTheCapReachedThroughRetiredSprings) {
  hp::SpringSystem s = hp::testing::grid_system(25, 25);
  const std::uint32_t c = hp::testing::centre(25, 25);
  const auto bfs = hp::testing::bfs_levels(s, {c});
  hp::Propagator prop(s, capped_config());
  poke(prop, s, c, 1e-3);
  run_to_completion(prop);
  std::uint32_t beyond = 0;
  while (beyond < s.node_count() && (bfs[beyond] != 4 || prop.level(beyond) != 4)) ++beyond;
  ASSERT_LT(beyond, s.node_count()) << "no node beyond the cap got a level";
  while (s.degree(beyond) > 0) hp::retire_spring(s, s.adj_spring[s.adj_begin[beyond]]);
  prop.restart({});
  for (std::uint32_t n = 0; n < s.node_count(); ++n) EXPECT_EQ(prop.level(n), hp::kNoLevelCap) << "node " << n;
}

// The guard's step bound after a topology edit: kept when the edit makes no stiffer spot than the system had,
// tightened when a new node is lighter and stiffer than any before (a cut's sliver).
TEST(Propagation, RestartTightensTheStepBoundOnlyForAStifferSpot) {
  hp::SpringSystem s = hp::testing::grid_system(9, 9);
  const std::uint32_t c = hp::testing::centre(9, 9);
  hp::Propagator prop(s, base_config());
  const double bound = prop.step_bound();
  ASSERT_TRUE(std::isfinite(bound));
  const std::uint32_t same[] = {c};
  prop.restart({}, same);
  EXPECT_EQ(prop.step_bound(), bound);
  hp::add_nodes(s, 1);
  const auto v = static_cast<std::uint32_t>(s.node_count() - 1);
  s.home[v] = s.position[v] = s.prev_position[v] = s.home[c] + Vec3d{2e-4, 0, 0};
  s.mass[v] = s.mass[c] / 50;
  s.inv_mass[v] = 1.0 / s.mass[v];
  s.home_ks[v] = s.home_ks[c];
  (void)hp::add_spring(s, c, v, s.ks[s.adj_spring[s.adj_begin[c]]], 0.0, 2e-4);
  const std::uint32_t changed[] = {c, v};
  prop.restart({}, changed);
  EXPECT_LT(prop.step_bound(), 0.9 * bound);
}
