// The example scenes, found from this source file (no absolute paths of a machine).
#pragma once
#include <filesystem>
#include <string>

#include "hapticsim/mesh/scene.hpp"

inline std::filesystem::path scene_path(const std::string& name) {
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "scenes" / name;
}
