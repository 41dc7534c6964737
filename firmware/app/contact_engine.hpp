// The narrow interface through which the fast loop calls the contact core (firmware/core: patch, contact
// technique, haptic force). The app owns timing and safety; the engine owns the physics. Keeping the
// boundary this small lets the core's technique drop in without the app knowing its data layout, and lets
// tests and the cycle benchmark plug in stand-ins.
#pragma once

#include "core/vec3.hpp"

namespace hapticsim::fw {

struct ToolState {
  core::Vec3<float> point{};  // tool tip (m), board frame
  core::Vec3<float> axis{};   // unit tool axis
};

struct ContactResult {
  core::Vec3<float> force{};  // haptic force requested on the hand (N), before any safety stage
  bool in_contact = false;
  // Magnitude of the force on the contacted node(s) that the cut threshold is compared with ([0112]).
  float cut_force_n = 0.0f;
};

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
  ContactResult step(const ToolState&, float) override { return {}; }
};

}  // namespace hapticsim::fw
