// Method 600 for the three techniques: convergence, the analytic stiffness of a pressed flat grid,
// stiff and extreme cases, re-selection and face changes, release, force continuity while sliding,
// the one-pass variant, return half-spring feedback, layered tissue.
#include "core/contact_technique.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "technique_rig.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class TechniqueTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(TechniqueTest, Scalars);

namespace {

const hc::Technique kAll[] = {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace};

// Dense Gaussian elimination with partial pivoting (test reference only, n <= 100).
std::vector<double> solve(std::vector<double> a, std::vector<double> b) {
  const std::size_t n = b.size();
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t piv = c;
    for (std::size_t r = c + 1; r < n; ++r)
      if (std::fabs(a[r * n + c]) > std::fabs(a[piv * n + c])) piv = r;
    for (std::size_t k = 0; k < n; ++k) std::swap(a[c * n + k], a[piv * n + k]);
    std::swap(b[c], b[piv]);
    for (std::size_t r = c + 1; r < n; ++r) {
      const double m = a[r * n + c] / a[c * n + c];
      for (std::size_t k = c; k < n; ++k) a[r * n + k] -= m * a[c * n + k];
      b[r] -= m * b[c];
    }
  }
  std::vector<double> x(n);
  for (std::size_t i = n; i-- > 0;) {
    double s = b[i];
    for (std::size_t k = i + 1; k < n; ++k) s -= a[i * n + k] * x[k];
    x[i] = s / a[i * n + i];
  }
  return x;
}

}  // namespace

TYPED_TEST(TechniqueTest, EveryTechniqueConverges) {
  using T = TypeParam;
  for (const auto tech : kAll) {
    ht::GridSpec<T> g;
    ht::Rig<T> r(g, tech);
    const auto tip = r.at(T(3.3), T(2.6), T(0.003));
    hc::ContactOutput<T> out;
    for (int k = 0; k < 5 && !out.converged; ++k) out = r.tick(tip);
    ASSERT_TRUE(out.status.ok());
    EXPECT_TRUE(out.converged) << static_cast<int>(tech);
    ASSERT_TRUE(r.in_contact);
    for (int k = 0; k < r.st.held_count; ++k) {
      EXPECT_LE(hc::norm(r.p.pos[r.st.held[k]] - r.st.target[k]), r.prm.tolerance * T(1.01));
    }
    if (tech == hc::Technique::kPushFace) {
      // The tool point touches the face: it lies in the plane of the moved face, inside it.
      const int* fn = r.p.face_node[r.face];
      const auto h = hc::intersect_line_triangle(tip, r.axis, r.p.pos[fn[0]], r.p.pos[fn[1]], r.p.pos[fn[2]], T(-1),
                                                 T(1));
      ASSERT_TRUE(h.hit);
      EXPECT_LT(std::fabs(h.t), T(1e-5));
    } else {
      EXPECT_LE(hc::norm(r.p.pos[r.st.held[0]] - tip), r.prm.tolerance * T(1.01));  // sticky node at the tool point
    }
    EXPECT_GT(out.normal, T(0));  // the tissue pushes the tool out
    EXPECT_NEAR(out.unit_normal.z, T(1), T(1e-6));
  }
}

