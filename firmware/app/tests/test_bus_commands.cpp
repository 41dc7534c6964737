// Protocol 2.0 commands, the latching watchdog as the bus sees it, identity and time sync: the behaviour the
// Python emulator (tools/hapticsim/emulator/device.py) has, so the host cannot tell the two apart.
#include <gtest/gtest.h>

#include <vector>

#include "app/bus_endpoint.hpp"
#include "bus_rig.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;

namespace {

using Rig = fw::testing::BusRig;

}  // namespace

TEST(BusCommands, ArmDisarmAndStatuses) {
  Rig r;
  // Boot: not armable yet.
  EXPECT_EQ(r.command(p::CommandOp::kArm).status, p::CommandStatus::kWrongState);
  r.app.boot(true);
  p::CommandReply rep = r.command(p::CommandOp::kArm);
  EXPECT_EQ(rep.status, p::CommandStatus::kOk);
  EXPECT_EQ(rep.state, p::BoardState::kReady);
  EXPECT_EQ(r.command(p::CommandOp::kArm).status, p::CommandStatus::kOk);  // already driving: nothing to do
  EXPECT_EQ(r.command(p::CommandOp::kClearFault).status, p::CommandStatus::kWrongState);
  rep = r.command(p::CommandOp::kDisarm);
  EXPECT_EQ(rep.status, p::CommandStatus::kOk);
  EXPECT_EQ(rep.state, p::BoardState::kIdle);
  EXPECT_EQ(r.command(static_cast<p::CommandOp>(77)).status, p::CommandStatus::kUnknownCommand);
}

TEST(BusCommands, FaultNeedsClearBeforeArm) {
  Rig r;
  r.app.boot(true);
  r.app.raise_fault(p::fault_bits::kNonFinite);
  p::CommandReply rep = r.command(p::CommandOp::kArm);
  EXPECT_EQ(rep.status, p::CommandStatus::kFaultsLatched);
  EXPECT_EQ(rep.faults, p::fault_bits::kNonFinite);
  rep = r.command(p::CommandOp::kClearFault);
  EXPECT_EQ(rep.status, p::CommandStatus::kOk);
  EXPECT_EQ(rep.state, p::BoardState::kIdle);
  EXPECT_EQ(rep.faults, 0u);
  EXPECT_EQ(r.command(p::CommandOp::kArm).state, p::BoardState::kReady);
}

TEST(BusCommands, StackGuardCannotBeClearedOverTheBus) {
  Rig r;
  r.app.boot(true);
  r.app.raise_fault(p::fault_bits::kStackGuard);
  EXPECT_EQ(r.command(p::CommandOp::kClearFault).status, p::CommandStatus::kFaultsLatched);
  EXPECT_EQ(r.app.state(), fw::State::kFault);
}

TEST(BusCommands, IdentityRequestDoesNotFeedTheWatchdog) {
  Rig r;
  r.app.boot(true);
  ASSERT_EQ(r.command(p::CommandOp::kArm).status, p::CommandStatus::kOk);
  r.tick();
  const std::uint32_t timeout = r.app.watchdog().timeout_ticks();
  for (std::uint32_t i = 0; i <= timeout; ++i) {
    r.send(p::IdentityRequest{p::kProtocolVersionMajor, p::kProtocolVersionMinor});
    r.tick();
  }
  EXPECT_EQ(r.app.state(), fw::State::kTimeout);
}

