// Configuration and status registers, read and written by id (the register style of actuator protocols
// such as moteus). Each register is 32 bits on the wire: an unsigned integer or the bit pattern of an IEEE
// float. A write is validated (known id, writable, finite, in range, not while driving) and either fully
// applied or rejected with a status from a small closed set; a rejected write changes nothing.
//
// Ids are grouped: 0x00xx read-only identity and status, 0x01xx safety configuration, 0x02xx mechanism.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/features.hpp"
#include "app/state_machine.hpp"

namespace hapticsim::fw {

enum class Reg : std::uint16_t {
  kFirmwareVersion = 0x0000,  // u32 major<<16 | minor<<8 | patch
  kBuildId = 0x0001,          // u32 identifying the source and build options
  kCapabilityBits = 0x0002,     // u32 Capability bits, from the build's feature switches
  kTickRateHz = 0x0003,       // u32 fast-loop rate
  kState = 0x0004,            // u32 State
  kFaultFlags = 0x0005,       // u32 FaultFlag bits
  kForceLimitN = 0x0100,      // f32 magnitude clamp (N)
  kSlewLimitNps = 0x0101,     // f32 slew-rate limit (N/s)
  kWatchdogTimeoutMs = 0x0102,// u32 host silence that trips the watchdog (ms)
  kWatchdogRampMs = 0x0103,   // u32 time for the force to ramp to zero after a trip (ms)
  kHeartbeatPeriodMs = 0x0104,// u32
  kCutThresholdN = 0x0105,    // f32 force above which a cut is flagged ([0112]); cutting builds only
  kForceAtFullDutyX = 0x0200, // f32 force an axis produces at 100 % PWM duty (N)
  kForceAtFullDutyY = 0x0201,
  kForceAtFullDutyZ = 0x0202,
};

enum class RegType : std::uint8_t { kU32 = 0, kF32 = 1 };

enum class RegStatus : std::uint8_t {
  kOk = 0,
  kUnknownRegister = 1,
  kReadOnly = 2,
  kOutOfRange = 3,
  kNotFinite = 4,
  kBusy = 5,  // configuration that shapes the force cannot change while the outputs are driven
};
const char* reg_status_name(RegStatus s);

struct RegInfo {
  Reg id;
  const char* name;
  RegType type;
  bool writable;
  float min;  // inclusive range for writes (u32 registers: exact integers)
  float max;
};

// Fault flags (kFaultFlags register and heartbeat).
enum FaultFlag : std::uint32_t {
  kFaultNonFiniteForce = 1u << 0,  // the contact engine produced NaN/Inf
  kFaultStackGuard = 1u << 1,      // the stack canary was overwritten (not clearable: needs a reset)
  kFaultSelfTest = 1u << 2,        // the start-up self check failed (not clearable)
  kFaultConfig = 1u << 3,          // an applied configuration was inconsistent
  kFaultPatchInvalid = 1u << 4,    // a downloaded patch failed validation (indices, ranges, finite values)
  // Not a fault state: the latch of the host watchdog (state timeout, or idle after a disarm). Only an explicit
  // arm clears it; clear_fault and a new handshake keep it (the protocol's watchdog_expired bit).
  kFaultWatchdogExpired = 1u << 5,
};
inline constexpr std::uint32_t kNonClearableFaults = kFaultStackGuard | kFaultSelfTest;

struct AppConfig {
  float force_limit_n = 5.0f;
  float slew_n_per_s = 500.0f;
  std::uint32_t watchdog_timeout_ms = 100;
  std::uint32_t watchdog_ramp_ms = 20;
  std::uint32_t heartbeat_period_ms = 100;
  float cut_threshold_n = 3.0f;
  float force_at_full_duty_n[3] = {4.0f, 4.0f, 4.0f};
};

struct BuildInfo {
  std::uint32_t firmware_version = 0;
  std::uint32_t build_id = 0;
  std::uint32_t tick_rate_hz = 10000;
};

class RegisterFile {
 public:
  explicit RegisterFile(const BuildInfo& build) : build_(build) {}

  // The register table (for enumeration by tools and tests) and lookup by id.
  static const RegInfo* table(std::size_t* count);
  static const RegInfo* find(std::uint16_t id);

  RegStatus read(std::uint16_t id, std::uint32_t* raw) const;
  // `driving`: whether the outputs are currently driven (writes that shape the force are refused).
  RegStatus write(std::uint16_t id, std::uint32_t raw, bool driving);

  const AppConfig& config() const { return config_; }
  // True once after any accepted write: the app re-applies the configuration at the next tick boundary.
  bool take_dirty() {
    const bool d = dirty_;
    dirty_ = false;
    return d;
  }
  void set_live(State s, std::uint32_t faults) {
    state_ = s;
    faults_ = faults;
  }

 private:
  BuildInfo build_;
  AppConfig config_{};
  State state_ = State::kBoot;
  std::uint32_t faults_ = 0;
  bool dirty_ = true;
};

}  // namespace hapticsim::fw
