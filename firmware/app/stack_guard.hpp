// Stack guard by painting: at start-up the board fills its stack region with a known word; the words at
// the far (low) end are the canary. The fast loop checks the canary every heartbeat; a changed canary means
// the stack came within kCanaryWords of the limit, and the app faults (outputs off) before memory below
// the stack is corrupted further. The same paint gives the high-water mark that fw_report.py prints next
// to the static worst-case estimate.
// The boards also place the stack at the bottom of RAM so an overflow past the canary runs into unmapped
// or reserved memory and faults into the hard-fault handler, which zeroes the outputs.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hapticsim::fw {

inline constexpr std::uint32_t kStackPaint = 0x5AC3A55Cu;
inline constexpr std::size_t kCanaryWords = 8;

// Paints [lo, hi) with kStackPaint. Must not be called on the live part of the stack.
inline void stack_paint(std::uint32_t* lo, std::uint32_t* hi) {
  for (std::uint32_t* p = lo; p < hi; ++p) *p = kStackPaint;
}

// True while the lowest kCanaryWords words (or all, if the region is smaller) still hold the paint.
inline bool stack_canary_intact(const volatile std::uint32_t* lo, std::size_t words) {
  const std::size_t n = words < kCanaryWords ? words : kCanaryWords;
  for (std::size_t i = 0; i < n; ++i) {
    if (lo[i] != kStackPaint) return false;
  }
  return true;
}

// Bytes of the region [lo, lo+words) that have been written (counted from the top of the stack down to
// the lowest changed word).
inline std::size_t stack_high_water_bytes(const volatile std::uint32_t* lo, std::size_t words) {
  std::size_t untouched = 0;
  while (untouched < words && lo[untouched] == kStackPaint) ++untouched;
  return (words - untouched) * sizeof(std::uint32_t);
}

}  // namespace hapticsim::fw
