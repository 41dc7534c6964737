// The fast-loop scheduler with the safety layer around a scripted contact engine.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>

#include "app/firmware_app.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;
using fw::State;
using fw::Vec3f;

namespace {

class Scripted final : public fw::ContactEngine {
 public:
  fw::ContactResult step(const fw::ToolState&, float dt) override {
    ++calls;
    last_dt = dt;
    return next;
  }
  fw::ContactResult next{};
  int calls = 0;
  float last_dt = 0.0f;
};

struct Rig {
  Scripted engine;
  fw::FirmwareApp app{engine, fw::BuildInfo{1u, 42u, 10000u}};
  fw::TickOutput run(int ticks, bool host_alive) {
    fw::TickOutput o{};
    for (int i = 0; i < ticks; ++i) {
      if (host_alive) app.on_host_traffic();
      o = app.tick(fw::ToolState{});
    }
    return o;
  }
  void write_f(p::Register r, float v) {
    ASSERT_EQ(app.write_register(r, std::bit_cast<std::uint32_t>(v)), p::RegisterStatus::kOk);
  }
  void write_u(p::Register r, std::uint32_t v) { ASSERT_EQ(app.write_register(r, v), p::RegisterStatus::kOk); }
};

}  // namespace

TEST(FirmwareApp, NoForceBeforeBootAndArm) {
  Rig r;
  r.engine.next = {Vec3f{0, 0, 3.0f}, true, 0.0f};
  EXPECT_EQ(r.run(100, true).force, Vec3f{});
  EXPECT_EQ(r.engine.calls, 0);  // the engine is not run during boot
  r.app.boot(true);
  const fw::TickOutput o = r.run(100, true);
  EXPECT_EQ(o.state, State::kIdle);
  EXPECT_EQ(o.force, Vec3f{});
  EXPECT_NEAR(r.engine.last_dt, 1e-4f, 1e-9f);
}

TEST(FirmwareApp, ContactEdgesDriveTheStateMachine) {
  Rig r;
  r.app.boot(true);
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  EXPECT_EQ(r.run(5, true).state, State::kReady);
  r.engine.next = {Vec3f{0, 0, 1.0f}, true, 0.0f};
  EXPECT_EQ(r.run(1, true).state, State::kInContact);
  r.engine.next = {};
  EXPECT_EQ(r.run(1, true).state, State::kReady);
}

TEST(FirmwareApp, WatchdogTimeoutRampsToZeroInBoundedTimeAndLatches) {
  Rig r;
  r.write_u(p::Register::kWatchdogTimeout, 10);  // 100 ticks
  r.write_u(p::Register::kWatchdogRamp, 5);      // 50 ticks
  r.write_f(p::Register::kSlewLimit, 20000.0f);
  r.app.boot(true);
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  r.engine.next = {Vec3f{0, 2.0f, 0}, true, 0.0f};
  fw::TickOutput o = r.run(200, true);
  ASSERT_EQ(o.state, State::kInContact);
  ASSERT_NEAR(o.force.y, 2.0f, 1e-5f);

  int silent = 0;
  while (o.state == State::kInContact && silent < 1000) {
    o = r.run(1, false);
    ++silent;
  }
  EXPECT_EQ(silent, 100);
  EXPECT_EQ(o.state, State::kTimeout);
  int ramp = 0;
  float prev = o.force.y;
  while (o.force.y > 0.0f && ramp < 1000) {
    o = r.run(1, false);
    EXPECT_LE(o.force.y, prev);
    prev = o.force.y;
    ++ramp;
  }
  EXPECT_LE(ramp, 50);
  // The host comes back, but without an explicit re-arm the force stays off.
  o = r.run(500, true);
  EXPECT_EQ(o.state, State::kTimeout);
  EXPECT_EQ(o.force, Vec3f{});
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  o = r.run(100, true);
  EXPECT_EQ(o.state, State::kInContact);
  EXPECT_NEAR(o.force.y, 2.0f, 1e-5f);
}

TEST(FirmwareApp, NanFromTheEngineFaultsAndCutsOutputs) {
  Rig r;
  r.app.boot(true);
  r.app.command(fw::Command::kArm);
  r.engine.next = {Vec3f{0, 0, 1.0f}, true, 0.0f};
  ASSERT_GT(r.run(300, true).force.z, 0.5f);
  r.engine.next = {Vec3f{std::numeric_limits<float>::quiet_NaN(), 0, 1.0f}, true, 0.0f};
  fw::TickOutput o = r.run(1, true);
  EXPECT_EQ(o.state, State::kFault);
  EXPECT_EQ(o.force, Vec3f{});
  EXPECT_NE(r.app.fault_flags() & p::fault_bits::kNonFinite, 0u);
  // A healthy engine again does not restore force by itself.
  r.engine.next = {Vec3f{0, 0, 1.0f}, true, 0.0f};
  EXPECT_EQ(r.run(100, true).force, Vec3f{});
  EXPECT_FALSE(r.app.command(fw::Command::kArm));
  EXPECT_TRUE(r.app.command(fw::Command::kClearFault));
  EXPECT_EQ(r.app.state(), State::kIdle);
  EXPECT_EQ(r.app.fault_flags(), 0u);
}

TEST(FirmwareApp, StackGuardFaultCannotBeCleared) {
  Rig r;
  r.app.boot(true);
  r.app.raise_fault(p::fault_bits::kStackGuard);
  EXPECT_EQ(r.app.state(), State::kFault);
  EXPECT_FALSE(r.app.command(fw::Command::kClearFault));
  EXPECT_EQ(r.app.state(), State::kFault);
}

TEST(FirmwareApp, FailedBootStaysInFault) {
  Rig r;
  r.app.boot(false);
  EXPECT_EQ(r.app.state(), State::kFault);
  EXPECT_FALSE(r.app.command(fw::Command::kClearFault));
  EXPECT_FALSE(r.app.command(fw::Command::kArm));
}

