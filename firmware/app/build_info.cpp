#include "app/build_info.hpp"

// Defined on this file only (firmware/app/CMakeLists.txt), so a new commit recompiles one file.
#ifndef HAPTICSIM_FW_VERSION
#define HAPTICSIM_FW_VERSION 0u
#endif
#ifndef HAPTICSIM_BUILD_ID
#define HAPTICSIM_BUILD_ID 0u
#endif

namespace hapticsim::fw {

BuildInfo firmware_build_info() { return BuildInfo{HAPTICSIM_FW_VERSION, HAPTICSIM_BUILD_ID, 10000u}; }

}  // namespace hapticsim::fw
