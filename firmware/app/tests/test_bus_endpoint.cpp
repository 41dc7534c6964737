// The protocol glue: frames in through the generated codec, replies decoded back with the same codec.
#include <gtest/gtest.h>

#include <bit>
#include <limits>
#include <vector>

#include "app/bus_endpoint.hpp"
#include "bus_rig.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;

namespace {

using Rig = fw::testing::BusRig;

std::uint32_t f32(float v) { return std::bit_cast<std::uint32_t>(v); }

}  // namespace

TEST(BusEndpoint, ProtocolDefaultsReachTheFirmware) {
  Rig r;
  for (const p::RegisterInfo& info : p::kRegisters) {
    if (info.id == p::Register::kUptime || info.id == p::Register::kLoopRate) continue;
    const p::RegisterReply rep = r.read(info.id);
    if (info.id == p::Register::kCutThreshold && !fw::kFeatureCutting) {
      EXPECT_EQ(rep.status, p::RegisterStatus::kUnsupportedFeature);
      continue;
    }
    ASSERT_EQ(rep.status, p::RegisterStatus::kOk) << info.name;
    const double got = info.type == p::RegisterType::kF32 ? static_cast<double>(std::bit_cast<float>(rep.value))
                                                          : static_cast<double>(rep.value);
    EXPECT_NEAR(got, info.default_value, 1e-6 * (1.0 + info.default_value)) << info.name;
  }
  r.app.tick(fw::ToolState{});
  EXPECT_NEAR(r.app.output_stage().limits().max_force_n, static_cast<float>(p::find_register(p::Register::kForceLimit)->default_value), 1e-6f);
}

TEST(BusEndpoint, WritesAreCheckedAgainstTheSpecRange) {
  Rig r;
  EXPECT_EQ(r.write(p::Register::kForceLimit, f32(2.5f)).status, p::RegisterStatus::kOk);
  EXPECT_EQ(std::bit_cast<float>(r.read(p::Register::kForceLimit).value), 2.5f);
  EXPECT_EQ(r.write(p::Register::kForceLimit, f32(25.0f)).status, p::RegisterStatus::kOutOfRange);
  EXPECT_EQ(r.write(p::Register::kForceLimit, f32(std::numeric_limits<float>::quiet_NaN())).status,
            p::RegisterStatus::kOutOfRange);
  const p::RegisterReply ro = r.write(p::Register::kLoopRate, 5);
  EXPECT_EQ(ro.status, p::RegisterStatus::kReadOnly);
  EXPECT_EQ(ro.value, 10000u);  // the reply carries the value in effect
  EXPECT_EQ(ro.seq, 7);
}

TEST(BusEndpoint, HeartbeatRateMapsToThePeriod) {
  Rig r;
  ASSERT_EQ(r.write(p::Register::kHeartbeatRate, 50).status, p::RegisterStatus::kOk);
  r.app.tick(fw::ToolState{});
  int beats = 0;
  for (int i = 0; i < 2000; ++i) beats += r.app.tick(fw::ToolState{}).heartbeat_due ? 1 : 0;
  EXPECT_EQ(beats, 10);  // 50 Hz at 10 kHz
  EXPECT_EQ(r.read(p::Register::kHeartbeatRate).value, 50u);
}

TEST(BusEndpoint, FeaturesBeyondTheBuildAreRefused) {
  Rig r;
  EXPECT_EQ(r.write(p::Register::kFeaturesEnabled, fw::kCapabilities).status, p::RegisterStatus::kOk);
  const std::uint32_t missing = p::feature_bits::kAll & ~fw::kCapabilities;
  ASSERT_NE(missing, 0u);
  EXPECT_EQ(r.write(p::Register::kFeaturesEnabled, missing).status, p::RegisterStatus::kUnsupportedFeature);
}

TEST(BusEndpoint, IdentityCarriesCapabilitiesAndBuild) {
  Rig r;
  r.send(p::IdentityRequest{p::kProtocolVersionMajor, p::kProtocolVersionMinor});
  const p::Identity id = r.reply<p::Identity>();
  EXPECT_EQ(id.features, fw::kCapabilities);
  EXPECT_EQ(id.serial, 0xC0FFEE11u);
  EXPECT_EQ(id.loop_rate, 10000u);
  EXPECT_EQ(id.firmware_version, 0x0001u);
  EXPECT_EQ(id.version_major, p::kProtocolVersionMajor);
}

