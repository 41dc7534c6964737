// The firmware's register behaviour for every register of the spec (protocol/spec/messages.yaml, generated
// kRegisters): the default on read, writes at and beyond the range, writes in every board state, the features a
// register or a value needs, and the order of the checks. Driven from the table, so a register added to the spec
// is tested without touching this file; tools/tests/test_emulator_registers.py holds the emulator to the same.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "app/registers.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;
using p::RegisterStatus;

namespace {

constexpr fw::BuildInfo kBuild{0x000102u, 0xdeadbeefu, 8000u};
constexpr std::uint16_t kEverything = p::feature_bits::kAll;

std::uint32_t f(float v) { return std::bit_cast<std::uint32_t>(v); }

// A state in which the register is writable (the first one), or kBoot for a read-only one.
fw::State writable_state(const p::RegisterInfo& info) {
  for (std::size_t s = 0; s < p::kBoardStateCount; ++s) {
    if ((info.writable_states & p::state_bit(static_cast<fw::State>(s))) != 0) return static_cast<fw::State>(s);
  }
  return fw::State::kBoot;
}

std::uint32_t read_ok(const fw::RegisterFile& r, p::Register id) {
  std::uint32_t v = 0xA5A5A5A5u;
  EXPECT_EQ(r.read(id, &v), RegisterStatus::kOk) << p::to_string(id);
  return v;
}

}  // namespace

TEST(Registers, EveryRegisterReadsItsSpecDefault) {
  const fw::RegisterFile r(kBuild, kEverything);
  for (const p::RegisterInfo& info : p::kRegisters) {
    const std::uint32_t want = info.id == p::Register::kLoopRate ? kBuild.tick_rate_hz : info.default_raw;
    EXPECT_EQ(read_ok(r, info.id), want) << info.name;
  }
}

TEST(Registers, EveryWritableRegisterTakesItsBoundsAndRefusesBeyond) {
  for (const p::RegisterInfo& info : p::kRegisters) {
    if (!info.writable) continue;
    fw::RegisterFile r(kBuild, kEverything);
    const fw::State s = writable_state(info);
    for (std::uint32_t v : {info.min_raw, info.max_raw, info.default_raw}) {
      EXPECT_EQ(r.write(info.id, v, s), RegisterStatus::kOk) << info.name << " = " << v;
      EXPECT_EQ(read_ok(r, info.id), v) << info.name;
    }
    (void)r.take_dirty();
    std::uint32_t beyond[4] = {};
    int n = 0;
    if (info.type == p::RegisterType::kU32) {
      if (info.min_raw > 0u) beyond[n++] = info.min_raw - 1u;
      if (info.max_raw < 0xFFFFFFFFu) beyond[n++] = info.max_raw + 1u;
    } else {
      const float lo = std::bit_cast<float>(info.min_raw);
      const float hi = std::bit_cast<float>(info.max_raw);
      beyond[n++] = f(std::nextafter(lo, -std::numeric_limits<float>::infinity()));
      beyond[n++] = f(std::nextafter(hi, std::numeric_limits<float>::infinity()));
      beyond[n++] = f(std::numeric_limits<float>::quiet_NaN());
      beyond[n++] = f(std::numeric_limits<float>::infinity());
    }
    ASSERT_GT(n, 0) << info.name << ": a register whose range is everything";
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(r.write(info.id, beyond[k], s), RegisterStatus::kOutOfRange) << info.name << " = " << beyond[k];
      EXPECT_EQ(read_ok(r, info.id), info.default_raw) << info.name << ": a refused write changed the value";
    }
    EXPECT_FALSE(r.take_dirty()) << info.name << ": a refused write marked the configuration changed";
  }
}

TEST(Registers, EveryRegisterIsWritableInExactlyItsSpecStates) {
  for (const p::RegisterInfo& info : p::kRegisters) {
    for (std::size_t s = 0; s < p::kBoardStateCount; ++s) {
      fw::RegisterFile r(kBuild, kEverything);
      const auto state = static_cast<fw::State>(s);
      // A value other than the default, so an accepted write is visible.
      const std::uint32_t v = info.default_raw == info.max_raw ? info.min_raw : info.max_raw;
      const RegisterStatus want = !info.writable                                       ? RegisterStatus::kReadOnly
                                  : (info.writable_states & p::state_bit(state)) != 0 ? RegisterStatus::kOk
                                                                                       : RegisterStatus::kWrongState;
      EXPECT_EQ(r.write(info.id, v, state), want) << info.name << " in " << p::to_string(state);
      const std::uint32_t now = read_ok(r, info.id);
      if (want == RegisterStatus::kOk) {
        EXPECT_EQ(now, v) << info.name;
      } else if (info.id != p::Register::kLoopRate) {
        EXPECT_EQ(now, info.default_raw) << info.name << " in " << p::to_string(state);
      }
    }
  }
}

TEST(Registers, ForceShapingRegistersWaitForAStateWithoutForce) {
  // The safety reading of the spec's writable states: nothing but the stream rates changes while driving.
  for (const p::RegisterInfo& info : p::kRegisters) {
    const bool stream = info.id == p::Register::kToolStateRate || info.id == p::Register::kPatchStateRate ||
                        info.id == p::Register::kForceReportRate || info.id == p::Register::kNodesPerUpdate;
    EXPECT_EQ((info.writable_states & p::kDrivingStates) != 0, stream) << info.name;
  }
}

TEST(Registers, UnknownIdsAreAnsweredUnknown) {
  fw::RegisterFile r(kBuild, kEverything);
  for (unsigned id = 0; id < 256; ++id) {
    const auto reg = static_cast<p::Register>(id);
    if (p::find_register(reg) != nullptr) continue;
    std::uint32_t v = 123;
    EXPECT_EQ(r.read(reg, &v), RegisterStatus::kUnknownRegister) << id;
    EXPECT_EQ(v, 123u);
    EXPECT_EQ(r.write(reg, 0, fw::State::kIdle), RegisterStatus::kUnknownRegister) << id;
  }
}