TEST(BusCommands, WatchdogLatchesUntilExplicitArm) {
  Rig r;
  r.app.boot(true);
  ASSERT_EQ(r.command(p::CommandOp::kArm).status, p::CommandStatus::kOk);
  r.tick();
  const std::uint32_t timeout = r.app.watchdog().timeout_ticks();
  r.out.clear();
  r.tick(static_cast<int>(timeout) + 1);
  ASSERT_EQ(r.app.state(), fw::State::kTimeout);
  p::Fault fm{};
  ASSERT_EQ(r.find(&fm), 1);  // sent once, when it expired
  EXPECT_EQ(fm.raised, p::fault_bits::kWatchdogExpired);
  EXPECT_EQ(fm.state, p::BoardState::kTimeout);

  // The host comes back: heartbeats `running`, a new handshake, clear_fault - none of them re-arms.
  for (int i = 0; i < 50; ++i) {
    r.send(p::HeartbeatHost{p::HostState::kRunning, static_cast<std::uint8_t>(i), 0, 0, 0, 0, 0, 0});
    r.tick();
  }
  r.send(p::IdentityRequest{p::kProtocolVersionMajor, p::kProtocolVersionMinor});
  EXPECT_EQ(r.command(p::CommandOp::kClearFault).status, p::CommandStatus::kWrongState);
  EXPECT_EQ(r.app.state(), fw::State::kTimeout);
  r.tick(static_cast<int>(r.app.watchdog().ramp_ticks()));  // the ramp is bounded: zero after ramp_ticks
  EXPECT_EQ(r.app.watchdog().enable(), 0.0f);
  // A disarm to idle keeps the latch: heartbeat `running` must not arm an idle board with it.
  EXPECT_EQ(r.command(p::CommandOp::kDisarm).faults, p::fault_bits::kWatchdogExpired);
  r.send(p::HeartbeatHost{p::HostState::kRunning, 1, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(r.app.state(), fw::State::kIdle);

  const p::CommandReply rep = r.command(p::CommandOp::kArm);
  EXPECT_EQ(rep.status, p::CommandStatus::kOk);
  EXPECT_EQ(rep.state, p::BoardState::kReady);
  EXPECT_EQ(rep.faults, 0u);
}

TEST(BusCommands, HeartbeatRunningArmsACleanIdleBoard) {
  Rig r;
  r.app.boot(true);
  r.send(p::HeartbeatHost{p::HostState::kRunning, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(r.app.state(), fw::State::kReady);
  r.send(p::HeartbeatHost{p::HostState::kPaused, 1, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(r.app.state(), fw::State::kIdle);
}

TEST(BusCommands, IdentityClearsFaultsButNotTheWatchdog) {
  Rig r;
  r.app.boot(true);
  r.app.raise_fault(p::fault_bits::kNonFinite);
  r.send(p::IdentityRequest{p::kProtocolVersionMajor, p::kProtocolVersionMinor});
  EXPECT_EQ(r.app.state(), fw::State::kIdle);
  EXPECT_EQ(r.app.fault_flags(), 0u);
}

TEST(BusCommands, StepIsRefusedOnARealTimeBoard) {
  Rig r;
  r.app.boot(true);
  EXPECT_EQ(r.command(p::CommandOp::kStep, 10).status, p::CommandStatus::kUnsupported);
}

TEST(BusCommands, LockStepAnswersAfterTheLastTick) {
  Rig r;
  r.ep.set_lockstep(true);
  r.app.boot(true);
  r.out.clear();
  r.send(p::Command{p::CommandOp::kStep, 42, 25});
  EXPECT_EQ(r.ep.steps_pending(), 25u);
  p::CommandReply rep{};
  EXPECT_EQ(r.find(&rep), 0);  // not yet
  const std::uint32_t t0 = r.app.uptime_ticks();
  while (r.ep.steps_pending() > 0) r.tick();
  ASSERT_EQ(r.find(&rep), 1);
  EXPECT_EQ(rep.seq, 42u);
  EXPECT_EQ(rep.status, p::CommandStatus::kOk);
  EXPECT_EQ(rep.tick, t0 + 25u);
  EXPECT_EQ(r.command(p::CommandOp::kStep, 0).status, p::CommandStatus::kBadArgument);
  EXPECT_EQ(r.command(p::CommandOp::kStep, 70000).status, p::CommandStatus::kBadArgument);
}

TEST(BusCommands, TimeSyncEchoesAndStampsTheTick) {
  Rig r;
  r.app.boot(true);
  r.tick(37);
  r.out.clear();
  r.send(p::TimeSyncRequest{0x0123456789ABCDEFull});
  p::TimeSyncReply rep{};
  ASSERT_EQ(r.find(&rep), 1);
  EXPECT_EQ(rep.host_time, 0x0123456789ABCDEFull);
  EXPECT_EQ(rep.board_tick, 37u);
}
