// The cut decision of [0112] and [0117] and the force reduction of [0112].
//
// A cutting tool cuts while the block 650 haptic feedback force (its magnitude, or its component
// along the surface normal, by configuration) is above the object's cutting force threshold, and
// stops cutting when it falls below ([0117]). While cutting, the force sent to the actuators in
// block 655 is reduced "by some suitable offset value or scaling factor" ([0112]): here
//     F_out = scale * F - offset * F / |F|      (never reversed: |F_out| >= 0 along F)
// so the hand feels the tissue give way when the cut starts. Equal to the threshold keeps the
// current state (no chatter on a flat force). O(1), no allocation.
#pragma once

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::cutting {

enum class ForceMeasure : unsigned char {
  kMagnitude = 0,  // |F|
  kNormal = 1,     // -F . n : the push into the surface along its outward normal n
};

struct CutDecisionConfig {
  double threshold = 0.0;        // N, > 0 to cut at all (the mesh's cut_force_threshold; 0 = uncuttable)
  ForceMeasure measure = ForceMeasure::kMagnitude;
  double release_ratio = 1.0;    // stop when the measure < threshold * release_ratio (0 < r <= 1)
  double force_scale = 1.0;      // 0 <= scale <= 1 while cutting
  double force_offset = 0.0;     // N, >= 0, subtracted along F while cutting
};

// Throws CutError naming the field ("cut_decision.threshold" ...), its value and the accepted range.
void validate(const CutDecisionConfig& c);

class CutDecision {
 public:
  explicit CutDecision(const CutDecisionConfig& c);

  // Feeds one haptic force (and the outward unit normal of the contact face, used by kNormal).
  // Returns the cutting state after this sample.
  bool update(const mesh::Vec3d& force, const mesh::Vec3d& normal);
  [[nodiscard]] bool cutting() const { return cutting_; }
  // True on the sample where cutting started / stopped.
  [[nodiscard]] bool started() const { return started_; }
  [[nodiscard]] bool stopped() const { return stopped_; }
  // The force for the actuators: reduced while cutting, unchanged otherwise.
  [[nodiscard]] mesh::Vec3d feedback(const mesh::Vec3d& force) const;
  [[nodiscard]] double measure(const mesh::Vec3d& force, const mesh::Vec3d& normal) const;
  [[nodiscard]] const CutDecisionConfig& config() const { return cfg_; }

 private:
  CutDecisionConfig cfg_;
  bool cutting_ = false, started_ = false, stopped_ = false;
};

}  // namespace hapticsim::cutting
