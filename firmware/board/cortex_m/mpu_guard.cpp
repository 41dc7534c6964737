#include "cortex_m/mpu_guard.hpp"

#include "cortex_m/cortex_m.hpp"

namespace hapticsim::board {
namespace {
volatile std::uint32_t& mpu_ctrl() { return reg32(0xE000ED94u); }
volatile std::uint32_t& mpu_rnr() { return reg32(0xE000ED98u); }
volatile std::uint32_t& mpu_rbar() { return reg32(0xE000ED9Cu); }
volatile std::uint32_t& mpu_rasr() { return reg32(0xE000EDA0u); }
constexpr std::uint32_t kCtrlEnable = 1u << 0, kCtrlPrivDefEna = 1u << 2;
constexpr std::uint32_t kRasrEnable = 1u << 0;
// Region size 2^(SIZE+1) bytes.
constexpr std::uint32_t kRasrSize = []() {
  std::uint32_t log2 = 0;
  while ((1u << log2) < kMpuGuardBytes) ++log2;
  return (log2 - 1u) << 1;
}();
static_assert((kMpuGuardBytes & (kMpuGuardBytes - 1u)) == 0 && kMpuGuardBytes >= 32, "MPU regions are 2^n >= 32 B");
constexpr std::uint32_t kRasrNoAccess = 0u << 24;
constexpr std::uint32_t kRasrXn = 1u << 28;
}  // namespace

void mpu_stack_guard_enable(const std::uint32_t* bottom) {
  dsb();
  mpu_ctrl() = 0;
  mpu_rnr() = 0;
  mpu_rbar() = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(bottom)) & ~(kMpuGuardBytes - 1u);
  mpu_rasr() = kRasrXn | kRasrNoAccess | kRasrSize | kRasrEnable;
  mpu_ctrl() = kCtrlEnable | kCtrlPrivDefEna;
  dsb();
  isb();
}

}  // namespace hapticsim::board
