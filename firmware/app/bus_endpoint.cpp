#include "app/bus_endpoint.hpp"

#include <bit>
#include <cmath>
#include <span>

namespace hapticsim::fw {
namespace {

namespace p = hapticsim::protocol;

std::uint32_t raw_default(const p::RegisterInfo& info) {
  if (info.type == p::RegisterType::kF32) return std::bit_cast<std::uint32_t>(static_cast<float>(info.default_value));
  return static_cast<std::uint32_t>(info.default_value);
}

// The protocol table's own range check (type-aware). NaN and infinities are out of range.
bool in_protocol_range(const p::RegisterInfo& info, std::uint32_t raw) {
  if (info.type == p::RegisterType::kF32) {
    const float v = std::bit_cast<float>(raw);
    if (!std::isfinite(v)) return false;
    const double d = static_cast<double>(v);
    return d >= info.min && d <= info.max;
  }
  const double d = static_cast<double>(raw);
  return d >= info.min && d <= info.max;
}

p::RegisterStatus from_firmware(RegStatus s) {
  switch (s) {
    case RegStatus::kOk: return p::RegisterStatus::kOk;
    case RegStatus::kUnknownRegister: return p::RegisterStatus::kUnknownRegister;
    case RegStatus::kReadOnly: return p::RegisterStatus::kReadOnly;
    case RegStatus::kOutOfRange:
    case RegStatus::kNotFinite: return p::RegisterStatus::kOutOfRange;
    case RegStatus::kBusy: return p::RegisterStatus::kWrongState;
  }
  return p::RegisterStatus::kOutOfRange;
}

std::uint16_t fw_reg(Reg r) { return static_cast<std::uint16_t>(r); }

std::span<const std::uint8_t> payload(const p::Frame& f) { return {f.data.data(), f.len}; }

}  // namespace

BusEndpoint::BusEndpoint(FirmwareApp& app, const BuildInfo& build, protocol::Profile profile)
    : app_(app), build_(build), profile_(profile) {
  for (const p::RegisterInfo& info : p::kRegisters) {
    const auto id = static_cast<std::uint8_t>(info.id);
    if (id < sizeof(shadow_) / sizeof(shadow_[0])) shadow_[id] = raw_default(info);
    // The bus contract's defaults apply to the firmware too (one source of truth); a default the firmware's
    // own range refuses keeps the firmware default.
    if (info.writable) (void)write(info.id, raw_default(info));
  }
}

std::uint16_t BusEndpoint::protocol_faults(std::uint32_t f) {
  std::uint16_t b = 0;
  if ((f & kFaultNonFiniteForce) != 0) b = static_cast<std::uint16_t>(b | p::fault_bits::kNonFinite);
  if ((f & kFaultConfig) != 0) b = static_cast<std::uint16_t>(b | p::fault_bits::kConfigInvalid);
  return b;
}

p::RegisterStatus BusEndpoint::read(p::Register id, std::uint32_t* raw) const {
  const p::RegisterInfo* info = p::find_register(id);
  if (info == nullptr) return p::RegisterStatus::kUnknownRegister;
  std::uint32_t v = 0;
  switch (id) {
    case p::Register::kForceLimit: return from_firmware(app_.read_register(fw_reg(Reg::kForceLimitN), raw));
    case p::Register::kSlewLimit: return from_firmware(app_.read_register(fw_reg(Reg::kSlewLimitNps), raw));
    case p::Register::kWatchdogTimeout:
      return from_firmware(app_.read_register(fw_reg(Reg::kWatchdogTimeoutMs), raw));
    case p::Register::kCutThreshold:
      if (!kFeatureCutting) return p::RegisterStatus::kUnsupportedFeature;
      return from_firmware(app_.read_register(fw_reg(Reg::kCutThresholdN), raw));
    case p::Register::kHeartbeatRate:
      (void)app_.read_register(fw_reg(Reg::kHeartbeatPeriodMs), &v);
      *raw = v == 0 ? 0u : (1000u + v / 2u) / v;
      return p::RegisterStatus::kOk;
    case p::Register::kLoopRate: *raw = build_.tick_rate_hz; return p::RegisterStatus::kOk;
    case p::Register::kUptime:
      *raw = static_cast<std::uint32_t>(static_cast<std::uint64_t>(app_.uptime_ticks()) * 1000u /
                                        (build_.tick_rate_hz == 0 ? 1u : build_.tick_rate_hz));
      return p::RegisterStatus::kOk;
    default: *raw = shadow_[static_cast<std::uint8_t>(id) & 31u]; return p::RegisterStatus::kOk;
  }
}

p::RegisterStatus BusEndpoint::write(p::Register id, std::uint32_t raw) {
  const p::RegisterInfo* info = p::find_register(id);
  if (info == nullptr) return p::RegisterStatus::kUnknownRegister;
  if (!info->writable) return p::RegisterStatus::kReadOnly;
  if (!in_protocol_range(*info, raw)) return p::RegisterStatus::kOutOfRange;
  if (drives_outputs(app_.state())) return p::RegisterStatus::kWrongState;
  switch (id) {
    case p::Register::kForceLimit: return from_firmware(app_.write_register(fw_reg(Reg::kForceLimitN), raw));
    case p::Register::kSlewLimit: return from_firmware(app_.write_register(fw_reg(Reg::kSlewLimitNps), raw));
    case p::Register::kWatchdogTimeout:
      return from_firmware(app_.write_register(fw_reg(Reg::kWatchdogTimeoutMs), raw));
    case p::Register::kCutThreshold:
      if (!kFeatureCutting) return p::RegisterStatus::kUnsupportedFeature;
      return from_firmware(app_.write_register(fw_reg(Reg::kCutThresholdN), raw));
    case p::Register::kHeartbeatRate:
      // The protocol range (>= 1 Hz) keeps the division defined.
      return from_firmware(app_.write_register(fw_reg(Reg::kHeartbeatPeriodMs), 1000u / raw));
    case p::Register::kFeaturesEnabled:
      // A scene may enable only what this image was built with.
      if ((raw & ~kCapabilities) != 0) return p::RegisterStatus::kUnsupportedFeature;
      break;
    default: break;
  }
  shadow_[static_cast<std::uint8_t>(id) & 31u] = raw;
  return p::RegisterStatus::kOk;
}

template <typename Msg>
void BusEndpoint::emit(const Msg& m, FrameSink sink, void* ctx) {
  struct Forward {
    FrameSink sink;
    void* ctx;
    std::uint32_t* count;
    void operator()(const p::Frame& f) const {
      ++*count;
      sink(ctx, f);
    }
  };
  std::uint8_t& tid = transfer_id_[(Msg::kId >> 8) & 3u];
  (void)p::send(m, profile_, tid, Forward{sink, ctx, &counters_.tx_frames});
}

void BusEndpoint::on_frame(const p::Frame& f, FrameSink sink, void* ctx) {
  const std::span<const std::uint8_t> in = payload(f);
  p::Error e = p::Error::kOk;
  switch (f.id) {
    case p::HeartbeatHost::kId: {
      p::HeartbeatHost m;
      e = p::decode(in, m);
      break;
    }
    case p::TimeSyncRequest::kId: {
      p::TimeSyncRequest m;
      e = p::decode(in, m);
      break;
    }
    case p::RegisterRead::kId: {
      p::RegisterRead m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        p::RegisterReply r{m.reg, m.seq, p::RegisterStatus::kOk, 0};
        r.status = read(m.reg, &r.value);
        emit(r, sink, ctx);
      }
      break;
    }
    case p::RegisterWrite::kId: {
      p::RegisterWrite m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        p::RegisterReply r{m.reg, m.seq, p::RegisterStatus::kOk, 0};
        r.status = write(m.reg, m.value);
        (void)read(m.reg, &r.value);  // the value now in effect
        emit(r, sink, ctx);
      }
      break;
    }
    case p::IdentityRequest::kId: {
      p::IdentityRequest m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        p::Identity id{};
        id.version_major = p::kProtocolVersionMajor;
        id.version_minor = p::kProtocolVersionMinor;
        id.features = static_cast<std::uint16_t>(kCapabilities & p::feature_bits::kAll);
        id.max_nodes = static_cast<std::uint8_t>(p::kMaxPatchNodes);
        id.max_springs = static_cast<std::uint8_t>(p::kMaxPatchSprings);
        id.max_faces = static_cast<std::uint8_t>(p::kMaxPatchFaces);
        id.max_ring = static_cast<std::uint8_t>(p::kMaxPatchRing);
        id.loop_rate = static_cast<std::uint16_t>(build_.tick_rate_hz);
        id.firmware_version = static_cast<std::uint16_t>(build_.firmware_version >> 8);  // major.minor
        // The protocol has no build-id field yet; the serial slot carries the build id until it does.
        id.serial = build_.build_id;
        emit(id, sink, ctx);
      }
      break;
    }
    default:
      if (p::max_payload_size(f.id) != 0) {
        ++counters_.rx_ignored;
      } else {
        ++counters_.rx_errors;
      }
      return;
  }
  if (e != p::Error::kOk) {
    ++counters_.rx_errors;
    return;
  }
  ++counters_.rx_frames;
  app_.on_host_traffic();
}

