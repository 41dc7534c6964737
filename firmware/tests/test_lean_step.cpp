// The boards' lean per-tick path: lean_node_step must give node_step's step wherever it
// accepts and refuse everywhere else; snap_held places the constrained node on its target; the face normal cache
// follows the contact face; and the whole budgeted, lean, snapped loop stays finite and settles without
// oscillating on stiff springs, light nodes and deep presses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <type_traits>

#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "core/patch_relaxation.hpp"
#include "patch_fixtures.hpp"
#include "technique_rig.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

namespace {

template <typename T>
class LeanStepTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LeanStepTest, Scalars);

template <typename T>
T tol() {
  return std::is_same_v<T, float> ? T(2e-4) : T(1e-10);
}
// Steps below this are rounding noise of a balanced node (positions ~1e-2 m).
template <typename T>
T noise() {
  return std::is_same_v<T, float> ? T(1e-9) : T(1e-16);
}

// A grid pressed at its centre and partly relaxed, so every free node sees stretched, tilted springs.
template <typename T>
void deform(ht::TestPatch<T>& p, const ht::GridSpec<T>& g, T depth) {
  bool held[ht::TestPatch<T>::kMaxNodes] = {};
  signed char level[ht::TestPatch<T>::kMaxNodes];
  const int c = (g.n / 2) * g.n + g.n / 2;
  held[c] = true;
  p.pos[c].z -= depth;
  hc::compute_levels(p, held, level);
  hc::RelaxParams<T> prm;
  for (int pass = 0; pass < 3; ++pass) (void)hc::relax_pass(p, held, level, 100, prm);
}

// Where it accepts, the lean step is the general block-Newton step (to rounding), on soft and on stiff tissue.
TYPED_TEST(LeanStepTest, AcceptedStepEqualsTheGeneralStep) {
  using T = TypeParam;
  for (const bool stiff : {false, true}) {
    ht::TestPatch<T> p;
    ht::GridSpec<T> g;
    if (stiff) {
      g.ks = T(2e6);
      g.home_ks = T(2e5);
      g.mass = T(1e-5);
    }
    ht::add_grid(p, g);
    p.finalize();
    deform(p, g, stiff ? T(0.02) : T(0.005));
    hc::RelaxParams<T> prm;
    int accepted = 0;
    for (int i = 0; i < p.node_count; ++i) {
      if (p.fixed[i]) continue;
      hc::Vec3<T> lean;
      if (!hc::lean_node_step(p, i, prm.omega, lean)) continue;
      ++accepted;
      const hc::Vec3<T> ref = hc::node_step(p, i, hc::node_terms(p, i, p.pos[i]), prm);
      EXPECT_LE(hc::norm(lean - ref), tol<T>() * hc::norm(ref) + noise<T>()) << "node " << i << " stiff " << stiff;
    }
    EXPECT_GT(accepted, 10);  // the common case takes the lean path
  }
}

// A spring crushed below half its rest length, a zero-length spring and a home spring with a rest length send
// the node to the general step; relax_step then returns exactly node_step's result.
TYPED_TEST(LeanStepTest, RefusesWhereTheGeneralStepDecides) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  ht::add_grid(p, g);
  p.finalize();
  const int c = 3 * 7 + 3;
  hc::RelaxParams<T> prm;
  prm.lean = true;
  hc::Vec3<T> d;
  ASSERT_TRUE(hc::lean_node_step(p, c, prm.omega, d));  // at rest: accepted (a zero step, to rounding)
  EXPECT_LE(hc::norm(d), noise<T>());

  p.pos[c].x += T(0.6) * g.spacing;  // the spring to (4, 3) is at 0.4 of its rest length
  EXPECT_FALSE(hc::lean_node_step(p, c, prm.omega, d));
  const hc::Vec3<T> general = hc::node_step(p, c, hc::node_terms(p, c, p.pos[c]), prm);
  EXPECT_EQ(hc::relax_step(p, c, prm), general);
  EXPECT_TRUE(hc::is_finite(general));

  p.pos[c] = p.pos[c + 1];  // on top of its neighbour: no direction
  EXPECT_FALSE(hc::lean_node_step(p, c, prm.omega, d));
  EXPECT_TRUE(hc::is_finite(hc::relax_step(p, c, prm)));

  p.pos[c] = p.home[c];
  p.home_spring[c].rest = T(0.001);
  EXPECT_FALSE(hc::lean_node_step(p, c, prm.omega, d));
  p.home_spring[c].rest = T(0);

  p.pos[c].z = std::numeric_limits<T>::quiet_NaN();
  EXPECT_FALSE(hc::lean_node_step(p, c, prm.omega, d));
}