TEST(FirmwareApp, ExtremeStiffForceIsLimited) {
  Rig r;
  r.write_f(p::Register::kForceLimit, 3.0f);
  r.write_f(p::Register::kSlewLimit, 500.0f);
  r.app.boot(true);
  r.app.command(fw::Command::kArm);
  r.engine.next = {Vec3f{1e30f, -1e30f, 0}, true, 0.0f};
  float prev = 0.0f;
  for (int i = 0; i < 2000; ++i) {
    const fw::TickOutput o = r.run(1, true);
    const float n = hapticsim::core::norm(o.force);
    ASSERT_LE(n, 3.0f + 1e-5f);
    ASSERT_LE(std::fabs(n - prev), 500.0f * 1e-4f + 1e-5f) << i;  // slew 500 N/s
    prev = n;
    ASSERT_LE(std::fabs(o.duty.d[0]), 1.0f);
  }
  EXPECT_NEAR(prev, 3.0f, 1e-4f);
}

TEST(FirmwareApp, ConfigurationIsRefusedWhileDrivingAndAppliedAtTickBoundary) {
  Rig r;
  r.app.boot(true);
  r.app.command(fw::Command::kArm);
  EXPECT_EQ(r.app.write_register(p::Register::kForceLimit, std::bit_cast<std::uint32_t>(1.0f)),
            p::RegisterStatus::kWrongState);
  r.app.command(fw::Command::kDisarm);
  r.write_f(p::Register::kForceLimit, 1.0f);
  const float spec_default = static_cast<float>(p::find_register(p::Register::kForceLimit)->default_value);
  EXPECT_EQ(r.app.output_stage().limits().max_force_n, spec_default);  // not yet: between ticks
  r.run(1, true);
  EXPECT_EQ(r.app.output_stage().limits().max_force_n, 1.0f);
}

TEST(FirmwareApp, CutEventIsOneEdgePerExcursion) {
  if (!fw::kFeatureCutting) GTEST_SKIP() << "cutting is switched off in this build";
  Rig r;
  r.write_f(p::Register::kCutThreshold, 2.0f);
  r.app.boot(true);
  r.app.command(fw::Command::kArm);
  int events = 0;
  const float profile[] = {0.5f, 1.5f, 2.5f, 3.0f, 2.6f, 1.0f, 2.2f, 2.1f, 0.0f};
  for (float p : profile) {
    r.engine.next = {Vec3f{0, 0, p}, true, p};
    events += r.run(1, true).cut_event ? 1 : 0;
  }
  EXPECT_EQ(events, 2);
  EXPECT_EQ(r.app.cut_count(), 2u);
}

TEST(FirmwareApp, HeartbeatCarriesStateAndUptime) {
  Rig r;
  r.write_u(p::Register::kHeartbeatRate, 100);  // every 100 ticks
  r.app.boot(true);
  int beats = 0;
  fw::HeartbeatPayload last{};
  for (int i = 0; i < 1000; ++i) {
    const fw::TickOutput o = r.run(1, true);
    if (o.heartbeat_due) {
      ++beats;
      last = o.heartbeat;
    }
  }
  EXPECT_EQ(beats, 10);
  EXPECT_EQ(last.state, State::kIdle);
  EXPECT_EQ(last.sequence, 9);
  EXPECT_EQ(last.uptime_ticks, 901u);
}

TEST(FirmwareApp, RegistersReportLoopRateAndUptime) {
  Rig r;
  r.app.boot(true);
  r.run(25, true);
  std::uint32_t v = 0;
  ASSERT_EQ(r.app.read_register(p::Register::kLoopRate, &v), p::RegisterStatus::kOk);
  EXPECT_EQ(v, 10000u);
  ASSERT_EQ(r.app.read_register(p::Register::kUptime, &v), p::RegisterStatus::kOk);
  EXPECT_EQ(v, 2u);  // 25 ticks at 10 kHz
  EXPECT_EQ(r.app.write_register(p::Register::kUptime, 0u), p::RegisterStatus::kReadOnly);
}

// Every register the app applies takes effect at the next tick boundary (the rest are the bus endpoint's).
TEST(FirmwareApp, AppliedRegistersTakeEffect) {
  Rig r;
  r.write_f(p::Register::kForceLimit, 2.0f);
  r.write_f(p::Register::kSlewLimit, 300.0f);
  r.write_u(p::Register::kWatchdogTimeout, 30);
  r.write_u(p::Register::kWatchdogRamp, 7);
  r.write_u(p::Register::kHeartbeatRate, 50);
  r.write_f(p::Register::kForceAtFullDutyX, 8.0f);
  r.app.boot(true);
  r.run(1, true);
  EXPECT_EQ(r.app.output_stage().limits().max_force_n, 2.0f);
  EXPECT_EQ(r.app.output_stage().limits().max_slew_n_per_s, 300.0f);
  EXPECT_EQ(r.app.watchdog().timeout_ticks(), 300u);
  EXPECT_EQ(r.app.watchdog().ramp_ticks(), 70u);
  r.app.command(fw::Command::kArm);
  r.engine.next = {Vec3f{1.0f, 0, 0}, true, 0.0f};
  fw::TickOutput o = r.run(400, true);
  EXPECT_NEAR(o.force.x, 1.0f, 1e-5f);
  EXPECT_NEAR(o.duty.d[0], 1.0f / 8.0f, 1e-5f);  // 8 N at full duty
  int beats = 0;
  for (int i = 0; i < 1000; ++i) beats += r.run(1, true).heartbeat_due ? 1 : 0;
  EXPECT_EQ(beats, 5);  // 50 Hz
}
