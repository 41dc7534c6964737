// Build-time feature set of the core ("leave out what a scene does not need").
// A FeatureSet is a template argument of method600 and BoardTick; every use is `if constexpr`, so a feature
// that is off leaves no code in the image (fw_report.py --feature-sizes measures each one). The board builds
// its FeatureSet from the HAPTICSIM_FEATURE_* switches (firmware/app/features.hpp), where the capabilities it
// reports are derived from that FeatureSet in the protocol's bit layout.
#pragma once

#include <cstdint>

namespace hapticsim::core {

struct FeatureSet {
  bool cutting = true;      // [0112] cut-threshold detection and the feedback drop while cutting
  bool push_face = true;    // [0089], [0100]-[0101]
  bool shrink_face = true;  // [0088], [0099]
  bool friction = true;     // [0130] fifth bullet: face friction coefficients
  bool second_tool = true;  // a second tool channel (its own contact state on the same patch)

  // Three constrained nodes exist only with shrink face or push face; without them the contact state and
  // the force combination shrink to the sticky node.
  constexpr bool multi_node() const { return shrink_face || push_face; }
  constexpr bool operator==(const FeatureSet&) const = default;
};

// Everything on: the host (region solves, tests) and any caller that does not say.
inline constexpr FeatureSet kAllFeatures{};

}  // namespace hapticsim::core
