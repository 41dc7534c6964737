// Fast-loop cost per tick under QEMU with -icount shift=0 (one instruction per virtual nanosecond).
// SysTick's counter, free-running at the modelled system clock, is the only timer QEMU's M-profile
// models; its instructions-per-count ratio is measured in the same run on a loop of known length, so no
// clock assumption enters the instruction counts. fw_report.py turns them into microseconds at 170 MHz.
#pragma once

namespace hapticsim::fw {
class PatchContactEngine;
}

namespace hapticsim::bench {

// Prints "CAL ..." and "CYCLES ..." lines over semihosting; returns 0. `board_engine` is the image's own
// engine (idle in this scenario), measured as the boards run it.
int run_cycle_bench(fw::PatchContactEngine& board_engine);

// The `trace` scenario (firmware/tools/cycle_model.py): the boards' engine set up exactly as the cycles
// scenario's board_engine cases (same sheets, 7/16/32 nodes, 400 settling ticks), then `ticks` ticks between
// trace_window_begin(nodes) and trace_window_end(), for QEMU's per-instruction exec log. Prints
// "TRACECAL instr_per_count=..." and one "TRACE nodes=... systick_instr_per_tick=..." line per case (SysTick
// around the window, calibrated in the same run); returns 0.
int run_trace_bench(fw::PatchContactEngine& board_engine, int ticks);

}  // namespace hapticsim::bench

// The trace window markers (C names, so they are found by name in the symbol table and QEMU's log).
extern "C" {
void trace_window_begin(int nodes);
void trace_window_end();
}