// Zero-rest-length springs make the grid linear (a pre-tensioned membrane), so the force at depth d
// is k_eff * d with k_eff known in closed form: k_home + (number of springs) * ks with the
// neighbours held, and the Schur complement of the stiffness matrix with the neighbours free.
TYPED_TEST(TechniqueTest, PressedFlatGridMatchesAnalyticStiffness) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  g.zero_rest = true;
  g.ks = T(50);
  g.home_ks = T(20);
  const int n = g.n;
  const int c = 3 * n + 3;
  for (const T d : {T(0.001), T(0.004), T(0.02)}) {
    {  // Neighbours held: the node alone.
      ht::Rig<T> r(g);
      for (int i = 0; i < r.p.node_count; ++i) r.p.fixed[i] = i != c;
      const auto out = r.tick(r.at(T(3), T(3), d));
      ASSERT_EQ(r.st.held[0], c);
      const T k_eff = g.home_ks + T(6) * g.ks;
      EXPECT_NEAR(out.normal, k_eff * d, k_eff * d * T(1e-4));
    }
    {  // Whole grid free inside the fixed ring.
      ht::Rig<T> r(g);
      hc::ContactOutput<T> out;
      for (int k = 0; k < 5 && !out.converged; ++k) out = r.tick(r.at(T(3), T(3), d));
      ASSERT_TRUE(out.converged);
      // Reference: z problem, (k_h + deg ks) z_i - ks sum_j z_j = 0 on free nodes, z_c = -d.
      std::vector<int> free_idx(static_cast<std::size_t>(r.p.node_count), -1);
      int m = 0;
      for (int i = 0; i < r.p.node_count; ++i)
        if (!r.p.fixed[i] && i != c) free_idx[static_cast<std::size_t>(i)] = m++;
      std::vector<double> a(static_cast<std::size_t>(m * m), 0.0), b(static_cast<std::size_t>(m), 0.0);
      for (int i = 0; i < r.p.node_count; ++i) {
        const int fi = free_idx[static_cast<std::size_t>(i)];
        if (fi < 0) continue;
        a[static_cast<std::size_t>(fi * m + fi)] += static_cast<double>(g.home_ks);
        for (int k = r.p.inc_begin[i]; k < r.p.inc_begin[i + 1]; ++k) {
          const int j = r.p.other_end(r.p.inc[k], i);
          a[static_cast<std::size_t>(fi * m + fi)] += static_cast<double>(g.ks);
          const int fj = free_idx[static_cast<std::size_t>(j)];
          if (fj >= 0) a[static_cast<std::size_t>(fi * m + fj)] -= static_cast<double>(g.ks);
          if (j == c) b[static_cast<std::size_t>(fi)] += static_cast<double>(g.ks) * -static_cast<double>(d);
        }
      }
      const auto z = solve(a, b);
      double fz = static_cast<double>(g.home_ks) * static_cast<double>(d);
      for (int k = r.p.inc_begin[c]; k < r.p.inc_begin[c + 1]; ++k) {
        const int j = r.p.other_end(r.p.inc[k], c);
        const int fj = free_idx[static_cast<std::size_t>(j)];
        fz += static_cast<double>(g.ks) * ((fj >= 0 ? z[static_cast<std::size_t>(fj)] : 0.0) + static_cast<double>(d));
      }
      EXPECT_NEAR(static_cast<double>(out.normal), fz, fz * 2e-3) << "d = " << d;
      EXPECT_LT(fz, static_cast<double>((g.home_ks + T(6) * g.ks) * d));  // softer than with neighbours held
    }
  }
  // Springs at rest (no pre-tension), neighbours held: the non-linear closed form
  // F = k_h d + sum_j ks (L_j - r_j) d / L_j,  L_j = sqrt(r_j^2 + d^2).
  g.zero_rest = false;
  for (const T d : {T(0.002), T(0.01), T(0.05)}) {
    ht::Rig<T> r(g);
    for (int i = 0; i < r.p.node_count; ++i) r.p.fixed[i] = i != c;
    const auto out = r.tick(r.at(T(3), T(3), d));
    T expect = g.home_ks * d;
    for (int k = r.p.inc_begin[c]; k < r.p.inc_begin[c + 1]; ++k) {
      const T rj = r.p.params[r.p.inc[k]].rest;
      const T lj = std::sqrt(rj * rj + d * d);
      expect += g.ks * (lj - rj) * d / lj;
    }
    EXPECT_NEAR(out.normal, expect, expect * T(1e-3)) << "d = " << d;
  }
}

