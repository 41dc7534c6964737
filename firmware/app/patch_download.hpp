// patch_download (protocol/) -> the back buffer of the PatchContactEngine, validated element by element
// (indices, ranges, finite values). A refused patch never reaches the fast loop: the running
// patch keeps running until the fault handling stops it, and the result names the offending element so the
// fault reply can carry its index (fault.detail).
//
// Layout of the download (protocol/spec/messages.yaml): nodes 0..node_count-1 are the board-simulated nodes,
// then the ring entries as fixed nodes node_count..node_count+ring_count-1 (held where the host says; their
// download `pos` is their home, ring_update deltas are relative to it). Springs: `a` is a board node, `b` a
// board node or a ring node; each board node carries its own home spring (home_k_s, home_k_d, [0044]).
// O(nodes + springs + faces); no allocation.
#pragma once

#include <cstdint>

#include "app/patch_contact_engine.hpp"
#include "protocol/spec_messages.hpp"

namespace hapticsim::fw {

enum class PatchField : std::uint8_t { kNone, kFeatures, kCounts, kNode, kSpring, kFace, kRing, kContactFace, kSpringLaw };

struct PatchLoadResult {
  bool ok = true;
  PatchField field = PatchField::kNone;
  int index = -1;  // element index within `field`, -1 when the whole message is at fault
};

const char* patch_field_name(PatchField f);

// Fills and commits the back buffer. `built_features`: the feature bits of this image (a patch may use only
// those); `damping_gain` scales every k_d (the damping_gain register).
PatchLoadResult load_patch_download(const protocol::PatchDownload& m, PatchContactEngine& engine,
                                    std::uint16_t built_features, float damping_gain);

}  // namespace hapticsim::fw
