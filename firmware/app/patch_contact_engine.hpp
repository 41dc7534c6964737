// The board's contact engine on the downloaded local patch: core::BoardTick (block 540 face tracking inside the
// patch, the contact events, method 600 of firmware/core for sticky node / shrink face / push face, [0087]-[0101],
// and the haptic force) behind the app's ContactEngine interface, with the board's tool-velocity estimate and
// stiffness gain.
//
// Double buffer: the core's PatchStore (core/patch_store.hpp). The download fills its back buffer (begin_load,
// the add_* calls, commit -> publish with the whole-patch validation) while the front one runs; step() takes the
// pending patch at the start of the next tick, never mid-tick. If the tool was in contact, it stays in contact on
// the new patch's contact face (the host built the patch around it), so a hand-off is not a
// contact_lost/contact_made pair. Each patch node and face carries its host mesh index, so the store carries the
// board's state over by it (core/patch_store.hpp): the positions of the free nodes the two patches share, and
// the constrained nodes, which stay constrained when the new patch has them; otherwise the technique re-selects
// on the new patch, and the output stage's slew limit bounds any force step at the swap.
//
// Leaving the patch (core/board_tick.hpp): the tool under the last face's home plane beyond every face of the
// patch keeps rendering on that face and reports kEventLeavingPatch once (the host answers with the next
// patch). No hit above the plane: contact lost ([0106]).
//
// Memory: the two Patch buffers live in a PatchBuffers object the caller owns (a zero-initialised static, so
// .bss rather than .data: nothing to copy from flash at start-up); the engine holds the contact state. No heap.
// Time per tick: the BoardTick's (method 600's, firmware/core/README.md).
#pragma once

#include <cmath>
#include <cstdint>

#include "app/contact_engine.hpp"
#include "app/features.hpp"
#include "core/board_tick.hpp"
#include "core/features.hpp"
#include "core/patch.hpp"
#include "core/patch_store.hpp"
#include "core/status.hpp"

namespace hapticsim::fw {

// Capacities follow the protocol's (32 board nodes + 32 ring nodes, 128 springs, 64 faces).
inline constexpr int kPatchMaxNodes = 64;
inline constexpr int kPatchMaxSprings = 128;
inline constexpr int kPatchMaxFaces = 64;
inline constexpr int kPatchMaxRing = 32;

struct PatchMeta {
  std::uint8_t patch_id = 0;
  core::Vec3<float> origin{};  // patch origin in the workspace frame (m)
  int contact_face = 0;
  int board_nodes = 0;         // nodes 0..board_nodes-1 are simulated; the ring follows them
  int ring_nodes = 0;
  float cut_threshold_n = 0.0f;  // N; 0: the board's register; kPatchDoesNotCut: no cutting on this patch
  float cut_release = 1.0f;      // ContactResult::cut_release: from the patch's cut_hysteresis
  float cut_keep = 1.0f;         // ContactResult::cut_keep: from the patch's cut_give
  bool return_feedback = false;  // the haptic force from the patch's return half-springs (claims 10-12, 40-44)
};

using BoardPatch = core::Patch<float, kPatchMaxNodes, kPatchMaxSprings, kPatchMaxFaces>;


// The patch store, and the download positions of the ring nodes of the active [0] and the back [1] patch
// (ring_update deltas are relative to them). All zero bytes by default: a static one sits in .bss.
struct PatchBuffers {
  core::PatchStore<BoardPatch> store;
  core::Vec3<float> ring_home[2][kPatchMaxRing];
};

class PatchContactEngine final : public ContactEngine {
 public:
  using PatchT = BoardPatch;

  explicit PatchContactEngine(PatchBuffers& buffers) : b_(buffers), patch_(&buffers.store.active()) {
    (void)tick_.set_params(board_params(), kReachM);
    params_changed();
  }
  // Not copyable: one engine per patch store.
  PatchContactEngine(const PatchContactEngine&) = delete;
  PatchContactEngine& operator=(const PatchContactEngine&) = delete;

