#include "app/firmware_app.hpp"

namespace hapticsim::fw {

namespace p = hapticsim::protocol;

FirmwareApp::FirmwareApp(ContactEngine& engine, const BuildInfo& build)
    : engine_(engine),
      build_(build),
      dt_(1.0f / static_cast<float>(build.tick_rate_hz == 0 ? 1u : build.tick_rate_hz)),
      regs_(build) {
  apply_config();
}

std::uint32_t FirmwareApp::ms_to_ticks(std::uint32_t ms) const {
  const std::uint64_t t = static_cast<std::uint64_t>(ms) * build_.tick_rate_hz / 1000u;
  return t == 0 ? 1u : static_cast<std::uint32_t>(t);
}

std::uint32_t FirmwareApp::uptime_ms() const {
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(ticks_) * 1000u /
                                    (build_.tick_rate_hz == 0 ? 1u : build_.tick_rate_hz));
}

p::RegisterStatus FirmwareApp::read_register(p::Register id, std::uint32_t* raw) const {
  const p::RegisterStatus st = regs_.read(id, raw);
  if (st == p::RegisterStatus::kOk && id == p::Register::kUptime) *raw = uptime_ms();
  return st;
}

void FirmwareApp::apply_config() {
  output_.configure(OutputLimits{regs_.f32<p::Register::kForceLimit>(), regs_.f32<p::Register::kSlewLimit>(), dt_});
  watchdog_.configure(ms_to_ticks(regs_.u32<p::Register::kWatchdogTimeout>()),
                      ms_to_ticks(regs_.u32<p::Register::kWatchdogRamp>()));
  // The spec's range (>= 1 Hz) keeps the division defined; the period rounds to the nearest tick.
  const std::uint32_t rate = regs_.u32<p::Register::kHeartbeatRate>();
  heartbeat_.set_period((build_.tick_rate_hz + rate / 2u) / (rate == 0 ? 1u : rate));
  const float full_duty[3] = {regs_.f32<p::Register::kForceAtFullDutyX>(), regs_.f32<p::Register::kForceAtFullDutyY>(),
                              regs_.f32<p::Register::kForceAtFullDutyZ>()};
  duty_.configure(full_duty);
  cut_threshold_n_ = regs_.f32<p::Register::kCutThreshold>();
}

void FirmwareApp::handle(Event e) {
  sm_.handle(e);
  switch (sm_.state()) {
    case State::kFault: output_.trip(); [[fallthrough]];
    case State::kBoot:
    case State::kIdle: watchdog_.disarm(); break;
    case State::kReady:
    case State::kInContact:
    case State::kTimeout: break;
  }
}

void FirmwareApp::boot(bool self_check_ok) {
  if (!self_check_ok) faults_ = static_cast<FaultBits>(faults_ | p::fault_bits::kSelfTest);
  handle(self_check_ok ? Event::kBootOk : Event::kBootFailed);
}

CommandStatus FirmwareApp::execute(Command c) {
  const p::CommandInfo* info = p::find_command(c);
  if (info == nullptr) return CommandStatus::kUnknownCommand;
  if (!info->has_event) return CommandStatus::kUnsupported;
  switch (info->event) {
    case Event::kArm:
      if ((faults_ & ~p::fault_bits::kClearedByArm) != 0) return CommandStatus::kFaultsLatched;
      if (drives_outputs(sm_.state())) return CommandStatus::kOk;
      handle(info->event);
      if (!drives_outputs(sm_.state())) return CommandStatus::kWrongState;
      // The only way out of the watchdog latch.
      faults_ = static_cast<FaultBits>(faults_ & ~p::fault_bits::kClearedByArm);
      watchdog_.arm();
      return CommandStatus::kOk;
    case Event::kClearFault:
      if (sm_.state() != State::kFault) return CommandStatus::kWrongState;
      if ((faults_ & p::fault_bits::kNeedsReset) != 0) return CommandStatus::kFaultsLatched;
      faults_ = static_cast<FaultBits>(faults_ & p::fault_bits::kClearedByArm);
      handle(info->event);
      return CommandStatus::kOk;
    default: handle(info->event); return CommandStatus::kOk;  // disarm
  }
}

