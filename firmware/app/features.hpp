// Build-time feature switches of the firmware image ("leave out what a scene does not need").
// CMake sets each HAPTICSIM_FEATURE_* to 0 or 1 (options in firmware/app/CMakeLists.txt); the image then
// carries only the code of the enabled features, and the capabilities it reports over the bus (identity.features)
// are the protocol's feature_bits of the same switches, so the two cannot disagree.
#pragma once

#include <cstdint>

#include "core/features.hpp"
#include "protocol/spec_enums.hpp"

#ifndef HAPTICSIM_FEATURE_CUTTING
#define HAPTICSIM_FEATURE_CUTTING 1
#endif
#ifndef HAPTICSIM_FEATURE_PUSH_FACE
#define HAPTICSIM_FEATURE_PUSH_FACE 1
#endif
#ifndef HAPTICSIM_FEATURE_SHRINK_FACE
#define HAPTICSIM_FEATURE_SHRINK_FACE 1
#endif
#ifndef HAPTICSIM_FEATURE_FRICTION
#define HAPTICSIM_FEATURE_FRICTION 1
#endif
#ifndef HAPTICSIM_FEATURE_SECOND_TOOL
#define HAPTICSIM_FEATURE_SECOND_TOOL 0
#endif

namespace hapticsim::fw {

inline constexpr bool kFeatureCutting = HAPTICSIM_FEATURE_CUTTING != 0;
inline constexpr bool kFeaturePushFace = HAPTICSIM_FEATURE_PUSH_FACE != 0;
inline constexpr bool kFeatureShrinkFace = HAPTICSIM_FEATURE_SHRINK_FACE != 0;
inline constexpr bool kFeatureFriction = HAPTICSIM_FEATURE_FRICTION != 0;
inline constexpr bool kFeatureSecondTool = HAPTICSIM_FEATURE_SECOND_TOOL != 0;

// The core compiled with exactly the image's feature switches: a switched-off technique costs no code.
inline constexpr core::FeatureSet kBoardFeatures{kFeatureCutting, kFeaturePushFace, kFeatureShrinkFace,
                                                 kFeatureFriction, kFeatureSecondTool};

// The protocol's feature_bits of a core FeatureSet: the bus's bit layout is the spec's alone. Sticky node
// ([0087]) is the baseline technique, always present.
constexpr std::uint16_t capabilities_of(const core::FeatureSet& f) {
  return static_cast<std::uint16_t>(
      protocol::feature_bits::kStickyNode | (f.shrink_face ? protocol::feature_bits::kShrinkFace : 0u) |
      (f.push_face ? protocol::feature_bits::kPushFace : 0u) | (f.cutting ? protocol::feature_bits::kCutting : 0u) |
      (f.friction ? protocol::feature_bits::kFriction : 0u) |
      (f.second_tool ? protocol::feature_bits::kSecondTool : 0u));
}

// What the image reports in identity.features: the features it was compiled with.
inline constexpr std::uint16_t kCapabilities = capabilities_of(kBoardFeatures);

// Number of tool channels (force outputs with their own limits) the image drives.
inline constexpr unsigned kToolCount = kFeatureSecondTool ? 2u : 1u;

}  // namespace hapticsim::fw