// Stiff springs, light nodes, deep presses: no technique oscillates or diverges, in float too. The
// distance of the constrained nodes to their targets never grows from one iteration to the next.
// The literal equation (3) step (limit_step = false) on the same case does not converge.
TYPED_TEST(TechniqueTest, StiffLightDeepIsMonotoneAndLiteralStepIsNot) {
  using T = TypeParam;
  for (const auto tech : kAll) {
    for (const auto prop : {hc::Propagation::kOnePassPerIteration, hc::Propagation::kInnerFirst})
    for (const T ks : {T(1e4), T(1e7)}) {
      ht::GridSpec<T> g;
      g.ks = ks;
      g.home_ks = ks * T(0.1);
      g.mass = T(1e-8);
      ht::Rig<T> r(g, tech);
      r.prm.max_iterations = 1;                        // observe every iteration
      r.prm.propagation = prop;
      const auto tip = r.at(T(3.3), T(2.6), T(0.04));  // 4 spacings deep
      T prev = std::numeric_limits<T>::infinity();
      int grew = 0, reversals = 0;
      T last_fn = T(0), last_inc = T(0);
      T felt[300];
      hc::ContactOutput<T> out;
      for (int k = 0; k < 300; ++k) {
        out = r.tick(tip);
        felt[k] = out.normal;
        ASSERT_TRUE(std::isfinite(out.normal));
        ASSERT_TRUE(hc::is_finite(out.force));
        // Sticky node and shrink face: the distance to the tool point never grows.
        if (tech != hc::Technique::kPushFace && out.max_target_distance > prev * T(1.000001) + T(1e-9)) ++grew;
        prev = out.max_target_distance;
        // No technique lets the felt force oscillate: count reversals of its increments.
        const T inc = out.normal - last_fn;
        if (k > 0 && std::fabs(inc) > T(1e-4) * std::fabs(out.normal)) {
          if (last_inc != T(0) && (inc > T(0)) != (last_inc > T(0))) ++reversals;
          last_inc = inc;
        }
        last_fn = out.normal;
      }
      EXPECT_EQ(grew, 0) << "technique " << static_cast<int>(tech) << " ks " << ks << " propagation "
                         << static_cast<int>(prop);
      if (prop == hc::Propagation::kOnePassPerIteration) {
        EXPECT_LE(reversals, 1) << "technique " << static_cast<int>(tech) << " ks " << ks;
      } else {
        // kInnerFirst alternates shallow and deep passes, so the increments wiggle (an inner-only pass and the
        // next deeper one pull slightly apart, ~1 % of the force in the first ticks), but the felt force never
        // swings across its equilibrium: no oscillation about it.
        int crossings = 0;
        const T settled_fn = felt[299];
        for (int k = 1; k < 300; ++k) {
          const T a = felt[k - 1] - settled_fn, b = felt[k] - settled_fn;
          const T tol = T(1e-4) * std::fabs(settled_fn);
          if ((a > tol && b < -tol) || (a < -tol && b > tol)) ++crossings;
        }
        EXPECT_LE(crossings, 1) << "technique " << static_cast<int>(tech) << " ks " << ks;
      }
      EXPECT_TRUE(out.converged);
      if (tech == hc::Technique::kPushFace) {  // the tool point is on the pushed face
        const int* fn = r.p.face_node[r.face];
        const auto h = hc::intersect_line_triangle(tip, r.axis, r.p.pos[fn[0]], r.p.pos[fn[1]], r.p.pos[fn[2]],
                                                   T(-1), T(1));
        ASSERT_TRUE(h.hit);
        EXPECT_LT(std::fabs(h.t), T(1e-5));
      } else {
        EXPECT_LT(out.max_target_distance, T(1e-5));
      }
      for (int i = 0; i < r.p.node_count; ++i) ASSERT_TRUE(hc::is_finite(r.p.pos[i]));
    }
  }
  // Literal step: dt^2 K / 2m = 1e-8 * 1.6e8 / 2e-8 >> 2.
  ht::GridSpec<T> g;
  g.ks = T(1e4);
  g.mass = T(1e-8);
  ht::Rig<T> r(g);
  r.prm.max_iterations = 1;
  r.prm.limit_step = false;
  r.prm.dt = T(1e-4);
  const auto tip = r.at(T(3.3), T(2.6), T(0.004));
  T first = T(0), last = T(0);
  for (int k = 0; k < 20; ++k) {
    const auto out = r.tick(tip);
    if (k == 0) first = out.max_target_distance;
    last = out.max_target_distance;
    if (!std::isfinite(last)) break;
  }
  EXPECT_TRUE(!std::isfinite(last) || last > T(10) * first);
}