  // Loading (between ticks, never from the tick itself): the cleared back buffer to fill; commit() checks the
  // meta data against it and publishes it (whole-patch validation) for the next tick; on failure nothing is
  // pending and the Status names the field and element. A patch published but not yet taken (no tick ran since,
  // as in lock-step) is superseded: it is taken here, between ticks, and never runs.
  PatchT& begin_load();
  core::Status commit(const PatchMeta& meta);
  void abandon_load();
  // Drops the running and the pending patch (clear_fault: the host must download again).
  void clear();

  // ring_update: ring entries first..first+count-1 move to their download position + delta (m). False when the
  // range is outside the running patch's ring (nothing is changed).
  bool set_ring(int first, int count, const float (*delta)[3]);

  void set_technique(core::Technique t);
  // Block 655 ([0095]): the hand feels the normal component of the spring force along the contact face's outward
  // home normal (kNormal, the default) or the whole net spring force (kVector); friction is added to either.
  // Between ticks; the contact continues. False (nothing changed) for a value outside the enumeration.
  bool set_force_rendering(core::ForceRendering r);
  core::ForceRendering force_rendering() const { return tick_.params().rendering; }
  void set_stiffness_gain(float g) { stiffness_gain_ = g; }

  // noipa (GCC): not split into a header (pending / active tests) and a .part clone with a second prologue and
  // epilogue, for a function that is only ever called through the vtable.
#if __has_cpp_attribute(gnu::noipa)
  [[gnu::noipa]]
#endif
  ContactResult step(const ToolState& tool, float dt) override;

  bool has_patch() const { return active_; }
  bool pending() const { return b_.store.pending(); }
  const PatchMeta& meta() const { return meta_[0]; }
  const PatchT& patch() const { return b_.store.active(); }
  // Displacement of board node i from its home position (m), for the patch_state stream.
  core::Vec3<float> displacement(int i) const;
  bool in_contact() const { return tick_.in_contact(); }
  int face() const { return tick_.face(); }

 private:
  void swap_in();
  void reset_velocity() {
    velocity_primed_ = false;
    tick_.input().tool_velocity = core::Vec3<float>{};
  }
  // What of the parameters the engine itself derives (the velocity filter's per-tick weights), when they change.
  void params_changed();
  // A new tick period: out of step(), so the change's work stays out of the tick's frame.
#if __has_cpp_attribute(gnu::noinline)
  [[gnu::noinline]]
#endif
  void retime(float dt);

  // The members step() reads every tick first (small offsets: one load each), the tick's large state last.
  PatchBuffers& b_;
  // &b_.store.active(), taken when the store's front changes (swap_in), not read through the store every tick.
  PatchT* patch_;
  bool active_ = false;  // a patch runs (false before the first one and after clear())
  bool friction_patch_ = false;  // a face of the running patch has a friction coefficient (set by swap_in)
  bool velocity_primed_ = false;
  float stiffness_gain_ = 1.0f;
  // Tool velocity for block 650's friction (see step()): first-order low pass of the per-tick difference.
  static constexpr float kVelocityTauS = 0.005f;
  static constexpr float kVelocityJumpM = 0.001f;  // a larger move in one tick restarts the estimate
  float velocity_keep_ = 0.0f;   // exp(-dt / tau)
  float velocity_gain_ = 0.0f;   // (1 - keep) / dt
  core::Vec3<float> last_point_{};
  PatchMeta meta_[2]{};  // [0] active, [1] back (published)
  std::uint32_t generation_ = 0;
  // The work bound of one tick: the unbounded loop does not fit the 100 us tick, so the board runs method 600's
  // lean policy (core::lean_sticky_params): one iteration per tick, one Propagation::kInnerFirst pass spread over
  // ticks with at most 2 free-node updates per tick, warm-started tick to tick ([0130] first bullet), the sticky
  // node placed on the tool point (snap_held, [0087]). fw_report.py prints its cost next to its force error
  // against a converged solve.
  static core::TechniqueParams<float> board_params() { return core::lean_sticky_params<float>(2); }
  // How deep below the surface along the axis the tool point still touches it (m): the whole patch.
  static constexpr float kReachM = 1.0f;
  // The tick: contact state, block 605's input (the tool point in the patch frame, the velocity estimate; the
  // board's cuts are the app's decision, so no cutting tool), the parameters.
  core::BoardTick<PatchT, kBoardFeatures> tick_{};
};

}  // namespace hapticsim::fw
