// Method 600's body under the lean policy (core::method600_lean) against the same body under the general policy
// (method600_validated) on the lean configuration: the same positions, contact state and force (friction
// included, under either force rendering) bit for bit, tick after tick, over moving presses, sticky-node re-selections, face changes, contact
// lost and regained, a stiff patch and a crushed one (where the lean node step hands over to the general one);
// and the lean instantiation refuses what the general one refuses without touching the patch.
#include "core/contact_technique.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/face_tracking.hpp"
#include "technique_rig.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class Method600LeanTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Method600LeanTest, Scalars);

namespace {

// The boards' configuration (fw::PatchContactEngine::board_params).
template <typename T>
hc::TechniqueParams<T> board_like() {
  return hc::lean_sticky_params<T>(2);
}

// Two copies of one patch: `general` runs method600_validated, `lean` runs method600_lean, both on the face and
// weights block 540 finds on the general copy (the home positions, which face tracking reads, are the same).
template <typename T>
struct Pair {
  ht::TestPatch<T> general, lean;
  hc::ContactState<T, ht::TestPatch<T>::kMaxNodes> sg, sl;
  hc::TechniqueParams<T> prm = board_like<T>();
  hc::Vec3<T> axis{T(0), T(0), T(1)};
  int face = -1;
  int ticks_in_contact = 0;
  int ticks_with_friction = 0;
  hc::Vec3<T> prev_tip{};
  bool has_prev = false;

  explicit Pair(const ht::GridSpec<T>& g) {
    ht::add_grid(general, g);
    general.finalize();
    lean = general;
  }

  // One tick on both; false when the tool is out of contact (both released).
  bool tick(const hc::Vec3<T>& tip) {
    // The tool velocity block 650's friction reads: the tip's difference over the tick.
    const hc::Vec3<T> v = has_prev ? (tip - prev_tip) / prm.dt : hc::Vec3<T>{};
    prev_tip = tip;
    has_prev = true;
    const hc::ContactTrack<T> tr = hc::track_contact(general, face, tip, axis, false, T(1));
    if (!tr.in_contact) {
      sg.release();
      sl.release();
      face = -1;
      return false;
    }
    face = tr.face;
    hc::ContactInput<T> in{};
    in.face = face;
    for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
    in.tool_point = tip;
    in.tool_velocity = v;
    const hc::ContactOutput<T> a = hc::method600_validated(general, sg, in, prm);
    hc::LeanStickyForce<T> b;
    const bool ok = hc::method600_lean(lean, sl, in, prm, b);
    if (hc::norm(a.friction) > T(0)) ++ticks_with_friction;
    EXPECT_TRUE(a.status.ok());
    EXPECT_TRUE(ok);
    EXPECT_EQ(a.iterations, 1);
    // Bit for bit (== on floats; the same operations in the same order. Both paths must be rounded alike: no
    // multiply-add contraction, which GCC does not do on baseline x86-64, the CI's host, and the firmware turns
    // off with -ffp-contract=off; a host with FMA in its baseline, such as aarch64, needs that flag here too.)
    EXPECT_EQ(b.force.x, a.force.x);
    EXPECT_EQ(b.force.y, a.force.y);
    EXPECT_EQ(b.force.z, a.force.z);
    EXPECT_EQ(b.normal, a.normal);
    ++ticks_in_contact;
    return true;
  }

  void expect_same_state() const {
    for (int i = 0; i < general.node_count; ++i) {
      ASSERT_EQ(lean.pos[i].x, general.pos[i].x) << "node " << i;
      ASSERT_EQ(lean.pos[i].y, general.pos[i].y) << "node " << i;
      ASSERT_EQ(lean.pos[i].z, general.pos[i].z) << "node " << i;
    }
    EXPECT_EQ(sl.held_count, sg.held_count);
    EXPECT_EQ(sl.held[0], sg.held[0]);
    EXPECT_EQ(sl.face, sg.face);
    EXPECT_EQ(sl.pass_seq, sg.pass_seq);
    EXPECT_EQ(sl.frontier, sg.frontier);
    EXPECT_EQ(sl.cursor, sg.cursor);
    EXPECT_EQ(sl.pass_open, sg.pass_open);
    EXPECT_EQ(sl.deep_settled, sg.deep_settled);
    EXPECT_EQ(sl.order_count, sg.order_count);
    EXPECT_EQ(sl.normal_face, sg.normal_face);
  }
};

}  // namespace

TEST(Method600LeanParams, AppliesToTheBoardConfigurationOnly) {
  const auto base = board_like<float>();
  EXPECT_TRUE(hc::validate(base).ok());
  EXPECT_TRUE(hc::lean_sticky_applies(base));
  auto p = base;
  p.technique = hc::Technique::kShrinkFace;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.technique = hc::Technique::kPushFace;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.propagation = hc::Propagation::kOnePassPerIteration;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.max_iterations = 2;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.node_budget = 0;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.snap_held = false;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.relax.lean = false;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.relax.mass_step = true;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.damping_in_feedback = true;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
  p = base;
  p.feedback = hc::FeedbackSource::kReturnHalfSprings;
  EXPECT_FALSE(hc::lean_sticky_applies(p));
}

