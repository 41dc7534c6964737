// The double-buffered patch store and the board's one tick (core::BoardTick): bad patches refused with the
// element named, a new patch taking over at a tick boundary without a force step, the contact events (leaving
// the patch keeps rendering on the last face and is reported once; lifting off ends the contact), the cut's
// rising edge, the FeatureSet gating, the lean-or-general choice, and the bounded per-tick loop on stiff, light,
// deeply pressed float32 patches.
#include "core/patch_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core/board_tick.hpp"
#include "patch_fixtures.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

namespace {

using P = hc::Patch<float, 64, 224, 128>;
using Store = hc::PatchStore<P>;

// Fills the store's back buffer with a grid; `shift_ids` renumbers host ids (a different mesh region).
hc::Status load_grid(Store& s, std::uint32_t gen, const ht::GridSpec<float>& g) {
  const hc::Status b = s.begin(gen);
  if (!b.ok()) return b;
  ht::add_grid(s.back(), g);
  return s.publish();
}

ht::GridSpec<float> grid() {
  ht::GridSpec<float> g;
  g.n = 6;
  g.spacing = 0.005f;
  g.ks = 200.0f;
  g.home_ks = 20.0f;
  g.mass = 0.002f;
  return g;
}

template <hc::FeatureSet F = hc::kAllFeatures>
using Tick = hc::BoardTick<P, F>;

// One board tick as the engine runs it: a pending patch first, then the tool point pressing at (x, y) `depth`
// below the sheet (axis +z). `swapped` (optional): a new patch took over at this tick.
template <hc::FeatureSet F>
hc::TickResult<float> press(Tick<F>& t, Store& s, float x, float y, float depth, bool* swapped = nullptr) {
  const hc::SwapResult sw = t.take_pending(s);
  if (swapped != nullptr) *swapped = sw.swapped;
  t.input().tool_point = {x, y, -depth};
  return t.tick(s.active(), {0.0f, 0.0f, 1.0f});
}

bool has(const hc::TickResult<float>& r, hc::TickEvent e) { return (r.events & e) != 0; }

hc::TechniqueParams<float> converging() {
  hc::TechniqueParams<float> prm;
  prm.max_iterations = 40;
  prm.tolerance = 1e-6f;
  prm.relax.stop_displacement = 1e-8f;
  prm.relax.max_passes = 100;
  return prm;
}

}  // namespace

TEST(PatchStore, DefaultStoreIsZeroBytesSoItLivesInBss) {
  // A static store must be zero-initialised storage; compare a value-initialised one with zeros.
  auto s = std::make_unique<Store>();
  const auto* bytes = reinterpret_cast<const unsigned char*>(s.get());
  std::size_t nonzero = 0;
  for (std::size_t i = 0; i < sizeof(Store); ++i) nonzero += bytes[i] != 0 ? 1u : 0u;
  EXPECT_EQ(nonzero, 0u);
  EXPECT_FALSE(s->has_active());
}

