// Build-time feature set of the core ("leave out what a scene does not need").
// A FeatureSet is a template argument of method600 and BoardTick; every use is `if constexpr`, so a feature
// that is off leaves no code in the image (fw_report.py --feature-sizes measures each one). The board builds
// its FeatureSet from the HAPTICSIM_FEATURE_* switches (firmware/app/features.hpp), and the capabilities it
// reports come from the same switches; capability_bits() gives the bus's bit layout so the two can be
// static_assert-ed equal where they meet.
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

// The bus's capability bits (protocol identity.features / register 0x0002): bit 0 sticky node (always),
// 1 shrink face, 2 push face, 3 cutting, 4 friction, 5 second tool.
constexpr std::uint32_t capability_bits(const FeatureSet& f) {
  return 1u | (f.shrink_face ? 1u << 1 : 0u) | (f.push_face ? 1u << 2 : 0u) | (f.cutting ? 1u << 3 : 0u) |
         (f.friction ? 1u << 4 : 0u) | (f.second_tool ? 1u << 5 : 0u);
}

}  // namespace hapticsim::core
