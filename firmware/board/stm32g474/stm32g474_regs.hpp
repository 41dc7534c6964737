// STM32G474 peripheral registers used by the board support (RM0440 rev 7). Debian has no CMSIS device
// package, so the addresses and the bit fields the drivers touch are written out here.
#pragma once

#include <cstdint>

#include "cortex_m/cortex_m.hpp"

namespace hapticsim::board::stm32 {

inline constexpr std::uint32_t kSysClkHz = 170'000'000;
inline constexpr std::uint32_t kTickHz = 10'000;

namespace rcc {
inline constexpr std::uintptr_t kBase = 0x40021000u;
inline volatile std::uint32_t& cr() { return reg32(kBase + 0x00); }
inline volatile std::uint32_t& cfgr() { return reg32(kBase + 0x08); }
inline volatile std::uint32_t& pllcfgr() { return reg32(kBase + 0x0C); }
inline volatile std::uint32_t& ahb2enr() { return reg32(kBase + 0x4C); }
inline volatile std::uint32_t& apb1enr1() { return reg32(kBase + 0x58); }
inline volatile std::uint32_t& apb2enr() { return reg32(kBase + 0x60); }
inline volatile std::uint32_t& ccipr() { return reg32(kBase + 0x88); }
inline constexpr std::uint32_t kCrHsiOn = 1u << 8, kCrHsiRdy = 1u << 10, kCrPllOn = 1u << 24, kCrPllRdy = 1u << 25;
inline constexpr std::uint32_t kAhb2GpioA = 1u << 0, kAhb2GpioB = 1u << 1, kAhb2GpioC = 1u << 2;
inline constexpr std::uint32_t kApb1Tim2 = 1u << 0, kApb1Tim3 = 1u << 1, kApb1Tim4 = 1u << 2, kApb1Tim6 = 1u << 4;
inline constexpr std::uint32_t kApb1Fdcan = 1u << 25, kApb1Pwr = 1u << 28;
inline constexpr std::uint32_t kApb2Tim1 = 1u << 11;
}  // namespace rcc

namespace pwr {
inline volatile std::uint32_t& cr5() { return reg32(0x40007000u + 0x80); }
inline constexpr std::uint32_t kCr5R1Mode = 1u << 8;  // 1: normal range 1; 0: boost (needed above 150 MHz)
}  // namespace pwr

namespace flash {
inline volatile std::uint32_t& acr() { return reg32(0x40022000u + 0x00); }
inline constexpr std::uint32_t kLatency4Ws = 4u, kPrften = 1u << 8, kIcen = 1u << 9, kDcen = 1u << 10;
}  // namespace flash

namespace gpio {
inline constexpr std::uintptr_t kA = 0x48000000u, kB = 0x48000400u, kC = 0x48000800u;
inline volatile std::uint32_t& moder(std::uintptr_t p) { return reg32(p + 0x00); }
inline volatile std::uint32_t& ospeedr(std::uintptr_t p) { return reg32(p + 0x08); }
inline volatile std::uint32_t& pupdr(std::uintptr_t p) { return reg32(p + 0x0C); }
inline volatile std::uint32_t& bsrr(std::uintptr_t p) { return reg32(p + 0x18); }
inline volatile std::uint32_t& afr(std::uintptr_t p, unsigned pin) { return reg32(p + (pin < 8 ? 0x20 : 0x24)); }
enum class Mode : std::uint32_t { kInput = 0, kOutput = 1, kAlternate = 2, kAnalog = 3 };
void set_mode(std::uintptr_t port, unsigned pin, Mode m);
void set_af(std::uintptr_t port, unsigned pin, unsigned af);  // also selects alternate mode, high speed
inline void set(std::uintptr_t port, unsigned pin) { bsrr(port) = 1u << pin; }
inline void clear(std::uintptr_t port, unsigned pin) { bsrr(port) = 1u << (pin + 16u); }
}  // namespace gpio

namespace tim {
inline constexpr std::uintptr_t kTim1 = 0x40012C00u, kTim2 = 0x40000000u, kTim3 = 0x40000400u, kTim4 = 0x40000800u,
                                kTim6 = 0x40001000u;
inline volatile std::uint32_t& cr1(std::uintptr_t t) { return reg32(t + 0x00); }
inline volatile std::uint32_t& smcr(std::uintptr_t t) { return reg32(t + 0x08); }
inline volatile std::uint32_t& dier(std::uintptr_t t) { return reg32(t + 0x0C); }
inline volatile std::uint32_t& sr(std::uintptr_t t) { return reg32(t + 0x10); }
inline volatile std::uint32_t& egr(std::uintptr_t t) { return reg32(t + 0x14); }
inline volatile std::uint32_t& ccmr1(std::uintptr_t t) { return reg32(t + 0x18); }
inline volatile std::uint32_t& ccmr2(std::uintptr_t t) { return reg32(t + 0x1C); }
inline volatile std::uint32_t& ccer(std::uintptr_t t) { return reg32(t + 0x20); }
inline volatile std::uint32_t& cnt(std::uintptr_t t) { return reg32(t + 0x24); }
inline volatile std::uint32_t& psc(std::uintptr_t t) { return reg32(t + 0x28); }
inline volatile std::uint32_t& arr(std::uintptr_t t) { return reg32(t + 0x2C); }
inline volatile std::uint32_t& ccr(std::uintptr_t t, unsigned ch) { return reg32(t + 0x34 + 4u * (ch - 1u)); }
inline volatile std::uint32_t& bdtr(std::uintptr_t t) { return reg32(t + 0x44); }
inline constexpr std::uint32_t kCr1Cen = 1u << 0, kCr1Arpe = 1u << 7, kCr1CmsCenter1 = 1u << 5;
inline constexpr std::uint32_t kDierUie = 1u << 0, kSrUif = 1u << 0, kEgrUg = 1u << 0;
inline constexpr std::uint32_t kBdtrMoe = 1u << 15;
inline constexpr std::uint32_t kSmsEncoder3 = 3u;  // count on both TI1 and TI2 edges (x4 decoding)
}  // namespace tim

// FDCAN1 and its message RAM (RM0440 section 44). The G4 message RAM has a fixed layout per instance.
namespace fdcan {
inline constexpr std::uintptr_t kBase = 0x40006400u;
inline constexpr std::uintptr_t kRam = 0x4000A400u;
inline volatile std::uint32_t& dbtp() { return reg32(kBase + 0x00C); }
inline volatile std::uint32_t& cccr() { return reg32(kBase + 0x018); }
inline volatile std::uint32_t& nbtp() { return reg32(kBase + 0x01C); }
inline volatile std::uint32_t& ecr() { return reg32(kBase + 0x040); }
inline volatile std::uint32_t& psr() { return reg32(kBase + 0x044); }
inline volatile std::uint32_t& tdcr() { return reg32(kBase + 0x048); }
inline volatile std::uint32_t& ir() { return reg32(kBase + 0x050); }
inline volatile std::uint32_t& rxgfc() { return reg32(kBase + 0x080); }
inline volatile std::uint32_t& rxf0s() { return reg32(kBase + 0x090); }
inline volatile std::uint32_t& rxf0a() { return reg32(kBase + 0x094); }
inline volatile std::uint32_t& txbc() { return reg32(kBase + 0x0C0); }
inline volatile std::uint32_t& txfqs() { return reg32(kBase + 0x0C4); }
inline volatile std::uint32_t& txbar() { return reg32(kBase + 0x0CC); }
inline volatile std::uint32_t& ckdiv() { return reg32(kBase + 0x100); }
inline constexpr std::uint32_t kCccrInit = 1u << 0, kCccrCce = 1u << 1, kCccrFdoe = 1u << 8, kCccrBrse = 1u << 9;
inline constexpr std::uint32_t kDbtpTdc = 1u << 23;
// Message RAM offsets (bytes) and element sizes.
inline constexpr std::uint32_t kRamStdFilters = 0x000, kRamExtFilters = 0x070, kRamRxFifo0 = 0x0B0,
                               kRamRxFifo1 = 0x188, kRamTxEvents = 0x260, kRamTxBuffers = 0x278, kRamSize = 0x350;
inline constexpr std::uint32_t kElementBytes = 72;  // 2 header words + 64 data bytes
inline constexpr unsigned kRxFifoElements = 3, kTxElements = 3;
}  // namespace fdcan

namespace irq {
inline constexpr unsigned kFdcan1It0 = 21, kTim6Dac = 54;
inline constexpr unsigned kCount = 102;
}  // namespace irq

}  // namespace hapticsim::board::stm32
