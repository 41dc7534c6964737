// A hardware stack guard: MPU region 0 makes the lowest 1 KiB of the stack inaccessible, so an overflow
// faults on its first write past the limit even where the memory below RAM silently accepts writes (it does
// in QEMU's mps2 model). The region is larger than any stack frame of the firmware (fw_report.py prints the
// largest), so no function can step over it; a 32-byte guard could be jumped by a 264-byte frame that only
// writes its top and bottom words. The fault handler then resets SP and zeroes the outputs. The painted
// canary sits just above this region.
// Everything else keeps the default memory map (PRIVDEFENA), so the rest of the firmware is unaffected.
#pragma once

#include <cstdint>

namespace hapticsim::board {

inline constexpr std::uint32_t kMpuGuardBytes = 1024;
inline constexpr std::uint32_t kMpuGuardWords = kMpuGuardBytes / 4;

// `bottom` must be kMpuGuardBytes aligned (the linker script puts the stack at the RAM origin).
void mpu_stack_guard_enable(const std::uint32_t* bottom);

}  // namespace hapticsim::board