TEST(BusEndpoint, OnlyValidFramesFeedTheWatchdog) {
  Rig r;
  r.app.boot(true);
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  r.app.tick(fw::ToolState{});  // the protocol's default timeout takes effect at a tick boundary
  const std::uint32_t timeout = r.app.watchdog().timeout_ticks();
  const double default_ms = p::find_register(p::Register::kWatchdogTimeout)->default_value;
  ASSERT_EQ(timeout, static_cast<std::uint32_t>(default_ms * 10.0));  // ms at 10 kHz
  // Corrupted frames (bad state enum in heartbeat_host) every tick: the watchdog must still expire.
  p::Frame bad{};
  bad.id = p::HeartbeatHost::kId;
  bad.len = 16;
  bad.fd = true;
  bad.data[0] = 0xEE;
  for (std::uint32_t i = 0; i <= timeout; ++i) {
    r.ep.on_frame(bad, Rig::sink, &r);
    r.app.tick(fw::ToolState{});
  }
  EXPECT_EQ(r.app.state(), fw::State::kTimeout);
  EXPECT_EQ(r.ep.counters().rx_errors, timeout + 1);
  EXPECT_EQ(r.ep.counters().rx_frames, 0u);

  // Valid host heartbeats keep a re-armed board alive.
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  for (std::uint32_t i = 0; i < 3 * timeout; ++i) {
    r.send(p::HeartbeatHost{p::HostState::kRunning, static_cast<std::uint8_t>(i), 0, i, 0, 0, 0, 0});
    r.app.tick(fw::ToolState{});
  }
  EXPECT_EQ(r.app.state(), fw::State::kReady);
}

TEST(BusEndpoint, HeartbeatAndFaultMessages) {
  Rig r;
  r.app.boot(true);
  r.out.clear();
  fw::TickOutput o = r.app.tick(fw::ToolState{});
  ASSERT_TRUE(o.heartbeat_due);
  r.ep.on_tick(o, fw::ToolState{}, Rig::sink, &r);
  const p::HeartbeatBoard hb = r.reply<p::HeartbeatBoard>();
  EXPECT_EQ(hb.state, p::BoardState::kIdle);
  EXPECT_EQ(hb.faults, 0u);

  r.out.clear();
  r.app.raise_fault(p::fault_bits::kNonFinite);
  o = r.app.tick(fw::ToolState{});
  r.ep.on_tick(o, fw::ToolState{}, Rig::sink, &r);
  const p::Fault fm = r.reply<p::Fault>();
  EXPECT_EQ(fm.state, p::BoardState::kFault);
  EXPECT_EQ(fm.raised, p::fault_bits::kNonFinite);
  EXPECT_EQ(fm.detail, 255u);  // no element to name (the spec's "255 if none")
  // Not raised again on the next tick without a heartbeat.
  r.out.clear();
  o = r.app.tick(fw::ToolState{});
  if (!o.heartbeat_due) {
    r.ep.on_tick(o, fw::ToolState{}, Rig::sink, &r);
    for (const p::Frame& f : r.out) EXPECT_NE(f.id, p::Fault::kId);  // (status streams may be due)
  }
}

// The engine's registers reach the engine: technique and stiffness gain at once, refused while driving.
TEST(BusEndpoint, TechniqueRegisterFollowsTheBuild) {
  Rig r;
  for (const auto t : {p::Technique::kStickyNode, p::Technique::kShrinkFace, p::Technique::kPushFace}) {
    const bool built = (fw::kCapabilities & p::technique_feature(t)) != 0;
    EXPECT_EQ(r.write(p::Register::kTechnique, static_cast<std::uint32_t>(t)).status,
              built ? p::RegisterStatus::kOk : p::RegisterStatus::kUnsupportedFeature)
        << p::to_string(t);
  }
  EXPECT_EQ(r.write(p::Register::kTechnique, 3u).status, p::RegisterStatus::kOutOfRange);
  r.app.boot(true);
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  EXPECT_EQ(r.write(p::Register::kTechnique, 0u).status, p::RegisterStatus::kWrongState);
  EXPECT_EQ(r.write(p::Register::kToolStateRate, 100u).status, p::RegisterStatus::kOk);
}
