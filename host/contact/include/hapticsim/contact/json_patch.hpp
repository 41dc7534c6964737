// A mesh given as a JSON patch (the arrays of the emulator's tools/hapticsim/emulator/patch.py
// `Patch`, so Python can json.dump one): the board's local patch treated as a whole mesh whose
// level-two ring nodes are pinned, as the board holds them.
//
//   {
//     "positions":   [[x, y, z], ...]          m, required
//     "homes":       [[x, y, z], ...]          m, default: positions
//     "masses":      [m, ...] or m             kg, > 0, required
//     "home_ks":     [k, ...] or k             N/m, >= 0, required
//     "home_kd":     [c, ...] or c             N s/m, >= 0, default 0
//     "springs":     [[i, j], ...]             node indices, required
//     "spring_ks":   [k, ...] or k             N/m, >= 0, required
//     "spring_kd":   [c, ...] or c             N s/m, >= 0, default 0
//     "spring_rest": [L, ...] or L             m, >= 0, default: the home distance
//     "faces":       [[a, b, c], ...]          counter-clockwise seen from outside, required
//     "ring":        [true/false or 0/1, ...]  pinned nodes, default none
//     "friction":    [mu, ...] or mu           per face, default 0
//   }
// Other keys (patch_id, contact_face, cut_threshold, ...) are ignored. Errors throw
// std::invalid_argument "<file>:<line>: <key>[<index>] = <value>: expected <what>".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "hapticsim/contact/spring_mesh.hpp"

namespace hapticsim::contact {

SpringMesh read_json_patch(const std::filesystem::path& file);
SpringMesh parse_json_patch(std::string_view text, const std::string& file);

}  // namespace hapticsim::contact
