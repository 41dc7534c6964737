// Scalar helpers for the hot loops. The Cortex-M4F's FPv4 unit has no VMAXNM/VMINNM, and newlib's
// fmaxf/fminf are out-of-line calls that classify both arguments. These compile to a compare and a
// conditional move. NaN handling differs from std::fmax: max_of(a, NaN) is a, but
// max_of(NaN, b) is NaN; every caller passes finite values or checks them right after.
#pragma once

namespace hapticsim::core {

template <typename T>
constexpr T max_of(T a, T b) { return a < b ? b : a; }

template <typename T>
constexpr T min_of(T a, T b) { return b < a ? b : a; }

template <typename T>
constexpr T abs_of(T a) { return a < T(0) ? -a : a; }

}  // namespace hapticsim::core
