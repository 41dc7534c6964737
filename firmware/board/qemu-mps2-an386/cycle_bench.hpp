// Fast-loop cost per tick under QEMU with -icount shift=0 (one instruction per virtual nanosecond).
// SysTick's counter, free-running at the modelled system clock, is the only timer QEMU's M-profile
// models; its instructions-per-count ratio is measured in the same run on a loop of known length, so no
// clock assumption enters the instruction counts. fw_report.py turns them into microseconds at 170 MHz.
#pragma once

namespace hapticsim::fw {
class PatchContactEngine;
}

namespace hapticsim::board {

// Prints "CAL ..." and "CYCLES ..." lines over semihosting; returns 0. `board_engine` is the image's own
// engine (idle in this scenario), measured as the boards run it.
int run_cycle_bench(fw::PatchContactEngine& board_engine);

}  // namespace hapticsim::board