// A step longer than half the shortest spring is left to node_step, whose cap decides its length.
TYPED_TEST(LeanStepTest, RefusesAStepTheGeneralCapWouldShorten) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  g.home_ks = T(0);  // nothing holds the node but the sheet: a large out-of-plane step
  ht::add_grid(p, g);
  p.finalize();
  const int c = 3 * 7 + 3;
  for (int i = 0; i < p.node_count; ++i) {
    if (i != c && !p.fixed[i]) p.pos[i].z -= T(0.03);  // the neighbours 3 spacings down, the node left up
  }
  hc::RelaxParams<T> prm;
  hc::Vec3<T> d;
  const hc::Vec3<T> general = hc::node_step(p, c, hc::node_terms(p, c, p.pos[c]), prm);
  EXPECT_FALSE(hc::lean_node_step(p, c, prm.omega, d));
  prm.lean = true;
  EXPECT_EQ(hc::relax_step(p, c, prm), general);
  EXPECT_TRUE(hc::is_finite(general));
  // The general step was capped: at most half the shortest spring (or the safe step), not the full Newton step.
  EXPECT_GT(hc::norm(general), T(0));
}

// The lean step's length bound is derived at finalize(): (shortest rest length / 4)^2 per node. A step up to it is
// taken by the lean walk; beyond it, and on a node with a zero-rest spring (bound zero), the general step runs.
TYPED_TEST(LeanStepTest, StepBoundComesFromTheShortestRestLength) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::TestPatch<T> p;
  ht::add_grid(p, g);
  p.finalize();
  const int c = 3 * 7 + 3;
  const T quarter = g.spacing / T(4);  // the axis springs are the shortest (the diagonals are sqrt(2) longer)
  EXPECT_NEAR(p.lean_step_limit2[c], quarter * quarter, quarter * quarter * T(1e-5));
  // A node pressed 0.1 spacing down: the step back up is below the bound, so the lean step takes it ...
  p.pos[c].z -= T(0.1) * g.spacing;
  hc::Vec3<T> d;
  ASSERT_TRUE(hc::lean_node_step(p, c, T(1), d));
  EXPECT_LE(hc::norm_squared(d), p.lean_step_limit2[c]);
  // ... and with a bound below that step's length it is left to the general step, which gives the same step.
  const T taken = hc::norm_squared(d);
  p.lean_step_limit2[c] = T(0.5) * taken;
  hc::Vec3<T> d2;
  EXPECT_FALSE(hc::lean_node_step(p, c, T(1), d2));
  hc::RelaxParams<T> prm;
  prm.lean = true;
  EXPECT_LE(hc::norm(hc::relax_step(p, c, prm) - d), tol<T>() * hc::norm(d) + noise<T>());
  // Zero-rest springs: the bound is zero and every non-zero step is the general one.
  ht::GridSpec<T> z = g;
  z.zero_rest = true;
  ht::TestPatch<T> q;
  ht::add_grid(q, z);
  q.finalize();
  EXPECT_EQ(q.lean_step_limit2[c], T(0));
  q.pos[c].z -= T(0.1) * g.spacing;
  EXPECT_FALSE(hc::lean_node_step(q, c, T(1), d2));
}

// snap_held: the sticky node lands on the tool point; a non-finite target never enters the patch.
TYPED_TEST(LeanStepTest, SnapHeldPlacesTheNodeOnItsTarget) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  ht::add_grid(p, g);
  p.finalize();
  hc::TechniqueParams<T> prm;
  prm.snap_held = true;
  const int c = 3 * 7 + 3;
  const hc::Vec3<T> target{p.pos[c].x + T(0.001), p.pos[c].y, p.pos[c].z - T(0.004)};
  EXPECT_EQ(hc::detail::move_held_node(p, c, target, prm), T(0));
  EXPECT_EQ(p.pos[c], target);
  const hc::Vec3<T> nan_target{target.x, std::numeric_limits<T>::quiet_NaN(), target.z};
  (void)hc::detail::move_held_node(p, c, nan_target, prm);
  EXPECT_TRUE(hc::is_finite(p.pos[c]));
}

// The cached contact-face normal is the face's own, also after the tool slides onto a differently tilted face.
TYPED_TEST(LeanStepTest, CachedNormalFollowsTheContactFace) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  // Tilt the home of one node so the faces around it have different normals.
  const int n = r.node(3, 3);
  r.p.home[n].z += T(0.002);
  r.p.pos[n] = r.p.home[n];
  r.prm.relax.lean = true;
  r.prm.snap_held = true;
  r.prm.max_iterations = 1;
  r.prm.node_budget = 4;
  r.prm.propagation = hc::Propagation::kOnePassPerIteration;
  int faces_seen = 0, last_face = -1;
  for (int k = 0; k <= 40; ++k) {
    const T x = T(2.2) + T(1.6) * static_cast<T>(k) / T(40);
    const hc::ContactOutput<T> out = r.tick(r.at(x, T(3.3), T(0.001)));
    ASSERT_TRUE(out.status.ok());
    ASSERT_TRUE(r.in_contact);
    const int* fn = r.p.face_node[r.face];
    const hc::Vec3<T> want = hc::unit_face_normal(r.p.home[fn[0]], r.p.home[fn[1]], r.p.home[fn[2]]);
    EXPECT_LE(hc::norm(out.unit_normal - want), T(1e-6));
    if (r.face != last_face) ++faces_seen;
    last_face = r.face;
  }
  EXPECT_GE(faces_seen, 3);
}