TEST(PatchStore, BadPatchesAreRefusedWithTheElementNamed) {
  auto s = std::make_unique<Store>();
  // A node with negative mass: add_node refuses, publish() reports that first error.
  ASSERT_TRUE(s->begin(1).ok());
  hc::NodeInit<float> n;
  n.mass = -1.0f;
  const hc::Status e = s->note(s->back().add_node(n));
  EXPECT_EQ(e.code, hc::StatusCode::kBadValue);
  EXPECT_EQ(e.field, hc::Field::kNodeMass);
  EXPECT_EQ(e.index, 0);
  const hc::Status p = s->publish();
  EXPECT_EQ(p.code, hc::StatusCode::kBadValue);
  EXPECT_EQ(p.field, hc::Field::kNodeMass);
  EXPECT_FALSE(s->pending());
  // Duplicate host ids.
  ASSERT_TRUE(s->begin(2).ok());
  ht::add_grid(s->back(), grid());
  s->back().node_id[7] = s->back().node_id[3];
  hc::Status d = s->publish();
  EXPECT_EQ(d.code, hc::StatusCode::kBadIndex);
  EXPECT_EQ(d.field, hc::Field::kNodeId);
  EXPECT_EQ(d.index, 7);
  // A zero-area face (three collinear home positions).
  ASSERT_TRUE(s->begin(3).ok());
  ht::add_grid(s->back(), grid());
  (void)s->note(s->back().add_face(0, 1, 2));
  d = s->publish();
  EXPECT_EQ(d.code, hc::StatusCode::kDegenerate);
  EXPECT_EQ(d.field, hc::Field::kFaceNodes);
  EXPECT_EQ(d.index, s->back().face_count - 1);
  // A power law without a usable exponent.
  ASSERT_TRUE(s->begin(4).ok());
  ht::add_grid(s->back(), grid());
  s->back().law = hc::ForceLaw::kPower;
  s->back().power = 0.5f;
  EXPECT_EQ(s->publish().field, hc::Field::kForceLaw);
  EXPECT_EQ(s->back().set_law(hc::ForceLaw::kPower, std::nanf("")).code, hc::StatusCode::kBadValue);
  // Too few nodes, and every node fixed.
  ASSERT_TRUE(s->begin(5).ok());
  EXPECT_EQ(s->publish().field, hc::Field::kPatch);
  ASSERT_TRUE(s->begin(6).ok());
  ht::GridSpec<float> g = grid();
  g.n = 2;
  ht::add_grid(s->back(), g);
  EXPECT_EQ(s->publish().field, hc::Field::kPatch);
  EXPECT_FALSE(s->has_active());
  // publish without begin.
  EXPECT_EQ(s->publish().code, hc::StatusCode::kBadValue);
  EXPECT_STREQ(hc::to_string(hc::Field::kNodeId), "node.id (expected unique host ids)");
}

TEST(PatchStore, BeginIsRefusedWhileAPublishedPatchWaitsForTheTick) {
  auto s = std::make_unique<Store>();
  ASSERT_TRUE(load_grid(*s, 1, grid()).ok());
  EXPECT_TRUE(s->pending());
  EXPECT_EQ(s->begin(2).code, hc::StatusCode::kBusy);
  hc::ContactState<float, P::kMaxNodes> st;
  int face = -1;
  const hc::SwapResult r = s->take_pending(st, face);
  EXPECT_TRUE(r.swapped);
  EXPECT_EQ(s->generation(), 1u);
  EXPECT_FALSE(s->pending());
  EXPECT_TRUE(s->begin(2).ok());
  EXPECT_FALSE(s->take_pending(st, face).swapped);  // nothing published: the active patch stays
  EXPECT_EQ(s->generation(), 1u);
}

// The host re-sends the patch (as it does after every ring update or topology change) while the tool
// presses: the new patch must take over at a tick boundary with no step in the force.
TEST(PatchStore, SwapWhilePressingKeepsTheForceContinuous) {
  auto store = std::make_unique<Store>();
  auto tick = std::make_unique<Tick<>>();
  hc::TechniqueParams<float> prm;
  prm.propagation = hc::Propagation::kOnePassPerIteration;
  prm.max_iterations = 1;  // the bounded board configuration: the patch is mid-solve at the swap
  ASSERT_TRUE(tick->set_params(prm).ok());
  const ht::GridSpec<float> g = grid();
  ASSERT_TRUE(load_grid(*store, 1, g).ok());
  float worst_step = 0.0f, worst_step_at_swap = 0.0f, last = 0.0f;
  int swaps = 0;
  for (int k = 0; k < 600; ++k) {
    const float depth = 0.0005f + 0.001f * static_cast<float>(k % 200) / 200.0f;
    if (k % 50 == 25) {
      // The host's copy: the same mesh region at home positions (older than the board's), new ids order.
      ASSERT_TRUE(load_grid(*store, static_cast<std::uint32_t>(k), g).ok());
    }
    bool swapped = false;
    const hc::TickResult<float> o = press(*tick, *store, 0.0123f, 0.0114f, depth, &swapped);
    ASSERT_TRUE(o.status.ok());
    ASSERT_TRUE(o.in_contact);
    EXPECT_EQ(o.events & (hc::kTickContactMade | hc::kTickContactLost), k == 0 ? hc::kTickContactMade : 0)
        << "a hand-off is not a lost / made pair, tick " << k;
    if (k > 0 && k % 200 != 0) {
      const float step = std::fabs(o.normal - last);
      if (swapped) {
        worst_step_at_swap = std::max(worst_step_at_swap, step);
        ++swaps;
      } else {
        worst_step = std::max(worst_step, step);
      }
    }
    last = o.normal;
  }
  EXPECT_GE(swaps, 10);
  EXPECT_GT(worst_step, 0.0f);
  EXPECT_LE(worst_step_at_swap, 1.5f * worst_step) << "the force stepped at a patch swap";
}