TYPED_TEST(TechniqueTest, StickyNodeReselectedWithinFaceAndFreedOnFaceChange) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  // Face (3,3)-(4,3)-(4,4): start near node (4,3), move within the face towards (4,4).
  auto out = r.tick(r.at(T(3.9), T(3.1), T(0.002)));
  ASSERT_TRUE(r.in_contact);
  const int f0 = r.face;
  EXPECT_EQ(r.st.held[0], r.node(4, 3));
  out = r.tick(r.at(T(3.95), T(3.8), T(0.002)));
  EXPECT_EQ(r.face, f0);
  EXPECT_EQ(r.st.held[0], r.node(4, 4));  // [0104]: a different node of the same face
  EXPECT_TRUE(out.constrained_changed);
  EXPECT_FALSE(r.st.holds(r.node(4, 3)));
  // The old sticky node was freed: it relaxed back towards home while (4,4) is held.
  EXPECT_GT(r.p.pos[r.node(4, 3)].z, -T(0.002) * T(0.9));
  // Cross into the neighbouring face on the other side: the face changes ([0107]).
  out = r.tick(r.at(T(3.2), T(3.9), T(0.002)));
  EXPECT_NE(r.face, f0);
  EXPECT_EQ(r.st.held[0], r.node(3, 4));
  EXPECT_FALSE(r.st.holds(r.node(4, 4)));
}

TYPED_TEST(TechniqueTest, LeavingContactFreesTheNodesForMethod300) {
  using T = TypeParam;
  for (const auto tech : kAll) {
    ht::GridSpec<T> g;
    ht::Rig<T> r(g, tech);
    for (int k = 0; k < 3; ++k) r.tick(r.at(T(3.3), T(2.6), T(0.003)));
    ASSERT_TRUE(r.in_contact);
    const auto out = r.tick(r.at(T(3.3), T(2.6), T(-0.001)));  // above the surface
    EXPECT_FALSE(r.in_contact);
    EXPECT_EQ(out.iterations, 0);
    EXPECT_EQ(r.st.held_count, 0);
    int displaced[ht::TestPatch<T>::kMaxNodes];
    const int nd = hc::displaced_nodes(r.p, T(1e-6), displaced, ht::TestPatch<T>::kMaxNodes);
    EXPECT_GE(nd, 3);  // the originally displaced nodes handed to method 300
    // Nothing is held any more: relaxing brings every node home.
    bool none[ht::TestPatch<T>::kMaxNodes] = {};
    hc::compute_levels(r.p, none, r.st.level);
    for (int i = 0; i < r.p.node_count; ++i) r.st.level[i] = 0;
    hc::RelaxParams<T> rp;
    rp.max_passes = 3000;
    rp.stop_displacement = T(1e-10);
    hc::relax(r.p, none, r.st.level, 0, rp);
    EXPECT_EQ(hc::displaced_nodes(r.p, T(1e-5), displaced, ht::TestPatch<T>::kMaxNodes), 0);
  }
}

// Slide at constant depth across several face boundaries with converged solves. Push face (with
// the barycentric force weighting) keeps the force continuous: the step-to-step change where the
// face changes is no larger than the change between steps inside a face. The sticky node jumps
// when it changes node.
struct SlideStats {
  double worst_fraction = 0;     // largest step-to-step |dF| / mean |F|
  double worst_at_change = 0;    // largest |dF| on a step where the contact face changed (N)
  double worst_inside = 0;       // largest |dF| on a step inside one face (N)
  int face_changes = 0;
};