void FirmwareApp::raise_fault(FaultBits flags) {
  faults_ = static_cast<FaultBits>(faults_ | flags);
  handle(Event::kFault);
}

TickOutput FirmwareApp::tick(const ToolState& tool) {
  ++ticks_;
  // Configuration changes take effect at a tick boundary only, never half-way through a tick.
  if (regs_.take_dirty()) apply_config();

  if (watchdog_.tick()) {
    faults_ = static_cast<FaultBits>(faults_ | p::fault_bits::kWatchdogExpired);
    handle(Event::kWatchdogExpired);
  }

  // The state is read once and re-read only after handle()/raise_fault(), the only things on this path that
  // change it.
  State s = sm_.state();
  // Constructed in place by the engine (no zero-filled temporary to overwrite: a 44-byte memset per tick).
  const ContactResult contact = (s != State::kBoot && s != State::kFault) ? engine_.step(tool, dt_) : no_contact();

  // (One of the two at most: contact_begin leaves kReady for kInContact only when in contact.)
  if (contact.in_contact && s == State::kReady) {
    handle(Event::kContactBegin);
    s = sm_.state();
  } else if (!contact.in_contact && s == State::kInContact) {
    handle(Event::kContactEnd);
    s = sm_.state();
  }

  Vec3f requested = contact.force;
  float normal = contact.cut_force_n;
  bool cut_event = false;
  bool cut_stop = false;
  if constexpr (kFeatureCutting) {
    // [0112]: the cut starts when the normal force passes the threshold (the patch's own, else the register's);
    // [0117]: it stops when the force falls below cut_release of it (1: the threshold itself) or when contact
    // ends. While cutting, the feedback gives ([0112]: cut_keep of it is rendered). Both are the patch material's.
    const float thr = contact.patch_cut_threshold_n > 0.0f   ? contact.patch_cut_threshold_n
                      : contact.patch_cut_threshold_n < 0.0f ? 0.0f  // a patch without cutting
                                                             : cut_threshold_n_;
    const bool touching = s == State::kInContact;
    if (!cutting_ && touching && thr > 0.0f && contact.cut_force_n > thr) {
      cutting_ = true;
      cut_event = true;
      ++cuts_;
    } else if (cutting_ && (!touching || contact.cut_force_n < contact.cut_release * thr)) {
      cutting_ = false;
      cut_stop = true;
    }
    if (cutting_) {
      requested = requested * contact.cut_keep;
      normal *= contact.cut_keep;
    }
  }

  const bool driving = s != State::kFault;
  const OutputResult r = output_.step(requested, driving ? watchdog_.enable() : 0.0f);
  if (r.rejected_non_finite) {
    raise_fault(p::fault_bits::kNonFinite);
    s = sm_.state();
  }
  const Vec3f force = s == State::kFault ? Vec3f{} : r.force;
  if (r.rejected_non_finite) {
    requested = Vec3f{};
    normal = 0.0f;
  }

  const bool heartbeat_due = heartbeat_.tick();
  // Every member given, in declaration order: a TickOutput filled in after its default construction is
  // zero-filled by a memset call first; the heartbeat payload
  // too is built in place rather than as a local copied in.
  return TickOutput{force,
                    requested,
                    duty_.map_finite(force),  // finite: the output stage's final guard, or the fault zero
                    heartbeat_due,
                    heartbeat_due ? heartbeat_.make(s, static_cast<std::uint8_t>(watchdog_.status()), faults_, ticks_)
                                  : HeartbeatPayload{},
                    cut_event,
                    cut_stop,
                    cutting_,
                    contact.events,
                    contact.face,
                    normal,
                    contact.cut_force_n,
                    contact.point,
                    s};
}

}  // namespace hapticsim::fw
