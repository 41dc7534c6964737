// The contact core behind the app's ContactEngine interface, as the board runs it: a PatchStore (the
// double-buffered patch the download fills) and the board's one tick, core::BoardTick (patch swap at the tick
// boundary, block 540 face tracking, events, method 600, force), with the image's feature switches
// (fw::kBoardFeatures) as the core's FeatureSet, under the parameter sets of the bench's rows. It builds its own
// test patches of 7, 16, 32 and 64 nodes through the same begin/publish path the download uses: flat
// triangulated sheets whose boundary is the fixed level-two ring (a hexagon - one node and its six neighbours -
// for 7 nodes, grids 4x4, 8x4, 8x8 for the others), in a normal and a stiff variant (stiff springs, light nodes,
// deep presses).
#pragma once

#include "app/contact_engine.hpp"
#include "app/features.hpp"
#include "app/patch_contact_engine.hpp"
#include "core/board_tick.hpp"

namespace hapticsim::bench {

using fw::kBoardFeatures;

// How the technique is run per tick (the rows of fw_report.py's cost and error tables).
enum class LoopVariant : unsigned char {
  kFullLoop50 = 0,   // the default TechniqueParams: full block 640 loop, up to 50 iterations per tick
  kOnePass50 = 1,    // [0130] one pass per iteration, up to 50 iterations per tick
  kOnePass1 = 2,     // [0130] one pass per iteration, ONE iteration per tick (warm-started over ticks)
  kBudget4 = 3,      // one iteration per tick, at most 4 node moves per tick (a pass spans several ticks)
  kReference = 4,    // converged solve: full loop to tight thresholds (the error reference)
  kBudget4Lean = 5,  // kBudget4 with the lean per-tick path: held node snapped to its target (snap_held),
                     // lean Hooke node step and haptic force (relax.lean), cached face normal
  kBudget3Lean = 6,  // the same with at most 3 node moves per tick
  kBudget2Lean = 7,  // the same with at most 2 node moves per tick
  kBudget2Inner = 8, // kBudget2Lean with the passes' depths in the ruler order (Propagation::kInnerFirst)
};

class CoreContactEngine final : public fw::ContactEngine {
 public:
  using P = core::Patch<float, 64, 224, 128>;
  using Store = core::PatchStore<P>;
  using Tick = core::BoardTick<P, kBoardFeatures>;

  // Builds the patch for `nodes` (7, 16, 32 or 64; anything else gives the 64-node grid) and publishes it; the
  // force rendered as `rendering` says (block 655: the normal component by default, [0095]).
  void configure(int nodes, LoopVariant variant, bool stiff = false,
                 core::ForceRendering rendering = core::ForceRendering::kNormal);
  fw::ContactResult step(const fw::ToolState& tool, float dt) override;
  // The tool tip of tick k: pressing into a face near the middle, depth a triangle wave (0.5..1.5 mm, stiff:
  // 1..5 mm) with a period of 400 ticks.
  core::Vec3<float> tip(unsigned k) const;
  int node_count() const { return store_.active().node_count; }
  unsigned long long total_iterations() const { return total_iterations_; }
  unsigned long long total_passes() const { return total_passes_; }
  void reset_totals() { total_iterations_ = total_passes_ = 0; }
  float last_normal() const { return last_normal_; }
  // For the untimed-by-default phase measurement of the cycle bench: the patch and the tick as they run.
  Store& store() { return store_; }
  const Tick& tick() const { return tick_; }

 private:
  Store& store_ = storage();
  static Store& storage();
  Tick tick_{};
  core::Vec3<float> centre_{};
  bool stiff_ = false;
  float last_normal_ = 0.0f;
  unsigned generation_ = 0;
  unsigned long long total_iterations_ = 0;
  unsigned long long total_passes_ = 0;
};

// The tool tip of tick k on a sheet pressed at `centre` (see CoreContactEngine::tip).
core::Vec3<float> press_point(unsigned k, const core::Vec3<float>& centre, bool stiff);

// The engine the boards run (app/PatchContactEngine with its board_params) on the same sheets, loaded through
// its download path (begin_load / commit), simulated nodes first and the ring after them as a downloaded patch
// has them. Its capacities are the protocol's (32 simulated + 32 ring nodes, 128 springs): 7, 16 and 32 nodes.
class BoardEngineBench {
 public:
  explicit BoardEngineBench(fw::PatchContactEngine& engine) : engine_(engine) {}
  // `friction`: every face gets coefficient 0.3 and the press also slides +-0.2 mm in x (20 mm/s), so block 650's
  // friction and the engine's tool-velocity estimate run (the `board_engine_friction` case).
  bool configure(int nodes, bool stiff = false, bool friction = false);
  core::Vec3<float> tip(unsigned k) const;
  fw::PatchContactEngine& engine() { return engine_; }

 private:
  fw::PatchContactEngine& engine_;
  core::Vec3<float> centre_{};
  bool stiff_ = false;
  bool slide_ = false;
  unsigned generation_ = 0;
};

}  // namespace hapticsim::bench