template <typename T>
SlideStats slide(hc::Technique tech, int steps) {
  ht::GridSpec<T> g;
  g.n = 9;
  ht::Rig<T> r(g, tech);
  // Converged far below the force changes measured (1e-3 N), at a cost that suits sanitizer builds.
  if constexpr (std::is_same_v<T, double>) {
    r.prm.tolerance = T(1e-7);
    r.prm.relax.stop_displacement = T(1e-9);
  }
  SlideStats st;
  double sum = 0, worst = 0;
  T prev = T(-1);
  int last_face = -1;
  for (int k = 0; k <= steps; ++k) {
    const T s = static_cast<T>(k) / static_cast<T>(steps);
    const auto tip = r.at(T(2.7) + T(3.0) * s, T(3.35) + T(1.1) * s, T(0.002));
    hc::ContactOutput<T> out;
    for (int it = 0; it < 5 && !out.converged; ++it) out = r.tick(tip);
    EXPECT_TRUE(out.converged);
    const T f = hc::norm(out.spring_force);
    const bool changed = last_face >= 0 && r.face != last_face;
    if (changed) ++st.face_changes;
    last_face = r.face;
    if (prev >= T(0)) {
      const double jump = std::fabs(static_cast<double>(f - prev));
      worst = std::fmax(worst, jump);
      if (changed) st.worst_at_change = std::fmax(st.worst_at_change, jump);
      else st.worst_inside = std::fmax(st.worst_inside, jump);
    }
    prev = f;
    sum += static_cast<double>(f);
  }
  st.worst_fraction = worst / (sum / (steps + 1));
  return st;
}

TYPED_TEST(TechniqueTest, SlidingAcrossFacesKeepsPushFaceForceContinuous) {
  using T = TypeParam;
  const SlideStats push = slide<T>(hc::Technique::kPushFace, 240);
  const SlideStats sticky = slide<T>(hc::Technique::kStickyNode, 60);
  std::printf("[ sliding  ] largest |dF| / mean |F| (steps of 1/80 spacing): push face %.4f (%d face changes, at a "
              "change %.2e N, inside a face %.2e N); sticky node (steps of 1/20 spacing) %.4f\n",
              push.worst_fraction, push.face_changes, push.worst_at_change, push.worst_inside, sticky.worst_fraction);
  EXPECT_GE(push.face_changes, 4);
  EXPECT_LT(push.worst_fraction, 0.03);
  EXPECT_LT(push.worst_at_change, 1.5 * push.worst_inside);  // no jump at the boundaries
  EXPECT_GT(sticky.worst_fraction, 10.0 * push.worst_fraction);  // the continuity is the technique's
}

// [0130] first bullet: one propagation pass per iteration, one more level each; over ticks it
// reaches the same state as the full loop.
TYPED_TEST(TechniqueTest, OnePassPerIterationReachesTheFullLoopForce) {
  using T = TypeParam;
  for (const auto tech : kAll) {
    ht::GridSpec<T> g;
    ht::Rig<T> full(g, tech), one(g, tech);
    one.prm.propagation = hc::Propagation::kOnePassPerIteration;
    one.prm.max_iterations = 4;
    const auto tip = full.at(T(3.3), T(2.6), T(0.003));
    hc::ContactOutput<T> a, b;
    for (int k = 0; k < 5 && !a.converged; ++k) a = full.tick(tip);
    b = one.tick(tip);
    EXPECT_EQ(b.passes, 4);
    EXPECT_FALSE(b.converged);
    for (int k = 0; k < 400 && !b.converged; ++k) b = one.tick(tip);
    EXPECT_TRUE(b.converged);
    EXPECT_NEAR(b.normal, a.normal, std::fabs(a.normal) * T(2e-3));
  }
}

// kInnerFirst: the board's configuration (one iteration, a node budget of 2 per tick, snapped held nodes, lean
// steps) reaches the full loop's converged force for every technique, in float and double.
TYPED_TEST(TechniqueTest, InnerFirstUnderANodeBudgetReachesTheFullLoopForce) {
  using T = TypeParam;
  for (const auto tech : kAll) {
    ht::GridSpec<T> g;
    ht::Rig<T> full(g, tech), inner(g, tech);
    inner.prm.propagation = hc::Propagation::kInnerFirst;
    inner.prm.max_iterations = 1;
    inner.prm.node_budget = 2;
    inner.prm.snap_held = true;
    inner.prm.relax.lean = true;
    const auto tip = full.at(T(3.3), T(2.6), T(0.003));
    hc::ContactOutput<T> a, b;
    for (int k = 0; k < 5 && !a.converged; ++k) a = full.tick(tip);
    ASSERT_TRUE(a.converged);
    for (int k = 0; k < 4000 && !b.converged; ++k) b = inner.tick(tip);
    EXPECT_TRUE(b.converged) << "technique " << static_cast<int>(tech);
    EXPECT_NEAR(b.normal, a.normal, std::fabs(a.normal) * T(2e-3)) << "technique " << static_cast<int>(tech);
  }
}