// Without the carry-over (the host's home positions taking over mid-press) the force would jump: the
// test above can fail. Pin that by swapping with the tool lifted first, then pressing again.
TEST(PatchStore, FreeToolTakesTheHostPositions) {
  auto store = std::make_unique<Store>();
  Tick<> tick;
  ASSERT_TRUE(tick.set_params(converging()).ok());
  ht::GridSpec<float> g = grid();
  ASSERT_TRUE(load_grid(*store, 1, g).ok());
  ASSERT_TRUE(press(tick, *store, 0.0123f, 0.0114f, 0.001f).in_contact);
  const hc::TickResult<float> up = press(tick, *store, 0.0123f, 0.0114f, -0.001f);
  EXPECT_FALSE(up.in_contact);
  EXPECT_EQ(up.events, hc::kTickContactLost);  // lifted off, not slid out
  EXPECT_EQ(tick.contact().held_count, 0);
  g.z = 0.0001f;                // the host moved the region (method 300) while the tool was free
  ASSERT_TRUE(load_grid(*store, 2, g).ok());
  (void)press(tick, *store, 0.0123f, 0.0114f, -0.001f);
  EXPECT_FLOAT_EQ(store->active().pos[14].z, 0.0001f);
}

// Sliding beyond the patch's faces under the surface is not a lift-off: the tick keeps rendering on the last
// face (the sticky node stays held, the force stays on), reports leaving the patch exactly once, and ends the
// contact only when the tool comes up above that face's home plane.
TEST(BoardTick, LeavingThePatchKeepsRenderingAndIsReportedOnce) {
  auto store = std::make_unique<Store>();
  Tick<> tick;
  ASSERT_TRUE(tick.set_params(converging()).ok());
  ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
  // Slide along x at 1 mm depth from the middle over the patch edge (x = 25 mm) and 15 mm beyond it.
  int made = 0, leaving = 0, lost = 0, leaving_ticks = 0, last_face = -1;
  for (int k = 0; k <= 60; ++k) {
    const float x = 0.0123f + 0.0005f * static_cast<float>(k);
    const hc::TickResult<float> o = press(tick, *store, x, 0.0114f, 0.001f);
    ASSERT_TRUE(o.status.ok());
    made += has(o, hc::kTickContactMade) ? 1 : 0;
    lost += has(o, hc::kTickContactLost) ? 1 : 0;
    EXPECT_TRUE(o.in_contact) << "x " << x;
    if (x < 0.0249f) {
      EXPECT_FALSE(has(o, hc::kTickLeavingPatch)) << "x " << x;
      last_face = o.face;
    }
    if (has(o, hc::kTickLeavingPatch)) {
      ++leaving;
      EXPECT_GT(x, 0.025f);
    }
    if (x > 0.0255f) {
      ++leaving_ticks;
      EXPECT_EQ(o.face, last_face) << "rendering continues on the last face";
      EXPECT_GT(o.normal, 0.0f) << "x " << x;
      EXPECT_EQ(tick.contact().held_count, 1);
    }
  }
  EXPECT_EQ(made, 1);
  EXPECT_EQ(leaving, 1);
  EXPECT_EQ(lost, 0);
  EXPECT_GT(leaving_ticks, 20);
  // Up above the last face's home plane: contact lost, the constrained node freed.
  const hc::TickResult<float> up = press(tick, *store, 0.040f, 0.0114f, -0.001f);
  EXPECT_EQ(up.events, hc::kTickContactLost);
  EXPECT_FALSE(up.in_contact);
  EXPECT_EQ(up.face, -1);
  EXPECT_EQ(tick.contact().held_count, 0);
  // Back on the patch: a new contact, which may leave the patch again (reported again).
  EXPECT_EQ(press(tick, *store, 0.0123f, 0.0114f, 0.001f).events, hc::kTickContactMade);
  int again = 0;
  for (int k = 1; k <= 40; ++k) again += has(press(tick, *store, 0.0123f + 0.0005f * static_cast<float>(k), 0.0114f, 0.001f), hc::kTickLeavingPatch);
  EXPECT_EQ(again, 1);
}