namespace {

// A press that slides over several faces (block 610 re-selects the sticky node on the way), lifts off, comes back
// elsewhere and holds still until the deepest passes settle.
template <typename T>
void sliding_press(hc::ForceRendering how) {
  ht::GridSpec<T> g;
  g.n = 9;
  g.friction = T(0.4);  // block 650's friction from the sliding velocity, on both sides
  Pair<T> r(g);
  r.prm.rendering = how;
  const T s = g.spacing;
  int faces_seen = 0, last_face = -1, reselections = 0, last_held = -1;
  for (int k = 0; k < 6000; ++k) {
    const T u = static_cast<T>(k) / T(1500);
    hc::Vec3<T> tip{s * (T(2.2) + T(4) * u), s * (T(2.7) + T(3) * u * u), -T(0.002) - T(0.002) * std::sin(T(9) * u)};
    if (k >= 600 && k < 640) tip.z = T(0.01);  // lifted: contact lost, both released
    if (k >= 1200) tip = {s * T(4.4), s * T(3.6), -T(0.003)};  // held still
    if (r.tick(tip)) {
      if (r.face != last_face) ++faces_seen;
      if (r.sg.held[0] != last_held) ++reselections;
      last_face = r.face;
      last_held = r.sg.held[0];
    }
    r.expect_same_state();
    if (::testing::Test::HasFailure()) return;
  }
  EXPECT_GT(faces_seen, 4);
  EXPECT_GT(reselections, 2);
  EXPECT_GT(r.ticks_in_contact, 5900);
  EXPECT_GT(r.ticks_with_friction, 500);
  EXPECT_TRUE(r.sg.deep_settled);  // the still press reached the settled state on both
}

}  // namespace

TYPED_TEST(Method600LeanTest, SameAsMethod600OverASlidingPress) {
  using T = TypeParam;
  for (const hc::ForceRendering how : {hc::ForceRendering::kNormal, hc::ForceRendering::kVector}) {
    SCOPED_TRACE(how == hc::ForceRendering::kNormal ? "normal rendering" : "vector rendering");
    sliding_press<T>(how);
    if (::testing::Test::HasFailure()) return;
  }
}

// Stiff springs on light nodes, slow and deep, then a fast sweep: the sticky node runs ahead of its neighbours
// (two node updates per tick) and crushes the springs in front of it below half their rest length, where the
// lean node step refuses and the general one runs (on both sides alike).
TYPED_TEST(Method600LeanTest, SameAsMethod600OnStiffAndCrushedPatches) {
  using T = TypeParam;
  for (const bool fast : {false, true}) {
    ht::GridSpec<T> g;
    g.ks = T(1e6);
    g.home_ks = T(1e3);
    g.mass = T(1e-6);
    Pair<T> r(g);
    const int n = fast ? 40 : 400;
    int refused = 0;
    for (int k = 0; k < n + 100; ++k) {
      const T u = static_cast<T>(k < n ? k : n) / static_cast<T>(n);
      const hc::Vec3<T> tip = fast ? hc::Vec3<T>{g.spacing * (T(1.5) + T(4) * u), g.spacing * T(2.8), -T(0.004)}
                                   : hc::Vec3<T>{g.spacing * (T(3.1) + u), g.spacing * T(2.8), -T(0.02) * u};
      ASSERT_TRUE(r.tick(tip)) << "tick " << k;
      r.expect_same_state();
      if (::testing::Test::HasFailure()) return;
      // (Nodes the lean step refuses in the state the tick left: the next walk over them runs the general step.)
      for (int i = 0; i < r.lean.node_count; ++i) {
        hc::Vec3<T> d;
        if (!r.lean.fixed[i] && !r.sl.holds(i) && !hc::lean_node_step(r.lean, i, T(1), d)) ++refused;
      }
    }
    for (int i = 0; i < r.lean.node_count; ++i) ASSERT_TRUE(hc::is_finite(r.lean.pos[i]));
    if (fast) {
      EXPECT_GT(refused, 0);  // states where the general node step runs were reached, on both sides alike
    }
  }
}

// What the general instantiation refuses, the lean one refuses too, and the patch and the state stay as they were.
TYPED_TEST(Method600LeanTest, RefusesBadInputWithoutTouchingThePatch) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  Pair<T> r(g);
  ASSERT_TRUE(r.tick({g.spacing * T(3.3), g.spacing * T(2.6), -T(0.003)}));
  const auto before = r.lean;
  const auto st_before = r.sl;
  hc::LeanStickyForce<T> out;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  auto input = [](int face, const hc::Vec3<T>& tool_point) {
    hc::ContactInput<T> in{};
    in.face = face;
    in.bary[0] = in.bary[1] = T(0.3);
    in.bary[2] = T(0.4);
    in.tool_point = tool_point;
    return in;
  };
  const hc::ContactInput<T> bad[] = {input(-1, {}), input(r.lean.face_count, {}), input(r.face, {nan, T(0), T(0)}),
                                     input(r.face, {T(0), inf, T(0)})};
  for (const hc::ContactInput<T>& in : bad) {
    EXPECT_FALSE(hc::method600_lean(r.lean, r.sl, in, r.prm, out));
    auto general = r.general;
    auto sg = r.sg;
    EXPECT_FALSE(hc::method600_validated(general, sg, in, r.prm).status.ok());
  }
  for (int i = 0; i < r.lean.node_count; ++i) {
    EXPECT_EQ(r.lean.pos[i].x, before.pos[i].x);
    EXPECT_EQ(r.lean.pos[i].y, before.pos[i].y);
    EXPECT_EQ(r.lean.pos[i].z, before.pos[i].z);
  }
  EXPECT_EQ(r.sl.held[0], st_before.held[0]);
  EXPECT_EQ(r.sl.pass_seq, st_before.pass_seq);
  EXPECT_EQ(r.sl.cursor, st_before.cursor);
  r.lean.finalized = false;
  EXPECT_FALSE(hc::method600_lean(r.lean, r.sl, input(r.face, {}), r.prm, out));
}