void BusEndpoint::on_tick(const TickOutput& o, FrameSink sink, void* ctx) {
  const std::uint32_t faults = app_.fault_flags();
  const bool raised = (faults & ~last_faults_) != 0;
  if (o.heartbeat_due) {
    p::HeartbeatBoard hb{};
    hb.state = static_cast<p::BoardState>(o.heartbeat.state);
    hb.seq = o.heartbeat.sequence;
    hb.faults = protocol_faults(faults);
    hb.uptime = static_cast<std::uint32_t>(static_cast<std::uint64_t>(o.heartbeat.uptime_ticks) * 1000u /
                                           (build_.tick_rate_hz == 0 ? 1u : build_.tick_rate_hz));
    hb.rx_frames = static_cast<std::uint16_t>(counters_.rx_frames);
    hb.tx_frames = static_cast<std::uint16_t>(counters_.tx_frames);
    hb.rx_errors = static_cast<std::uint16_t>(counters_.rx_errors);
    hb.tx_dropped = static_cast<std::uint16_t>(counters_.tx_dropped);
    emit(hb, sink, ctx);
  }
  if (raised || (o.heartbeat_due && faults != 0)) {
    p::Fault fm{};
    fm.faults = protocol_faults(faults);
    fm.raised = protocol_faults(faults & ~last_faults_);
    fm.state = static_cast<p::BoardState>(o.state);
    fm.detail = static_cast<std::uint8_t>(faults & 0xFFu);  // the firmware's own flags
    fm.tick = static_cast<std::uint16_t>(app_.uptime_ticks());
    emit(fm, sink, ctx);
  }
  last_faults_ = faults;
}

}  // namespace hapticsim::fw
