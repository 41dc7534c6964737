#include "app/registers.hpp"

#include <bit>
#include <cmath>

namespace hapticsim::fw {
namespace {

// Ranges are what the mechanism and the protocol can honour: a 0.1 ms tick makes 1 ms the shortest
// meaningful watchdog, and no handheld actuator of this class safely exceeds 20 N.
constexpr RegInfo kTable[] = {
    {Reg::kFirmwareVersion, "firmware_version", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kBuildId, "build_id", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kCapabilityBits, "capabilities", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kTickRateHz, "tick_rate_hz", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kState, "state", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kFaultFlags, "fault_flags", RegType::kU32, false, 0.0f, 0.0f},
    {Reg::kForceLimitN, "force_limit_n", RegType::kF32, true, 0.0f, 20.0f},
    {Reg::kSlewLimitNps, "slew_limit_n_per_s", RegType::kF32, true, 1.0f, 20000.0f},
    {Reg::kWatchdogTimeoutMs, "watchdog_timeout_ms", RegType::kU32, true, 1.0f, 10000.0f},
    {Reg::kWatchdogRampMs, "watchdog_ramp_ms", RegType::kU32, true, 1.0f, 1000.0f},
    {Reg::kHeartbeatPeriodMs, "heartbeat_period_ms", RegType::kU32, true, 1.0f, 10000.0f},
#if HAPTICSIM_FEATURE_CUTTING
    {Reg::kCutThresholdN, "cut_threshold_n", RegType::kF32, true, 0.01f, 20.0f},
#endif
    {Reg::kForceAtFullDutyX, "force_at_full_duty_x_n", RegType::kF32, true, 0.01f, 100.0f},
    {Reg::kForceAtFullDutyY, "force_at_full_duty_y_n", RegType::kF32, true, 0.01f, 100.0f},
    {Reg::kForceAtFullDutyZ, "force_at_full_duty_z_n", RegType::kF32, true, 0.01f, 100.0f},
};

}  // namespace

const char* reg_status_name(RegStatus s) {
  switch (s) {
    case RegStatus::kOk: return "ok";
    case RegStatus::kUnknownRegister: return "unknown_register";
    case RegStatus::kReadOnly: return "read_only";
    case RegStatus::kOutOfRange: return "out_of_range";
    case RegStatus::kNotFinite: return "not_finite";
    case RegStatus::kBusy: return "busy";
  }
  return "?";
}

const RegInfo* RegisterFile::table(std::size_t* count) {
  *count = sizeof(kTable) / sizeof(kTable[0]);
  return kTable;
}

const RegInfo* RegisterFile::find(std::uint16_t id) {
  for (const RegInfo& r : kTable) {
    if (static_cast<std::uint16_t>(r.id) == id) return &r;
  }
  return nullptr;
}

RegStatus RegisterFile::read(std::uint16_t id, std::uint32_t* raw) const {
  const RegInfo* info = find(id);
  if (info == nullptr) return RegStatus::kUnknownRegister;
  auto f = [](float v) { return std::bit_cast<std::uint32_t>(v); };
  switch (info->id) {
    case Reg::kFirmwareVersion: *raw = build_.firmware_version; break;
    case Reg::kBuildId: *raw = build_.build_id; break;
    case Reg::kCapabilityBits: *raw = kCapabilities; break;
    case Reg::kTickRateHz: *raw = build_.tick_rate_hz; break;
    case Reg::kState: *raw = static_cast<std::uint32_t>(state_); break;
    case Reg::kFaultFlags: *raw = faults_; break;
    case Reg::kForceLimitN: *raw = f(config_.force_limit_n); break;
    case Reg::kSlewLimitNps: *raw = f(config_.slew_n_per_s); break;
    case Reg::kWatchdogTimeoutMs: *raw = config_.watchdog_timeout_ms; break;
    case Reg::kWatchdogRampMs: *raw = config_.watchdog_ramp_ms; break;
    case Reg::kHeartbeatPeriodMs: *raw = config_.heartbeat_period_ms; break;
    case Reg::kCutThresholdN: *raw = f(config_.cut_threshold_n); break;
    case Reg::kForceAtFullDutyX: *raw = f(config_.force_at_full_duty_n[0]); break;
    case Reg::kForceAtFullDutyY: *raw = f(config_.force_at_full_duty_n[1]); break;
    case Reg::kForceAtFullDutyZ: *raw = f(config_.force_at_full_duty_n[2]); break;
  }
  return RegStatus::kOk;
}

RegStatus RegisterFile::write(std::uint16_t id, std::uint32_t raw, bool driving) {
  const RegInfo* info = find(id);
  if (info == nullptr) return RegStatus::kUnknownRegister;
  if (!info->writable) return RegStatus::kReadOnly;
  if (driving) return RegStatus::kBusy;
  float fv = 0.0f;
  if (info->type == RegType::kF32) {
    fv = std::bit_cast<float>(raw);
    if (!std::isfinite(fv)) return RegStatus::kNotFinite;
    if (!(fv >= info->min && fv <= info->max)) return RegStatus::kOutOfRange;
  } else {
    // Ranges of u32 registers are small integers, exact in float.
    if (raw < static_cast<std::uint32_t>(info->min) || raw > static_cast<std::uint32_t>(info->max)) {
      return RegStatus::kOutOfRange;
    }
  }
  switch (info->id) {
    case Reg::kForceLimitN: config_.force_limit_n = fv; break;
    case Reg::kSlewLimitNps: config_.slew_n_per_s = fv; break;
    case Reg::kWatchdogTimeoutMs: config_.watchdog_timeout_ms = raw; break;
    case Reg::kWatchdogRampMs: config_.watchdog_ramp_ms = raw; break;
    case Reg::kHeartbeatPeriodMs: config_.heartbeat_period_ms = raw; break;
    case Reg::kCutThresholdN: config_.cut_threshold_n = fv; break;
    case Reg::kForceAtFullDutyX: config_.force_at_full_duty_n[0] = fv; break;
    case Reg::kForceAtFullDutyY: config_.force_at_full_duty_n[1] = fv; break;
    case Reg::kForceAtFullDutyZ: config_.force_at_full_duty_n[2] = fv; break;
    default: return RegStatus::kReadOnly;  // unreachable: read-only ids returned above
  }
  dirty_ = true;
  return RegStatus::kOk;
}

}  // namespace hapticsim::fw
