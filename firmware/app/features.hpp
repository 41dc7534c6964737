// Build-time feature switches of the firmware image ("leave out what a scene does not need").
// CMake sets each HAPTICSIM_FEATURE_* to 0 or 1 (options in firmware/app/CMakeLists.txt); the image then
// carries only the code of the enabled features, and the capabilities it reports over the bus are
// derived from the same switches, so the two cannot disagree.
#pragma once

#include <cstdint>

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

// Capability bits as read from the kCapabilities register. Bit positions are part of the protocol.
inline constexpr std::uint32_t kCapStickyNode = 1u << 0;  // always present: the baseline technique ([0087])
inline constexpr std::uint32_t kCapShrinkFace = 1u << 1;
inline constexpr std::uint32_t kCapPushFace = 1u << 2;
inline constexpr std::uint32_t kCapCutting = 1u << 3;     // cut-threshold detection ([0112])
inline constexpr std::uint32_t kCapFriction = 1u << 4;
inline constexpr std::uint32_t kCapSecondTool = 1u << 5;

inline constexpr bool kFeatureCutting = HAPTICSIM_FEATURE_CUTTING != 0;
inline constexpr bool kFeaturePushFace = HAPTICSIM_FEATURE_PUSH_FACE != 0;
inline constexpr bool kFeatureShrinkFace = HAPTICSIM_FEATURE_SHRINK_FACE != 0;
inline constexpr bool kFeatureFriction = HAPTICSIM_FEATURE_FRICTION != 0;
inline constexpr bool kFeatureSecondTool = HAPTICSIM_FEATURE_SECOND_TOOL != 0;

inline constexpr std::uint32_t kCapabilities =
    kCapStickyNode | (kFeatureShrinkFace ? kCapShrinkFace : 0u) | (kFeaturePushFace ? kCapPushFace : 0u) |
    (kFeatureCutting ? kCapCutting : 0u) | (kFeatureFriction ? kCapFriction : 0u) |
    (kFeatureSecondTool ? kCapSecondTool : 0u);

// Number of tool channels (force outputs with their own limits) the image drives.
inline constexpr unsigned kToolCount = kFeatureSecondTool ? 2u : 1u;

}  // namespace hapticsim::fw
