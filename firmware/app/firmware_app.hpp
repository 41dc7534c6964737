// The fast-loop scheduler and the glue of the safety layer. One FirmwareApp::tick() per timer interrupt
// (10 kHz): re-apply configuration written since the last tick, advance the watchdog, run the contact
// engine, turn contact edges into state events, detect cuts, pass the force through the output stage,
// and decide whether a heartbeat is due. The board supplies the tool state and sends the outputs.
//
// Host commands (arm, disarm, clear fault) and register access arrive between ticks from the bus driver.
// On a single-core MCU they run in the main loop while tick() runs in the timer interrupt, so the board
// must call them with the tick interrupt masked (a few microseconds at most), or from the tick itself.
#pragma once

#include <cstdint>

#include "app/contact_engine.hpp"
#include "app/heartbeat.hpp"
#include "app/host_watchdog.hpp"
#include "app/output_stage.hpp"
#include "app/registers.hpp"
#include "app/state_machine.hpp"

namespace hapticsim::fw {

// Host commands and their results are the protocol's (command_op, command_status); the state-machine event each
// command raises is the spec's (protocol::kCommands).
using Command = protocol::CommandOp;
using CommandStatus = protocol::CommandStatus;
// Latched faults are the protocol's fault_bits.
using FaultBits = std::uint16_t;

struct TickOutput {
  Vec3f force{};           // commanded force (N), finite and limited: after the safety stage, what the hand feels
  Vec3f requested{};       // the technique's force after the cut give, before the safety stage (N); finite
  AxisDuty duty{};         // per-axis PWM duty in [-1, 1]
  bool heartbeat_due = false;
  HeartbeatPayload heartbeat{};
  bool cut_event = false;  // rising edge of the cut-threshold crossing (cutting builds): the cut starts
  bool cut_stop = false;   // the normal force fell below the release fraction of the threshold, or contact ended
  bool cutting = false;    // between cut_event and cut_stop
  std::uint8_t contact_events = 0;  // ContactEventBit from the engine
  int face = -1;           // patch face in contact
  float normal_n = 0.0f;   // normal component of `requested` on the contacted node(s), after the cut scale (N)
  float cut_force_n = 0.0f;  // the same before the cut scale: what the cut threshold is compared with (N)
  core::Vec3<float> contact_point{};  // tool point relative to the patch origin
  // (The tool state the tick ran on is the caller's: BusEndpoint::on_tick takes it next to this, so the tick does
  // not copy 24 bytes into its result that its caller already holds.)
  State state = State::kBoot;
};


class FirmwareApp {
 public:
  FirmwareApp(ContactEngine& engine, const BuildInfo& build);

  // End of start-up: the board's own checks passed (or not).
  void boot(bool self_check_ok);

  TickOutput tick(const ToolState& tool);

  // Any valid frame from the host feeds the watchdog.
  void on_host_traffic() { watchdog_.feed(); }
  // True when the command changed the state.
  bool command(Command c) {
    const State before = sm_.state();
    (void)execute(c);
    return sm_.state() != before;
  }
  // The command with its status, as the bus answers it. Arm while driving is kOk (nothing to do); arm with a
  // latched fault outside fault_bits::kClearedByArm is kFaultsLatched; clear_fault outside `fault` is kWrongState,
  // with a fault_bits::kNeedsReset bit latched kFaultsLatched. Arm clears the kClearedByArm latch; clear_fault never
  // does. disarm is always kOk. Ops without a state-machine event (step: the bus endpoint's) are kUnsupported, an op
  // outside the spec kUnknownCommand.
  CommandStatus execute(Command c);
  // Faults found outside the tick (stack canary, driver errors): latched, outputs cut.
  void raise_fault(FaultBits flags);

  // Register access by protocol id (RegisterFile's checks, with the board's state now); uptime reads the tick
  // count in ms.
  protocol::RegisterStatus read_register(protocol::Register id, std::uint32_t* raw) const;
  protocol::RegisterStatus write_register(protocol::Register id, std::uint32_t raw) {
    return regs_.write(id, raw, sm_.state());
  }
  const RegisterFile& registers() const { return regs_; }

  State state() const { return sm_.state(); }
  FaultBits fault_flags() const { return faults_; }
  const HostWatchdog& watchdog() const { return watchdog_; }
  const OutputStage& output_stage() const { return output_; }
  std::uint32_t uptime_ticks() const { return ticks_; }
  std::uint32_t cut_count() const { return cuts_; }

  // Milliseconds to ticks at the build's tick rate, at least one tick.
  std::uint32_t ms_to_ticks(std::uint32_t ms) const;
  // Board time in ms (the uptime register).
  std::uint32_t uptime_ms() const;

 private:
  void apply_config();
  void handle(Event e);

  ContactEngine& engine_;
  BuildInfo build_;
  float dt_;
  RegisterFile regs_;
  StateMachine sm_{};
  HostWatchdog watchdog_{1, 1};
  OutputStage output_{OutputLimits{}};
  DutyMap duty_{};  // force -> per-axis duty, the calibration's reciprocals (apply_config)
  Heartbeat heartbeat_{1};
  FaultBits faults_ = 0;
  std::uint32_t ticks_ = 0;
  std::uint32_t cuts_ = 0;
  float cut_threshold_n_ = 0.0f;  // the cut_threshold register, as applied at the last tick boundary
  bool cutting_ = false;
};

}  // namespace hapticsim::fw
