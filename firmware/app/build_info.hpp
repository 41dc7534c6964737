// Identity of this image, readable over the bus (kFirmwareVersion, kBuildId registers) so the host and the
// flashing procedure can check which build runs on the board.
#pragma once

#include "app/registers.hpp"

namespace hapticsim::fw {

// Version and build id as configured by CMake (HAPTICSIM_FW_VERSION, HAPTICSIM_BUILD_ID), at 10 kHz.
BuildInfo firmware_build_info();

}  // namespace hapticsim::fw
