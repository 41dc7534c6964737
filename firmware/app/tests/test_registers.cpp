// Register access: validation of every write, read-only identity, no partial effect on rejection.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "app/registers.hpp"

namespace fw = hapticsim::fw;
using fw::Reg;
using fw::RegStatus;

namespace {
std::uint16_t id(Reg r) { return static_cast<std::uint16_t>(r); }
std::uint32_t f(float v) { return std::bit_cast<std::uint32_t>(v); }
fw::RegisterFile make() { return fw::RegisterFile(fw::BuildInfo{0x000102u, 0xdeadbeefu, 10000u}); }
}  // namespace

TEST(Registers, TableIdsAndNamesAreUnique) {
  std::size_t n = 0;
  const fw::RegInfo* t = fw::RegisterFile::table(&n);
  ASSERT_GT(n, 10u);
  std::set<std::uint16_t> ids;
  std::set<std::string> names;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_TRUE(ids.insert(static_cast<std::uint16_t>(t[i].id)).second) << t[i].name;
    EXPECT_TRUE(names.insert(t[i].name).second) << t[i].name;
    if (t[i].writable) {
      EXPECT_LE(t[i].min, t[i].max) << t[i].name;
    }
  }
}

TEST(Registers, IdentityIsReadOnlyAndReadable) {
  fw::RegisterFile r = make();
  std::uint32_t v = 0;
  ASSERT_EQ(r.read(id(Reg::kBuildId), &v), RegStatus::kOk);
  EXPECT_EQ(v, 0xdeadbeefu);
  ASSERT_EQ(r.read(id(Reg::kCapabilityBits), &v), RegStatus::kOk);
  EXPECT_EQ(v, fw::kCapabilities);
  EXPECT_NE(v & fw::kCapStickyNode, 0u);
  for (Reg ro : {Reg::kFirmwareVersion, Reg::kBuildId, Reg::kCapabilityBits, Reg::kTickRateHz, Reg::kState,
                 Reg::kFaultFlags}) {
    EXPECT_EQ(r.write(id(ro), 1u, false), RegStatus::kReadOnly);
  }
}

TEST(Registers, UnknownIdsAreRejected) {
  fw::RegisterFile r = make();
  std::uint32_t v = 123;
  EXPECT_EQ(r.read(0x7777, &v), RegStatus::kUnknownRegister);
  EXPECT_EQ(v, 123u);
  EXPECT_EQ(r.write(0x7777, 0, false), RegStatus::kUnknownRegister);
}

TEST(Registers, FloatWritesAreRangeAndFiniteChecked) {
  fw::RegisterFile r = make();
  (void)r.take_dirty();
  const std::uint16_t lim = id(Reg::kForceLimitN);
  EXPECT_EQ(r.write(lim, f(std::numeric_limits<float>::quiet_NaN()), false), RegStatus::kNotFinite);
  EXPECT_EQ(r.write(lim, f(std::numeric_limits<float>::infinity()), false), RegStatus::kNotFinite);
  EXPECT_EQ(r.write(lim, f(-0.5f), false), RegStatus::kOutOfRange);
  EXPECT_EQ(r.write(lim, f(20.001f), false), RegStatus::kOutOfRange);
  EXPECT_FALSE(r.take_dirty());  // nothing was applied
  EXPECT_EQ(r.config().force_limit_n, 5.0f);
  EXPECT_EQ(r.write(lim, f(2.5f), false), RegStatus::kOk);
  EXPECT_TRUE(r.take_dirty());
  EXPECT_FALSE(r.take_dirty());
  std::uint32_t v = 0;
  ASSERT_EQ(r.read(lim, &v), RegStatus::kOk);
  EXPECT_EQ(std::bit_cast<float>(v), 2.5f);
}

TEST(Registers, IntegerWritesAreRangeChecked) {
  fw::RegisterFile r = make();
  const std::uint16_t wd = id(Reg::kWatchdogTimeoutMs);
  EXPECT_EQ(r.write(wd, 0u, false), RegStatus::kOutOfRange);  // a watchdog cannot be switched off
  EXPECT_EQ(r.write(wd, 10001u, false), RegStatus::kOutOfRange);
  EXPECT_EQ(r.write(wd, 0xffffffffu, false), RegStatus::kOutOfRange);
  EXPECT_EQ(r.write(wd, 1u, false), RegStatus::kOk);
  EXPECT_EQ(r.config().watchdog_timeout_ms, 1u);
}

TEST(Registers, ConfigurationIsBusyWhileDriving) {
  fw::RegisterFile r = make();
  EXPECT_EQ(r.write(id(Reg::kForceLimitN), f(1.0f), true), RegStatus::kBusy);
  EXPECT_EQ(r.config().force_limit_n, 5.0f);
}

TEST(Registers, CutThresholdExistsOnlyInCuttingBuilds) {
  fw::RegisterFile r = make();
  std::uint32_t v = 0;
  EXPECT_EQ(r.read(id(Reg::kCutThresholdN), &v) == RegStatus::kOk, fw::kFeatureCutting);
  EXPECT_EQ((fw::kCapabilities & fw::kCapCutting) != 0, fw::kFeatureCutting);
}

TEST(Registers, StatusNamesAreDistinct) {
  std::set<std::string> names;
  for (int s = 0; s <= static_cast<int>(RegStatus::kBusy); ++s) {
    EXPECT_TRUE(names.insert(fw::reg_status_name(static_cast<RegStatus>(s))).second);
  }
}
