// The double-buffered patch store and the fast loop: bad patches refused with the element named, a new
// patch taking over at a tick boundary without a force step, the left-the-patch and cut events, the
// FeatureSet gating, and the bounded per-tick loop on stiff, light, deeply pressed float32 patches.
#include "core/patch_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core/fast_loop.hpp"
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

hc::TickInput<float> press(float x, float y, float depth) {
  hc::TickInput<float> in;
  in.tool_point = {x, y, -depth};
  return in;
}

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
  auto loop = std::make_unique<hc::FastLoop<P>>();
  hc::TechniqueParams<float> prm;
  prm.propagation = hc::Propagation::kOnePassPerIteration;
  prm.max_iterations = 1;  // the bounded board configuration: the patch is mid-solve at the swap
  ASSERT_TRUE(loop->configure(prm).ok());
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
    const hc::TickOutput<float> o = loop->tick(*store, press(0.0123f, 0.0114f, depth));
    ASSERT_TRUE(o.status.ok());
    ASSERT_TRUE(o.in_contact);
    if (k > 0 && k % 200 != 0) {
      const float step = std::fabs(o.normal - last);
      if (o.swapped) {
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
  hc::FastLoop<P> loop;
  ASSERT_TRUE(loop.configure(converging()).ok());
  ht::GridSpec<float> g = grid();
  ASSERT_TRUE(load_grid(*store, 1, g).ok());
  ASSERT_TRUE(loop.tick(*store, press(0.0123f, 0.0114f, 0.001f)).in_contact);
  const hc::TickOutput<float> up = loop.tick(*store, press(0.0123f, 0.0114f, -0.001f));
  EXPECT_TRUE(up.contact_ended);
  EXPECT_FALSE(up.left_patch);  // lifted off, not slid out
  g.z = 0.0001f;                // the host moved the region (method 300) while the tool was free
  ASSERT_TRUE(load_grid(*store, 2, g).ok());
  (void)loop.tick(*store, press(0.0123f, 0.0114f, -0.001f));
  EXPECT_FLOAT_EQ(store->active().pos[14].z, 0.0001f);
}

TEST(FastLoop, LeavingThePatchIsAnEventDistinctFromLiftingOff) {
  auto store = std::make_unique<Store>();
  hc::FastLoop<P> loop;
  ASSERT_TRUE(loop.configure(converging()).ok());
  ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
  // Slide along x at 1 mm depth from the middle over the patch edge (x = 25 mm).
  bool left = false, began = false;
  for (int k = 0; k <= 40 && !left; ++k) {
    const float x = 0.0123f + 0.0005f * static_cast<float>(k);
    const hc::TickOutput<float> o = loop.tick(*store, press(x, 0.0114f, 0.001f));
    ASSERT_TRUE(o.status.ok());
    began = began || o.contact_began;
    if (o.contact_ended) {
      EXPECT_TRUE(o.left_patch);
      EXPECT_GT(x, 0.025f);
      left = true;
    }
  }
  EXPECT_TRUE(began);
  EXPECT_TRUE(left);
  EXPECT_EQ(loop.state().held_count, 0);
}

TEST(FastLoop, CutIsARisingEdgeAndOnlyInCuttingBuilds) {
  auto store = std::make_unique<Store>();
  hc::FastLoop<P> loop;
  constexpr hc::FeatureSet kNoCut{false, true, true, true, false};
  hc::FastLoop<P, kNoCut> no_cut;
  ASSERT_TRUE(loop.configure(converging()).ok());
  ASSERT_TRUE(no_cut.configure(converging()).ok());
  ASSERT_TRUE(load_grid(*store, 1, grid()).ok());
  int cuts = 0, cuts_off = 0;
  for (int k = 0; k < 40; ++k) {
    hc::TickInput<float> in = press(0.0123f, 0.0114f, 0.0002f * static_cast<float>(k + 1));
    in.cutting_tool = true;
    in.cut_threshold = 0.3f;
    const hc::TickOutput<float> o = loop.tick(*store, in);
    cuts += o.cut ? 1 : 0;
  }
  EXPECT_EQ(cuts, 1);
  auto store2 = std::make_unique<Store>();
  ASSERT_TRUE(load_grid(*store2, 1, grid()).ok());
  for (int k = 0; k < 40; ++k) {
    hc::TickInput<float> in = press(0.0123f, 0.0114f, 0.0002f * static_cast<float>(k + 1));
    in.cutting_tool = true;
    in.cut_threshold = 0.3f;
    cuts_off += no_cut.tick(*store2, in).cut ? 1 : 0;
  }
  EXPECT_EQ(cuts_off, 0);
}

TEST(FastLoop, TechniquesTheBuildLacksAreRefused) {
  constexpr hc::FeatureSet kSticky{false, false, false, false, false};
  hc::FastLoop<P, kSticky> loop;
  hc::TechniqueParams<float> prm;
  prm.technique = hc::Technique::kPushFace;
  EXPECT_EQ(loop.configure(prm).code, hc::StatusCode::kUnsupported);
  prm.technique = hc::Technique::kShrinkFace;
  EXPECT_EQ(loop.configure(prm).code, hc::StatusCode::kUnsupported);
  prm.technique = hc::Technique::kStickyNode;
  EXPECT_TRUE(loop.configure(prm).ok());
  static_assert(hc::capability_bits(kSticky) == 1u);
  static_assert(hc::capability_bits(hc::kAllFeatures) == 0x3fu);
  static_assert(hc::FastLoop<P, kSticky>::kTools == 1 && hc::FastLoop<P>::kTools == 2);
  // Not configured, bad tool input: a status, never a crash.
  hc::FastLoop<P> fresh;
  auto store = std::make_unique<Store>();
  EXPECT_FALSE(fresh.tick(*store, press(0.0f, 0.0f, 0.0f)).status.ok());
  ASSERT_TRUE(fresh.configure(converging()).ok());
  hc::TickInput<float> bad = press(0.0f, 0.0f, 0.0f);
  bad.tool_point.x = std::nanf("");
  EXPECT_EQ(fresh.tick(*store, bad).status.field, hc::Field::kToolPoint);
  bad = press(0.0f, 0.0f, 0.0f);
  bad.tool_axis = {0.0f, 0.0f, 0.0f};
  EXPECT_EQ(fresh.tick(*store, bad).status.field, hc::Field::kToolAxis);
  EXPECT_FALSE(fresh.tick(*store, press(0.0f, 0.0f, 0.001f)).in_contact);  // no patch yet: free
}

// The bounded per-tick loops (one iteration, one pass; and a node budget) on stiff springs, light nodes
// and large penetrations, float32: finite, no oscillation of the felt force, and over ticks the same
// force as a converged solve.
TEST(FastLoop, BoundedLoopIsStableAndConvergesOverTicksWhenStiff) {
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
      hc::FastLoop<P> loop, ref;
      hc::TechniqueParams<float> prm;
      prm.propagation = hc::Propagation::kOnePassPerIteration;
      prm.max_iterations = 1;
      prm.node_budget = budget;
      ASSERT_TRUE(loop.configure(prm).ok());
      ASSERT_TRUE(ref.configure(converging()).ok());
      const hc::TickInput<float> in = press(0.0173f, 0.0164f, 0.02f);  // 4 spacings deep
      hc::TickOutput<float> o, r;
      int reversals = 0;
      float last = 0.0f, last_inc = 0.0f;
      for (int k = 0; k < 1500; ++k) {
        o = loop.tick(*store, in);
        ASSERT_TRUE(o.status.ok());
        ASSERT_TRUE(std::isfinite(o.normal) && hc::is_finite(o.force)) << "tick " << k;
        const float inc = o.normal - last;
        if (k > 0 && std::fabs(inc) > 1e-4f * std::fabs(o.normal)) {
          if (last_inc != 0.0f && (inc > 0.0f) != (last_inc > 0.0f)) ++reversals;
          last_inc = inc;
        }
        last = o.normal;
      }
      for (int k = 0; k < 3; ++k) r = ref.tick(*ref_store, in);
      for (int i = 0; i < store->active().node_count; ++i) ASSERT_TRUE(hc::is_finite(store->active().pos[i]));
      EXPECT_LE(reversals, 2) << "ks " << ks << " budget " << budget;
      EXPECT_GT(r.normal, 0.0f);
      EXPECT_NEAR(o.normal, r.normal, 2e-3f * r.normal) << "ks " << ks << " budget " << budget;
    }
  }
}

TEST(FastLoop, NodeBudgetBoundsTheWorkPerTick) {
  auto store = std::make_unique<Store>();
  ht::GridSpec<float> g = grid();
  g.n = 8;  // 36 free nodes
  ASSERT_TRUE(load_grid(*store, 1, g).ok());
  hc::FastLoop<P> loop;
  hc::TechniqueParams<float> prm;
  prm.node_budget = 5;
  prm.max_iterations = 10;
  ASSERT_TRUE(loop.configure(prm).ok());
  int completed = 0;
  for (int k = 0; k < 14; ++k) {
    const hc::TickOutput<float> o = loop.tick(*store, press(0.0173f, 0.0164f, 0.001f));
    ASSERT_TRUE(o.in_contact);
    EXPECT_EQ(o.iterations, 1);  // the budget ends the tick's first iteration
    completed += o.passes;
    EXPECT_LE(o.passes, 1);
  }
  // 35 movable nodes (36 free minus the sticky one) at 5 per tick: a pass every 7 ticks.
  EXPECT_EQ(loop.state().order_count, 35);
  EXPECT_EQ(completed, 2);
}
