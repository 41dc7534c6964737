#include "app/firmware_app.hpp"

namespace hapticsim::fw {

FirmwareApp::FirmwareApp(ContactEngine& engine, const BuildInfo& build)
    : engine_(engine),
      build_(build),
      dt_(1.0f / static_cast<float>(build.tick_rate_hz == 0 ? 1u : build.tick_rate_hz)),
      regs_(build) {
  apply_config();
  regs_.set_live(sm_.state(), faults_);
}

std::uint32_t FirmwareApp::ms_to_ticks(std::uint32_t ms) const {
  const std::uint64_t t = static_cast<std::uint64_t>(ms) * build_.tick_rate_hz / 1000u;
  return t == 0 ? 1u : static_cast<std::uint32_t>(t);
}

void FirmwareApp::apply_config() {
  const AppConfig& c = regs_.config();
  output_.configure(OutputLimits{c.force_limit_n, c.slew_n_per_s, dt_});
  watchdog_.configure(ms_to_ticks(c.watchdog_timeout_ms), ms_to_ticks(c.watchdog_ramp_ms));
  heartbeat_.set_period(ms_to_ticks(c.heartbeat_period_ms));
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
  regs_.set_live(sm_.state(), faults_);
}

void FirmwareApp::boot(bool self_check_ok) {
  if (!self_check_ok) faults_ |= kFaultSelfTest;
  handle(self_check_ok ? Event::kBootOk : Event::kBootFailed);
}

bool FirmwareApp::command(Command c) {
  const State before = sm_.state();
  switch (c) {
    case Command::kArm:
      handle(Event::kArm);
      if (sm_.state() == State::kReady) watchdog_.arm();
      break;
    case Command::kDisarm: handle(Event::kDisarm); break;
    case Command::kClearFault:
      if ((faults_ & kNonClearableFaults) != 0) return false;
      if (sm_.state() != State::kFault) return false;
      faults_ = 0;
      handle(Event::kClearFault);
      break;
  }
  return sm_.state() != before;
}

void FirmwareApp::raise_fault(std::uint32_t flags) {
  faults_ |= flags;
  handle(Event::kFault);
}

TickOutput FirmwareApp::tick(const ToolState& tool) {
  TickOutput out;
  ++ticks_;
  // Configuration changes take effect at a tick boundary only, never half-way through a tick.
  if (regs_.take_dirty()) apply_config();

  if (watchdog_.tick()) handle(Event::kWatchdogExpired);

  ContactResult contact{};
  const State s = sm_.state();
  if (s != State::kBoot && s != State::kFault) contact = engine_.step(tool, dt_);

  if (contact.in_contact && sm_.state() == State::kReady) handle(Event::kContactBegin);
  if (!contact.in_contact && sm_.state() == State::kInContact) handle(Event::kContactEnd);

  if constexpr (kFeatureCutting) {
    // The crossing is an edge: one cut event per excursion above the threshold ([0112]).
    const bool above = contact.cut_force_n > regs_.config().cut_threshold_n;
    out.cut_event = above && !above_cut_ && sm_.state() == State::kInContact;
    if (out.cut_event) ++cuts_;
    above_cut_ = above;
  }

  const bool driving = sm_.state() != State::kFault;
  const OutputResult r = output_.step(contact.force, driving ? watchdog_.enable() : 0.0f);
  if (r.rejected_non_finite) raise_fault(kFaultNonFiniteForce);
  out.force = sm_.state() == State::kFault ? Vec3f{} : r.force;
  out.duty = force_to_duty(out.force, regs_.config().force_at_full_duty_n);

  out.heartbeat_due = heartbeat_.tick();
  if (out.heartbeat_due) {
    out.heartbeat = heartbeat_.make(sm_.state(), static_cast<std::uint8_t>(watchdog_.status()), faults_, ticks_);
  }
  out.state = sm_.state();
  return out;
}

}  // namespace hapticsim::fw