// Beyond every face the technique renders at the tool's depth under the last face's nearest point: a slide
// 15 mm past the patch edge keeps the force it had at the edge instead of dragging the face after the tool.
TEST(BoardTick, LeavingThePatchDoesNotDragTheFaceAfterTheTool) {
  for (const hc::Technique tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    auto store = std::make_unique<Store>();
    Tick<> tick;
    hc::TechniqueParams<float> prm = converging();
    prm.technique = tech;
    prm.combine = hc::default_combine(tech);
    ASSERT_TRUE(tick.set_params(prm).ok());
    ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
    float at_edge = 0.0f, beyond = 0.0f;
    for (int k = 0; k <= 60; ++k) {
      const float x = 0.0123f + 0.0005f * static_cast<float>(k);
      const hc::TickResult<float> o = press(tick, *store, x, 0.0114f, 0.001f);
      ASSERT_TRUE(o.status.ok());
      ASSERT_TRUE(o.in_contact);
      if (x < 0.0249f) at_edge = hc::norm(o.force);
      if (x > 0.0255f) beyond = std::max(beyond, hc::norm(o.force));
    }
    EXPECT_GT(at_edge, 0.0f) << static_cast<int>(tech);
    EXPECT_LT(beyond, 1.5f * at_edge) << "technique " << static_cast<int>(tech) << ": the face follows the tool";
  }
}

TEST(BoardTick, CutIsARisingEdgeAndOnlyInCuttingBuilds) {
  auto store = std::make_unique<Store>();
  Tick<> tick;
  constexpr hc::FeatureSet kNoCut{false, true, true, true, false};
  Tick<kNoCut> no_cut;
  ASSERT_TRUE(tick.set_params(converging()).ok());
  ASSERT_TRUE(no_cut.set_params(converging()).ok());
  tick.set_cutting_tool(true, 0.3f);
  no_cut.set_cutting_tool(true, 0.3f);
  ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
  int cuts = 0, cuts_off = 0;
  for (int k = 0; k < 40; ++k) cuts += press(tick, *store, 0.0123f, 0.0114f, 0.0002f * static_cast<float>(k + 1)).cut ? 1 : 0;
  EXPECT_EQ(cuts, 1);
  auto store2 = std::make_unique<Store>();
  ASSERT_TRUE(load_grid(*store2, 1, grid()).ok());
  for (int k = 0; k < 40; ++k) {
    cuts_off += press(no_cut, *store2, 0.0123f, 0.0114f, 0.0002f * static_cast<float>(k + 1)).cut ? 1 : 0;
  }
  EXPECT_EQ(cuts_off, 0);
}

