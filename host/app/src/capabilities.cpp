#include "hapticsim/app/capabilities.hpp"

#include <cstdio>
#include <stdexcept>

namespace hapticsim::app {
namespace fb = protocol::feature_bits;

std::string feature_names(std::uint16_t bits) {
  static constexpr struct { std::uint16_t bit; const char* name; } kNames[] = {
      {fb::kStickyNode, "sticky_node"}, {fb::kShrinkFace, "shrink_face"}, {fb::kPushFace, "push_face"},
      {fb::kCutting, "cutting"},        {fb::kFriction, "friction"},      {fb::kSecondTool, "second_tool"},
      {fb::kJaw, "jaw"},                {fb::kButtons, "buttons"}};
  std::string out;
  for (const auto& n : kNames) {
    if ((bits & n.bit) == 0) continue;
    if (!out.empty()) out += ',';
    out += n.name;
  }
  return out.empty() ? "none" : out;
}

Requirements requirements_of(const mesh::Scene& scene, const std::string& tool_name) {
  Requirements r;
  if (scene.tools.empty()) return r;
  if (!tool_name.empty()) {
    bool found = false;
    for (std::size_t i = 0; i < scene.tools.size(); ++i) {
      if (scene.tools[i].name == tool_name) { r.tool = i; found = true; }
    }
    if (!found) {
      std::string names;
      for (const auto& t : scene.tools) {
        if (!names.empty()) names += ", ";
        names += t.name;
      }
      throw std::invalid_argument(scene.file + ": --tool '" + tool_name + "': not a tool of the scene; expected one of " + names);
    }
  } else if (scene.has_feature("cutting")) {
    // The demo presses, slides and cuts: drive the cutting tool when the scene has one.
    for (std::size_t i = 0; i < scene.tools.size(); ++i) {
      if (scene.tools[i].cuts()) { r.tool = i; break; }
    }
  }
  const mesh::ToolSpec& t = scene.tools[r.tool];
  r.contact = scene.has_feature("contact") || scene.has_feature("haptics");
  if (t.technique == "sticky_node") {
    r.features |= fb::kStickyNode;
    r.technique = core::Technique::kStickyNode;
  } else if (t.technique == "shrink_face") {
    r.features |= fb::kShrinkFace;
    r.technique = core::Technique::kShrinkFace;
  } else {
    r.features |= fb::kPushFace;
    r.technique = core::Technique::kPushFace;
  }
  bool cut_material = false;
  bool friction_material = false;
  for (const auto& o : scene.objects) {
    cut_material = cut_material || o.material.cut_force_threshold > 0;
    friction_material = friction_material || o.material.friction > 0;
  }
  r.cutting = scene.has_feature("cutting") && t.cuts() && cut_material;
  r.friction = friction_material;
  if (r.cutting) r.features |= fb::kCutting;
  if (r.friction) r.features |= fb::kFriction;
  return r;
}

std::string capability_problem(const Requirements& req, const protocol::Identity& id) {
  std::string out;
  if (id.version_major != protocol::kProtocolVersionMajor) {
    out = "protocol version " + std::to_string(id.version_major) + "." + std::to_string(id.version_minor) +
          " on the board, expected " + std::to_string(protocol::kProtocolVersionMajor) + ".x";
  }
  const std::uint16_t missing = static_cast<std::uint16_t>(req.features & ~id.features);
  if (missing != 0) {
    char serial[16];
    std::snprintf(serial, sizeof serial, "%08X", static_cast<unsigned>(id.serial));
    if (!out.empty()) out += "; ";
    out += "the board (serial ";
    out += serial;
    out += ") lacks feature(s) ";
    out += feature_names(missing);
    out += " that the scene needs (board has ";
    out += feature_names(id.features);
    out += ", scene needs ";
    out += feature_names(req.features);
    out += ")";
  }
  return out;
}

}  // namespace hapticsim::app