TEST(Registers, FeaturesTheBoardLacksAreUnsupported) {
  const std::uint16_t sticky_only = p::feature_bits::kStickyNode;
  fw::RegisterFile r(kBuild, sticky_only);
  for (const p::RegisterInfo& info : p::kRegisters) {
    if ((info.feature & ~sticky_only) == 0) continue;
    std::uint32_t v = 0;
    EXPECT_EQ(r.read(info.id, &v), RegisterStatus::kUnsupportedFeature) << info.name;
    EXPECT_EQ(r.write(info.id, info.default_raw, writable_state(info)), RegisterStatus::kUnsupportedFeature)
        << info.name;
  }
  const fw::State idle = fw::State::kIdle;
  EXPECT_EQ(r.write(p::Register::kTechnique, static_cast<std::uint32_t>(p::Technique::kShrinkFace), idle),
            RegisterStatus::kUnsupportedFeature);
  EXPECT_EQ(r.write(p::Register::kTechnique, static_cast<std::uint32_t>(p::Technique::kPushFace), idle),
            RegisterStatus::kUnsupportedFeature);
  EXPECT_EQ(r.write(p::Register::kTechnique, static_cast<std::uint32_t>(p::Technique::kStickyNode), idle),
            RegisterStatus::kOk);
  EXPECT_EQ(r.write(p::Register::kFeaturesEnabled, p::feature_bits::kStickyNode | p::feature_bits::kCutting, idle),
            RegisterStatus::kUnsupportedFeature);
  EXPECT_EQ(r.write(p::Register::kFeaturesEnabled, p::feature_bits::kStickyNode, idle), RegisterStatus::kOk);
  EXPECT_EQ(read_ok(r, p::Register::kTechnique), 0u);
}

TEST(Registers, ChecksRunInTheSpecOrder) {
  // read_only before out_of_range, out_of_range before unsupported_feature, that before wrong_state.
  fw::RegisterFile r(kBuild, p::feature_bits::kStickyNode);
  const fw::State driving = fw::State::kReady;
  EXPECT_EQ(r.write(p::Register::kLoopRate, 0xFFFFFFFFu, driving), RegisterStatus::kReadOnly);
  EXPECT_EQ(r.write(p::Register::kTechnique, 7u, driving), RegisterStatus::kOutOfRange);
  EXPECT_EQ(r.write(p::Register::kCutThreshold, f(-1.0f), driving), RegisterStatus::kOutOfRange);
  EXPECT_EQ(r.write(p::Register::kCutThreshold, f(1.0f), driving), RegisterStatus::kUnsupportedFeature);
  EXPECT_EQ(r.write(p::Register::kTechnique, 2u, driving), RegisterStatus::kUnsupportedFeature);
  EXPECT_EQ(r.write(p::Register::kForceLimit, f(1.0f), driving), RegisterStatus::kWrongState);
}

TEST(Registers, TypedGettersReadTheStore) {
  fw::RegisterFile r(kBuild, kEverything);
  ASSERT_EQ(r.write(p::Register::kForceLimit, f(2.5f), fw::State::kIdle), RegisterStatus::kOk);
  ASSERT_EQ(r.write(p::Register::kWatchdogTimeout, 321u, fw::State::kIdle), RegisterStatus::kOk);
  EXPECT_EQ(r.f32<p::Register::kForceLimit>(), 2.5f);
  EXPECT_EQ(r.u32<p::Register::kWatchdogTimeout>(), 321u);
  EXPECT_EQ(r.u32<p::Register::kLoopRate>(), kBuild.tick_rate_hz);
  r.set_readonly(p::Register::kUptime, 77u);
  EXPECT_EQ(read_ok(r, p::Register::kUptime), 77u);
  EXPECT_TRUE(r.take_dirty());
  EXPECT_FALSE(r.take_dirty());
}

TEST(Registers, TheImageReportsItsBuiltFeatures) {
  const fw::RegisterFile r(kBuild);
  EXPECT_EQ(r.built_features(), fw::kCapabilities);
  EXPECT_NE(fw::kCapabilities & p::feature_bits::kStickyNode, 0u);
  EXPECT_EQ((fw::kCapabilities & p::feature_bits::kCutting) != 0, fw::kFeatureCutting);
  // The reported bits are the compiled FeatureSet in the spec's layout: each feature its own bit, sticky node always.
  static_assert(fw::capabilities_of(hapticsim::core::FeatureSet{false, false, false, false, false}) ==
                p::feature_bits::kStickyNode);
  static_assert(fw::capabilities_of(hapticsim::core::FeatureSet{true, false, false, false, false}) ==
                (p::feature_bits::kStickyNode | p::feature_bits::kCutting));
  static_assert(fw::capabilities_of(hapticsim::core::FeatureSet{false, true, true, false, false}) ==
                (p::feature_bits::kStickyNode | p::feature_bits::kPushFace | p::feature_bits::kShrinkFace));
  static_assert(fw::capabilities_of(hapticsim::core::kAllFeatures) ==
                (p::feature_bits::kStickyNode | p::feature_bits::kShrinkFace | p::feature_bits::kPushFace |
                 p::feature_bits::kCutting | p::feature_bits::kFriction | p::feature_bits::kSecondTool));
  std::uint32_t v = 0;
  EXPECT_EQ(r.read(p::Register::kCutThreshold, &v) == RegisterStatus::kOk, fw::kFeatureCutting);
}