// kInnerFirst's pass depths: 1, 2, 1, 3, 1, 2, 1, 4, ... capped at the deepest level, and the sequence starts
// again when the held set changes.
TYPED_TEST(TechniqueTest, InnerFirstPassDepthsFollowTheRulerOrder) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  r.prm.propagation = hc::Propagation::kInnerFirst;
  r.prm.max_iterations = 1;  // one whole pass per tick (no budget)
  auto expect_ruler = [&](const hc::Vec3<T>& tip) {
    for (unsigned k = 1; k <= 16; ++k) {
      const auto out = r.tick(tip);
      ASSERT_EQ(out.passes, 1);
      ASSERT_GE(r.st.max_level, 3);  // the grid is deep enough for the cap to show
      const int ruler = 1 + hc::detail::trailing_zeros(k);
      EXPECT_EQ(r.st.frontier, ruler < r.st.max_level ? ruler : r.st.max_level) << "pass " << k;
    }
  };
  expect_ruler(r.at(T(3.3), T(2.6), T(0.003)));
  const int held = r.st.held[0];
  // Another sticky node: the sequence restarts at pass 1.
  const auto tip2 = r.at(T(1.2), T(1.3), T(0.003));
  expect_ruler(tip2);
  EXPECT_NE(r.st.held[0], held);
  EXPECT_EQ(hc::detail::trailing_zeros(1u), 0);
  EXPECT_EQ(hc::detail::trailing_zeros(8u), 3);
  EXPECT_EQ(hc::detail::trailing_zeros(0x80000000u), 31);
}

// An out-of-range propagation value (a corrupted configuration) is refused, not run.
TEST(TechniqueParamsTest, UnknownPropagationIsRefused) {
  hc::TechniqueParams<float> prm;
  prm.propagation = static_cast<hc::Propagation>(7);
  EXPECT_FALSE(hc::validate(prm).ok());
  prm.propagation = hc::Propagation::kInnerFirst;
  EXPECT_TRUE(hc::validate(prm).ok());
}

// Claims 40-44: feedback from the return half-springs does not depend on the forward half-springs;
// with equal halves it equals the net spring force.
TYPED_TEST(TechniqueTest, ReturnHalfSpringFeedbackIsIndependentOfForwardSprings) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  const auto tip = r.at(T(3.1), T(2.9), T(0.003));
  auto net = r.tick(tip);
  r.prm.feedback = hc::FeedbackSource::kReturnHalfSprings;
  const auto ret_equal = r.tick(tip);
  EXPECT_NEAR(ret_equal.normal, net.normal, std::fabs(net.normal) * T(1e-3));
  // Softer return halves: feedback scales, deformation (forward halves) unchanged.
  for (int s = 0; s < r.p.spring_count; ++s) r.p.ret[s].ks = r.p.params[s].ks * T(0.5);
  const auto z_before = r.p.pos[r.node(4, 4)].z;
  const auto ret_half = r.tick(tip);
  EXPECT_NEAR(r.p.pos[r.node(4, 4)].z, z_before, T(1e-6));
  EXPECT_LT(ret_half.normal, net.normal);
  // Changing the forward springs changes the deformation but not the return feedback at a given
  // geometry (claim 41).
  const int c = r.st.held[0];
  const auto f_ret = hc::node_force(r.p, c, T(0), true, true);
  for (int s = 0; s < r.p.spring_count; ++s) r.p.params[s].ks *= T(3);
  const auto f_ret2 = hc::node_force(r.p, c, T(0), true, true);
  const auto f_net2 = hc::node_force(r.p, c, T(0), false, true);
  EXPECT_EQ(f_ret.z, f_ret2.z);
  EXPECT_GT(f_net2.z, f_ret2.z);
}

