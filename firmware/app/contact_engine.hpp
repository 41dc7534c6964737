// The narrow interface through which the fast loop calls the contact core (firmware/core: patch, contact
// technique, haptic force). The app owns timing and safety; the engine owns the physics. Keeping the
// boundary this small lets the core's technique drop in without the app knowing its data layout, and lets
// tests and the cycle benchmark plug in stand-ins.
#pragma once

#include <cstdint>

#include "core/vec3.hpp"

namespace hapticsim::fw {

struct ToolState {
  core::Vec3<float> point{};  // tool tip (m), board (workspace) frame
  core::Vec3<float> axis{};   // unit tool axis, from the tool point towards the handle
};

// Contact changes found in one tick (block 540 inside the patch), as bits so one tick can report several.
enum ContactEventBit : std::uint8_t {
  kEventContactMade = 1u << 0,
  kEventFaceChanged = 1u << 1,
  kEventLeavingPatch = 1u << 2,  // under the surface beyond every face of the patch: the host sends the next one
  kEventContactLost = 1u << 3,
};

// A patch's cutting threshold that says the patch does not cut (its material has none, or the tool does not cut).
inline constexpr float kPatchDoesNotCut = -1.0f;

struct ContactResult {
  core::Vec3<float> force{};  // haptic force requested on the hand (N), before any safety stage
  bool in_contact = false;
  // Signed normal component of the force on the contacted node(s) (> 0 pushes the tool out); the cut threshold
  // is compared with it ([0112]).
  float cut_force_n = 0.0f;
  std::uint8_t events = 0;     // ContactEventBit
  int face = -1;               // patch face in contact (-1 when none)
  // The patch's own cutting threshold (N); 0: use the board's cut_threshold register; kPatchDoesNotCut (< 0):
  // the patch does not cut.
  float patch_cut_threshold_n = 0.0f;
  core::Vec3<float> point{};   // tool point relative to the patch origin (cut events)
  // The patch material's cut rules: a cut stops when cut_force_n falls below cut_release x the threshold ([0117]:
  // 1, the patent's rule; below 1 a hysteresis), and while cutting cut_keep of the force is rendered ([0112]).
  float cut_release = 1.0f;
  float cut_keep = 1.0f;
};

// The result of a tick without contact, every member given: `ContactResult{}` is zero-filled by a memset call
// first on the Cortex-M4F build.
inline ContactResult no_contact() { return ContactResult{{}, false, 0.0f, 0, -1, 0.0f, {}, 1.0f, 1.0f}; }

class ContactEngine {
 public:
  // One fast-loop tick of period dt (s). Must not allocate or block.
  virtual ContactResult step(const ToolState& tool, float dt) = 0;

 protected:
  // Non-virtual and protected: engines are never deleted through this interface, and a virtual
  // destructor would drag operator delete into an image that has no heap.
  ~ContactEngine() = default;
};

// An engine that never touches anything (boards without a patch yet, and the benchmark baseline).
class NullContactEngine final : public ContactEngine {
 public:
  ContactResult step(const ToolState&, float) override { return no_contact(); }
};

}  // namespace hapticsim::fw
