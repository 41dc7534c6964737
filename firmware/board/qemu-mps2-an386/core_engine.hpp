// The contact core (firmware/core: block 540 face tracking + method 600, sticky node) behind the app's
// ContactEngine interface, on test patches of 7, 16, 32 and 64 nodes, for the cycle measurement. The
// patches are flat triangulated sheets whose boundary is the fixed level-two ring (a hexagon - one node and
// its six neighbours - for 7 nodes, grids 4x4, 8x4, 8x8 for the others). Until the patch download is wired
// in, this is how the board image runs the real technique.
#pragma once

#include "app/contact_engine.hpp"
#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"

namespace hapticsim::board {

class CoreContactEngine final : public fw::ContactEngine {
 public:
  using P = core::Patch<float, 64, 224, 128>;

  // Builds the patch for `nodes` (7, 16, 32 or 64; anything else gives the 64-node grid). `one_pass`
  // selects the [0130] variant: one propagation pass per method-600 iteration instead of a full loop.
  void configure(int nodes, bool one_pass = false);
  fw::ContactResult step(const fw::ToolState& tool, float dt) override;
  // The tool tip of tick k: pressing into the middle face, depth a triangle wave of 0.5..1.5 mm.
  core::Vec3<float> tip(unsigned k) const;
  int node_count() const { return p_.node_count; }
  int last_iterations() const { return iterations_; }
  // Sum of method-600 iterations and relaxation passes since the last reset (for the report's averages).
  unsigned long long total_iterations() const { return total_iterations_; }
  unsigned long long total_passes() const { return total_passes_; }
  void reset_totals() { total_iterations_ = total_passes_ = 0; }

 private:
  P p_{};
  core::ContactState<float, P::kMaxNodes> st_{};
  core::TechniqueParams<float> prm_{};
  core::Vec3<float> centre_{};
  int face_ = -1;
  int iterations_ = 0;
  unsigned long long total_iterations_ = 0;
  unsigned long long total_passes_ = 0;
};

}  // namespace hapticsim::board
