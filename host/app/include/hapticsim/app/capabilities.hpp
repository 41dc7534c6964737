// Which board features a scene needs, and the check against the board's identity: the host refuses to run
// with a clear message rather than download patches the board cannot run.
#pragma once
#include <cstdint>
#include <string>

#include "core/contact_technique.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "protocol/spec_messages.hpp"

namespace hapticsim::app {

struct Requirements {
  std::uint16_t features = 0;  // feature_bits the chosen tool and the scene's materials use
  std::size_t tool = 0;        // index into Scene::tools of the tool the board drives
  bool contact = false;        // the scene has tools and the "contact" feature: run contact search
  bool cutting = false;        // the tool cuts and some material has a threshold
  bool friction = false;       // some material has a friction coefficient
  core::Technique technique = core::Technique::kStickyNode;  // the driven tool's ([0087]-[0101])
};

// Throws std::invalid_argument naming the scene file and the tool when `tool_name` is not one of the scene's.
[[nodiscard]] Requirements requirements_of(const mesh::Scene& scene, const std::string& tool_name);

// Empty when the board can run the scene; otherwise one line naming every missing feature, the
// identity's feature bits and what the scene needs them for.
[[nodiscard]] std::string capability_problem(const Requirements& req, const protocol::Identity& id);

[[nodiscard]] std::string feature_names(std::uint16_t bits);

}  // namespace hapticsim::app