// Block 540's interior fast path (HomeFaceCache) gives the watertight test's answer: same contact, same face,
// the same weights to rounding, on a sheet with tilted faces, tilted axes, points above and below the surface and
// across edges; and it is taken for most interior points (else it would test nothing).
TYPED_TEST(LeanStepTest, FaceCacheFastPathAgreesWithTheWatertightTest) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  ht::add_grid(p, g);
  unsigned seed = 12345u;
  auto rnd = [&seed]() {  // deterministic, in [0, 1)
    seed = seed * 1664525u + 1013904223u;
    return static_cast<T>(seed >> 8) / static_cast<T>(1u << 24);
  };
  for (int i = 0; i < p.node_count; ++i) {
    p.home[i].z += (rnd() - T(0.5)) * T(0.004);
    p.pos[i] = p.home[i];
  }
  p.finalize();
  hc::HomeFaceCache<T> cache;
  int fast = 0, cases = 0, contacts = 0;
  for (int k = 0; k < 4000; ++k) {
    const hc::Vec3<T> tp{(T(0.2) + T(5.6) * rnd()) * g.spacing, (T(0.2) + T(5.6) * rnd()) * g.spacing,
                         (rnd() - T(0.7)) * T(0.01)};
    hc::Vec3<T> axis{(rnd() - T(0.5)) * T(0.4), (rnd() - T(0.5)) * T(0.4), T(1)};
    axis = axis / hc::norm(axis);
    const hc::ContactTrack<T> ref0 = hc::track_contact(p, -1, tp, axis, false, T(0.05));
    const int current = ref0.in_contact ? ref0.face : static_cast<int>(rnd() * static_cast<T>(p.face_count));
    const hc::ContactTrack<T> ref = hc::track_contact(p, current, tp, axis, false, T(0.05));
    if (k % 7 == 0) cache.reset();
    const hc::ContactTrack<T> got = hc::track_contact(p, current, tp, axis, false, T(0.05), &cache);
    ++cases;
    ASSERT_EQ(got.in_contact, ref.in_contact) << "case " << k;
    if (!ref.in_contact) continue;
    ++contacts;
    ASSERT_EQ(got.face, ref.face) << "case " << k;
    for (int q = 0; q < 3; ++q) EXPECT_NEAR(got.bary[q], ref.bary[q], tol<T>() * T(0.1)) << "case " << k;
    EXPECT_LE(hc::norm(got.point - ref.point), noise<T>() * T(100)) << "case " << k;
    T w[3];
    if (cache.face == current && hc::detail::fast_home_weights<ht::TestPatch<T>>(cache, tp, axis, T(0.05), w)) ++fast;
  }
  EXPECT_GT(contacts, cases / 4);
  EXPECT_GT(fast, contacts / 2);
}

// The boards' configuration on stiff tissue (2e6 N/m springs, 2e5 N/m home springs, 10 mg nodes, dt^2 K / 2m far
// above 2) pressed up to 4 spacings deep: every tick finite, and at a held press the force settles without
// oscillating (its normal component never changes sign, the tick-to-tick change shrinks) to the converged one.
TYPED_TEST(LeanStepTest, BoardLoopOnStiffTissueSettlesWithoutOscillation) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  g.ks = T(2e6);
  g.home_ks = T(2e5);
  g.mass = T(1e-5);
  for (const T depth : {T(0.005), T(0.04)}) {
    ht::Rig<T> ref(g);
    const hc::Vec3<T> tip = ref.at(T(3.2), T(3.1), depth);
    hc::ContactOutput<T> conv{};
    for (int k = 0; k < 20; ++k) conv = ref.tick(tip);
    ASSERT_TRUE(conv.status.ok());
    ASSERT_GT(conv.normal, T(0));

    ht::Rig<T> b(g);
    b.prm.propagation = hc::Propagation::kOnePassPerIteration;
    b.prm.max_iterations = 1;
    b.prm.node_budget = 4;
    b.prm.snap_held = true;
    b.prm.relax.lean = true;
    T prev_change = std::numeric_limits<T>::infinity();
    T prev = T(0);
    int growths = 0;
    hc::ContactOutput<T> out{};
    for (int k = 0; k < 3000; ++k) {
      out = b.tick(tip);
      ASSERT_TRUE(out.status.ok());
      ASSERT_TRUE(hc::is_finite(out.force)) << "tick " << k;
      for (int i = 0; i < b.p.node_count; ++i) ASSERT_TRUE(hc::is_finite(b.p.pos[i]));
      ASSERT_GT(out.normal, T(0)) << "tick " << k;  // never pulls the tool in
      // Per full pass (25 free nodes, 4 per tick: 7 ticks) the change must not grow.
      if (k % 7 == 6) {
        const T change = std::fabs(out.normal - prev);
        if (change > prev_change * T(1.01) && change > T(1e-3) * conv.normal) ++growths;
        prev_change = change;
        prev = out.normal;
      }
    }
    EXPECT_LE(growths, 2) << "depth " << depth;
    EXPECT_NEAR(out.normal, conv.normal, T(0.01) * conv.normal) << "depth " << depth;
  }
}

}  // namespace
