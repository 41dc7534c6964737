// Block 640 on the patch: converges to the static equilibrium, levels, and stays stable on stiff
// springs and light nodes where the literal step of equation (3) diverges.
#include "core/patch_relaxation.hpp"

#include <gtest/gtest.h>

#include "patch_fixtures.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class RelaxTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(RelaxTest, Scalars);

TYPED_TEST(RelaxTest, LevelsCountSpringHopsFromTheHeldNodes) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  ht::add_grid(p, g);
  p.finalize();
  bool held[ht::TestPatch<T>::kMaxNodes] = {};
  signed char level[ht::TestPatch<T>::kMaxNodes];
  const int c = 3 * 7 + 3;
  held[c] = true;
  hc::compute_levels(p, held, level);
  EXPECT_EQ(level[c], 0);
  EXPECT_EQ(level[c + 1], 1);
  EXPECT_EQ(level[c + 7 + 1], 1);  // diagonal spring
  EXPECT_EQ(level[c + 7 - 1], 2);  // no spring along the other diagonal
  EXPECT_EQ(level[0], 3);
}

// Stiff springs, light nodes: the capped step converges monotonically; the literal equation (3)
// step with the same dt blows up.
TYPED_TEST(RelaxTest, StiffSpringsLightNodesStayStable) {
  using T = TypeParam;
  for (const bool literal : {false, true}) {
    ht::TestPatch<T> p;
    ht::GridSpec<T> g;
    g.ks = T(1e7);
    g.home_ks = T(1e5);
    g.mass = T(1e-7);
    ht::add_grid(p, g);
    p.finalize();
    bool held[ht::TestPatch<T>::kMaxNodes] = {};
    signed char level[ht::TestPatch<T>::kMaxNodes];
    const int c = 3 * 7 + 3;
    held[c] = true;
    p.pos[c].z -= T(0.05);  // 5 spacings deep
    hc::compute_levels(p, held, level);
    hc::RelaxParams<T> prm;
    prm.stop_displacement = T(1e-9);
    if (literal) {
      prm.omega = T(1);
      prm.mass_step = true;
      prm.dt = T(1e-3);
    }
    T worst = T(0);
    T prev = std::numeric_limits<T>::infinity();
    int increases = 0;
    for (int pass = 0; pass < 60; ++pass) {
      // The literal variant: equation (3) from rest each pass, without the cap.
      if (literal) {
        for (int i = 0; i < p.node_count; ++i) {
          if (p.fixed[i] || held[i]) continue;
          const auto f = hc::static_net_force(p, i, p.pos[i]);
          p.pos[i] += f * (prm.dt * prm.dt / (T(2) * p.mass[i]));
        }
        T m = T(0);
        for (int i = 0; i < p.node_count; ++i) m = std::fmax(m, std::fabs(p.pos[i].z));
        worst = std::isfinite(m) ? std::fmax(worst, m) : std::numeric_limits<T>::infinity();
        if (!std::isfinite(m)) break;
      } else {
        const T move = hc::relax_pass(p, held, level, 100, prm);
        ASSERT_TRUE(std::isfinite(move));
        if (move > prev * T(1.0001) && move > T(1e-6)) ++increases;
        prev = move;
        for (int i = 0; i < p.node_count; ++i) {
          ASSERT_TRUE(hc::is_finite(p.pos[i]));
          worst = std::fmax(worst, std::fabs(p.pos[i].z));
        }
      }
    }
    if (literal) {
      EXPECT_GT(worst, T(1));  // diverged (metres of motion from a 5 cm press, or overflow)
    } else {
      EXPECT_LE(worst, T(0.05) * T(1.0001));  // nothing moves further than the held node
      EXPECT_LE(increases, 2);                 // the passes contract
    }
  }
}

// With zero-rest-length springs the problem is linear: the relaxed grid must satisfy equilibrium
// (zero net force on every free node).
TYPED_TEST(RelaxTest, ConvergesToStaticEquilibrium) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  g.zero_rest = true;
  ht::add_grid(p, g);
  p.finalize();
  bool held[ht::TestPatch<T>::kMaxNodes] = {};
  signed char level[ht::TestPatch<T>::kMaxNodes];
  const int c = 3 * 7 + 3;
  held[c] = true;
  p.pos[c].z -= T(0.004);
  hc::compute_levels(p, held, level);
  hc::RelaxParams<T> prm;
  prm.stop_displacement = std::is_same_v<T, float> ? T(2e-8) : T(1e-13);
  prm.max_passes = 5000;
  const auto r = hc::relax(p, held, level, 100, prm);
  EXPECT_TRUE(r.settled);
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i] || held[i]) continue;
    // Residual relative to the force scale ks * d.
    EXPECT_LT(hc::norm(hc::static_net_force(p, i, p.pos[i])), g.ks * T(0.004) * T(2e-3)) << i;
  }
  // Level limit: only nodes within the limit move.
  ht::TestPatch<T> q;
  ht::add_grid(q, g);
  q.finalize();
  q.pos[c].z -= T(0.004);
  hc::relax_pass(q, held, level, 1, prm);
  EXPECT_NE(q.pos[c + 1].z, q.home[c + 1].z);
  EXPECT_EQ(q.pos[c + 2].z, q.home[c + 2].z);
}