// Layered tissue ([0130], mesh-connecting springs): a stiff inner sheet below a soft outer one is
// felt through it: deeper presses get much stiffer than the soft layer alone.
TYPED_TEST(TechniqueTest, StiffInnerLayerIsFeltThroughSoftOuterTissue) {
  using T = TypeParam;
  auto press = [](bool layered, T depth) {
    ht::GridSpec<T> outer;
    outer.ks = T(200);  // in-plane; tension-free, so soft across the surface
    outer.home_ks = T(2);
    ht::Rig<T> r(outer, hc::Technique::kPushFace);
    if (layered) {
      r.p.finalized = false;
      ht::GridSpec<T> inner = outer;
      inner.z = -T(0.005);
      inner.ks = T(2000);
      inner.home_ks = T(500);
      const int base = ht::add_grid(r.p, inner);
      const int faces_outer = (outer.n - 1) * (outer.n - 1) * 2;
      r.p.face_count = faces_outer;  // only the outer surface is touchable here
      for (int i = 0; i < outer.n * outer.n; ++i) {
        // Mesh-connecting springs: rest length = layer gap, soft, so the layers slide a little.
        (void)r.p.add_spring(i, base + i, {T(30), T(0), T(0.005)});
      }
      r.p.finalize();
    }
    hc::ContactOutput<T> out;
    for (int k = 0; k < 6 && !out.converged; ++k) out = r.tick(r.at(T(3.4), T(3.1), depth));
    EXPECT_TRUE(out.converged);
    return out.normal;
  };
  const T soft1 = press(false, T(0.001)), soft4 = press(false, T(0.003));
  const T lay1 = press(true, T(0.001)), lay4 = press(true, T(0.003));
  EXPECT_GT(lay1, soft1);
  EXPECT_GT(lay4, soft4 * T(3));
  // The stiffness (slope) grows with depth much more with the inner layer.
  EXPECT_GT((lay4 - lay1), T(3) * (soft4 - soft1));
}

TYPED_TEST(TechniqueTest, BadInputGivesStatusNotCrash) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  hc::ContactInput<T> in;
  in.face = 9999;
  auto out = hc::method600(r.p, r.st, in, r.prm);
  EXPECT_EQ(out.status.code, hc::StatusCode::kBadIndex);
  in.face = 0;
  in.tool_point.x = std::numeric_limits<T>::quiet_NaN();
  out = hc::method600(r.p, r.st, in, r.prm);
  EXPECT_EQ(out.status.field, hc::Field::kToolPoint);
  r.prm.omega = T(3);
  in.tool_point = {};
  out = hc::method600(r.p, r.st, in, r.prm);
  EXPECT_EQ(out.status.field, hc::Field::kTechniqueParams);
}

// Push face on a border face whose two ring nodes the board does not move, the tool near their edge: the
// free node carries only its own share, so the force stays of the order of a press inside the patch. (With
// the ring nodes' share put on the free node, its move is the depth over its small weight, without bound.)
TYPED_TEST(TechniqueTest, PushFaceNearTheRingEdgeStaysBounded) {
  using T = TypeParam;
  auto press = [](T i, T j) {
    ht::GridSpec<T> g;
    ht::Rig<T> r(g, hc::Technique::kPushFace);
    hc::ContactOutput<T> out;
    for (int k = 0; k < 60; ++k) out = r.tick(r.at(i, j, T(0.002)));
    EXPECT_TRUE(r.in_contact);
    EXPECT_TRUE(std::isfinite(out.normal));
    return out.normal;
  };
  const T inside = press(T(3.4), T(3.1));
  const T near_ring = press(T(1.5), T(0.05));
  EXPECT_GT(inside, T(0));
  EXPECT_GT(near_ring, T(0));
  EXPECT_LT(near_ring, T(2) * inside);
}