TEST(BoardTick, TechniquesTheBuildLacksAreRefusedAndRenderNoForce) {
  constexpr hc::FeatureSet kSticky{false, false, false, false, false};
  Tick<kSticky> tick;
  hc::TechniqueParams<float> prm = converging();
  prm.technique = hc::Technique::kPushFace;
  EXPECT_EQ(tick.set_params(prm).code, hc::StatusCode::kUnsupported);
  // A refused parameter set still tracks the contact (the events reach the host) but renders nothing.
  auto store = std::make_unique<Store>();
  ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
  const hc::TickResult<float> r = press(tick, *store, 0.0123f, 0.0114f, 0.001f);
  EXPECT_TRUE(r.in_contact);
  EXPECT_EQ(r.events, hc::kTickContactMade);
  EXPECT_EQ(r.status.code, hc::StatusCode::kUnsupported);
  EXPECT_EQ(r.force.z, 0.0f);
  EXPECT_EQ(r.iterations, 0);
  prm.technique = hc::Technique::kShrinkFace;
  EXPECT_EQ(tick.set_params(prm).code, hc::StatusCode::kUnsupported);
  prm.technique = hc::Technique::kStickyNode;
  EXPECT_TRUE(tick.set_params(prm).ok());
  const hc::TickResult<float> ok = press(tick, *store, 0.0123f, 0.0114f, 0.001f);
  EXPECT_TRUE(ok.status.ok());
  EXPECT_EQ(ok.events, 0);  // the same contact continues
  EXPECT_GE(ok.iterations, 1);
  EXPECT_GT(std::fabs(ok.normal), 0.0f);  // rendered now
  EXPECT_FALSE(tick.set_params(prm, 0.0f).ok());  // no reach
  EXPECT_FALSE(tick.set_dt(-1.0f).ok());
  // The tool poses the tick accepts.
  EXPECT_TRUE(hc::usable_tool_pose(hc::Vec3<float>{0.0f, 0.0f, 0.0f}, hc::Vec3<float>{0.0f, 0.0f, 1.0f}));
  EXPECT_FALSE(hc::usable_tool_pose(hc::Vec3<float>{std::nanf(""), 0.0f, 0.0f}, hc::Vec3<float>{0.0f, 0.0f, 1.0f}));
  EXPECT_FALSE(hc::usable_tool_pose(hc::Vec3<float>{0.0f, INFINITY, 0.0f}, hc::Vec3<float>{0.0f, 0.0f, 1.0f}));
  EXPECT_FALSE(hc::usable_tool_pose(hc::Vec3<float>{}, hc::Vec3<float>{0.0f, 0.0f, 0.0f}));
  EXPECT_FALSE(hc::usable_tool_pose(hc::Vec3<float>{}, hc::Vec3<float>{0.0f, 0.0f, 2.5f}));
  EXPECT_FALSE(hc::usable_tool_pose(hc::Vec3<float>{}, hc::Vec3<float>{0.0f, std::nanf(""), 1.0f}));
}

// The boards' configuration runs method 600's lean instantiation; a cutting tool (which the lean policy does
// not render) turns the same parameters over to the general one. With no cut threshold both render the same
// force, move the same nodes and count the same passes, tick by tick, bit for bit.
TEST(BoardTick, LeanAndGeneralInstantiationsAgreeThroughTheTick) {
  auto lean_store = std::make_unique<Store>();
  auto general_store = std::make_unique<Store>();
  ht::GridSpec<float> g = grid();
  g.n = 8;
  ASSERT_TRUE(load_grid(*lean_store, 1, g).ok());
  ASSERT_TRUE(load_grid(*general_store, 1, g).ok());
  Tick<> lean, general;
  const hc::TechniqueParams<float> prm = hc::lean_sticky_params<float>(2);
  ASSERT_TRUE(hc::lean_sticky_applies(prm));
  ASSERT_TRUE(lean.set_params(prm).ok());
  ASSERT_TRUE(general.set_params(prm).ok());
  general.set_cutting_tool(true, 0.0f);
  int passes = 0, iterations = 0;
  for (int k = 0; k < 600; ++k) {
    const float x = 0.0173f + 0.004f * static_cast<float>(k % 300) / 300.0f;
    const float depth = 0.0005f + 0.001f * static_cast<float>(k % 200) / 200.0f;
    const hc::TickResult<float> a = press(lean, *lean_store, x, 0.0164f, depth);
    const hc::TickResult<float> b = press(general, *general_store, x, 0.0164f, depth);
    ASSERT_TRUE(a.status.ok() && b.status.ok());
    ASSERT_EQ(a.events, b.events) << "tick " << k;
    ASSERT_EQ(a.face, b.face) << "tick " << k;
    ASSERT_EQ(a.force.x, b.force.x) << "tick " << k;
    ASSERT_EQ(a.force.y, b.force.y) << "tick " << k;
    ASSERT_EQ(a.force.z, b.force.z) << "tick " << k;
    ASSERT_EQ(a.normal, b.normal) << "tick " << k;
    ASSERT_EQ(a.iterations, b.iterations) << "tick " << k;
    ASSERT_EQ(a.passes, b.passes) << "tick " << k;
    passes += a.passes;
    iterations += a.iterations;
  }
  for (int i = 0; i < lean_store->active().node_count; ++i) {
    EXPECT_EQ(lean_store->active().pos[i].z, general_store->active().pos[i].z) << "node " << i;
  }
  EXPECT_EQ(iterations, 600);
  EXPECT_GT(passes, 0);
  EXPECT_LT(passes, 600);  // two node updates per tick: a pass spans several ticks
}

