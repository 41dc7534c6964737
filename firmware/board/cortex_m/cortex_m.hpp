// Cortex-M4 core registers used by the boards (ARMv7-M Architecture Reference Manual, B3). Written out
// here because Debian ships no CMSIS; only what the firmware touches.
#pragma once

#include <cstdint>

namespace hapticsim::board {

inline volatile std::uint32_t& reg32(std::uintptr_t addr) { return *reinterpret_cast<volatile std::uint32_t*>(addr); }

namespace scb {
inline constexpr std::uintptr_t kBase = 0xE000ED00u;
inline volatile std::uint32_t& icsr() { return reg32(kBase + 0x04); }
inline volatile std::uint32_t& vtor() { return reg32(kBase + 0x08); }
inline volatile std::uint32_t& aircr() { return reg32(kBase + 0x0C); }
inline volatile std::uint32_t& shcsr() { return reg32(kBase + 0x24); }
inline volatile std::uint32_t& cfsr() { return reg32(kBase + 0x28); }
inline volatile std::uint32_t& hfsr() { return reg32(kBase + 0x2C); }
inline volatile std::uint32_t& cpacr() { return reg32(0xE000ED88u); }
inline constexpr std::uint32_t kCpacrCp10Cp11Full = 0xFu << 20;
inline constexpr std::uint32_t kAircrReset = (0x05FAu << 16) | (1u << 2);  // VECTKEY | SYSRESETREQ
}  // namespace scb

namespace systick {
inline constexpr std::uintptr_t kBase = 0xE000E010u;
inline volatile std::uint32_t& ctrl() { return reg32(kBase + 0x0); }
inline volatile std::uint32_t& load() { return reg32(kBase + 0x4); }
inline volatile std::uint32_t& val() { return reg32(kBase + 0x8); }
inline constexpr std::uint32_t kEnable = 1u << 0;
inline constexpr std::uint32_t kTickInt = 1u << 1;
inline constexpr std::uint32_t kClkSourceCpu = 1u << 2;
inline constexpr std::uint32_t kMaxReload = 0x00FFFFFFu;
}  // namespace systick

namespace nvic {
inline volatile std::uint32_t& iser(unsigned n) { return reg32(0xE000E100u + 4u * n); }
inline volatile std::uint32_t& icer(unsigned n) { return reg32(0xE000E180u + 4u * n); }
inline volatile std::uint8_t& ipr(unsigned irq) { return *reinterpret_cast<volatile std::uint8_t*>(0xE000E400u + irq); }
inline void enable(unsigned irq) { iser(irq / 32u) = 1u << (irq % 32u); }
inline void disable(unsigned irq) { icer(irq / 32u) = 1u << (irq % 32u); }
}  // namespace nvic

inline void dsb() { __asm volatile("dsb" ::: "memory"); }
inline void isb() { __asm volatile("isb" ::: "memory"); }
inline void irq_disable() { __asm volatile("cpsid i" ::: "memory"); }
inline void irq_enable() { __asm volatile("cpsie i" ::: "memory"); }
inline void wfi() { __asm volatile("wfi"); }

inline std::uint32_t read_primask() {
  std::uint32_t v = 0;
  __asm volatile("mrs %0, primask" : "=r"(v));
  return v;
}

// Masks interrupts for its lifetime and restores the previous mask (nesting-safe).
class IrqLock {
 public:
  IrqLock() : primask_(read_primask()) { irq_disable(); }
  ~IrqLock() {
    if (primask_ == 0) irq_enable();
  }
  IrqLock(const IrqLock&) = delete;
  IrqLock& operator=(const IrqLock&) = delete;

 private:
  std::uint32_t primask_;
};

}  // namespace hapticsim::board