// The bounded per-tick loops (one iteration, one pass; and a node budget) on stiff springs, light nodes
// and large penetrations, float32: finite, no oscillation of the felt force, and over ticks the same
// force as a converged solve.
TEST(BoardTick, BoundedLoopIsStableAndConvergesOverTicksWhenStiff) {
  for (const float ks : {2e4f, 2e6f}) {
    for (const int budget : {0, 4}) {
      ht::GridSpec<float> g = grid();
      g.n = 8;
      g.ks = ks;
      g.home_ks = 0.1f * ks;
      g.mass = 1e-5f;
      auto store = std::make_unique<Store>();
      auto ref_store = std::make_unique<Store>();
      ASSERT_TRUE(load_grid(*store, 1, g).ok());
      ASSERT_TRUE(load_grid(*ref_store, 1, g).ok());
      Tick<> tick, ref;
      hc::TechniqueParams<float> prm;
      prm.propagation = hc::Propagation::kOnePassPerIteration;
      prm.max_iterations = 1;
      prm.node_budget = budget;
      ASSERT_TRUE(tick.set_params(prm).ok());
      ASSERT_TRUE(ref.set_params(converging()).ok());
      // 4 spacings deep.
      hc::TickResult<float> o, r;
      int reversals = 0;
      float last = 0.0f, last_inc = 0.0f;
      for (int k = 0; k < 1500; ++k) {
        o = press(tick, *store, 0.0173f, 0.0164f, 0.02f);
        ASSERT_TRUE(o.status.ok());
        ASSERT_TRUE(std::isfinite(o.normal) && hc::is_finite(o.force)) << "tick " << k;
        const float inc = o.normal - last;
        if (k > 0 && std::fabs(inc) > 1e-4f * std::fabs(o.normal)) {
          if (last_inc != 0.0f && (inc > 0.0f) != (last_inc > 0.0f)) ++reversals;
          last_inc = inc;
        }
        last = o.normal;
      }
      for (int k = 0; k < 3; ++k) r = press(ref, *ref_store, 0.0173f, 0.0164f, 0.02f);
      for (int i = 0; i < store->active().node_count; ++i) ASSERT_TRUE(hc::is_finite(store->active().pos[i]));
      EXPECT_LE(reversals, 2) << "ks " << ks << " budget " << budget;
      EXPECT_GT(r.normal, 0.0f);
      EXPECT_NEAR(o.normal, r.normal, 2e-3f * r.normal) << "ks " << ks << " budget " << budget;
    }
  }
}

TEST(BoardTick, NodeBudgetBoundsTheWorkPerTick) {
  auto store = std::make_unique<Store>();
  ht::GridSpec<float> g = grid();
  g.n = 8;  // 36 free nodes
  ASSERT_TRUE(load_grid(*store, 1, g).ok());
  Tick<> tick;
  hc::TechniqueParams<float> prm;
  prm.node_budget = 5;
  prm.max_iterations = 10;
  ASSERT_TRUE(tick.set_params(prm).ok());
  int completed = 0;
  for (int k = 0; k < 14; ++k) {
    const hc::TickResult<float> o = press(tick, *store, 0.0173f, 0.0164f, 0.001f);
    ASSERT_TRUE(o.in_contact);
    EXPECT_EQ(o.iterations, 1);  // the budget ends the tick's first iteration
    completed += o.passes;
    EXPECT_LE(o.passes, 1);
  }
  // 35 movable nodes (36 free minus the sticky one) at 5 per tick: a pass every 7 ticks.
  EXPECT_EQ(tick.contact().order_count, 35);
  EXPECT_EQ(completed, 2);
}
