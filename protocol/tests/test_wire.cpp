// Byte primitives: fixed-point rounding and saturation, CRC check value, CAN FD lengths.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <limits>

#include "protocol/crc16.hpp"
#include "protocol/wire.hpp"

namespace hp = hapticsim::protocol;

TEST(Wire, QuantizeRoundsHalfAwayFromZero) {
  bool sat = false;
  EXPECT_EQ(hp::quantize<std::int16_t>(0.25f, 0.5f, sat), 1);   // 0.5 LSB -> 1
  EXPECT_EQ(hp::quantize<std::int16_t>(-0.25f, 0.5f, sat), -1);
  EXPECT_EQ(hp::quantize<std::int16_t>(0.2f, 0.5f, sat), 0);
  EXPECT_EQ(hp::quantize<std::int16_t>(1.0e-5f * 1234.0f, 1.0e-5f, sat), 1234);
  EXPECT_FALSE(sat);
}

TEST(Wire, QuantizeSaturatesAndFlags) {
  bool sat = false;
  EXPECT_EQ(hp::quantize<std::int16_t>(1.0f, 1.0e-5f, sat), 32767);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(hp::quantize<std::int16_t>(-1.0e9f, 1.0e-5f, sat), -32768);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(hp::quantize<std::uint16_t>(-0.1f, 1.0e-3f, sat), 0);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(hp::quantize<std::int8_t>(std::numeric_limits<float>::quiet_NaN(), 1.0f, sat), 0);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(hp::quantize<std::int16_t>(std::numeric_limits<float>::infinity(), 1.0f, sat), 32767);
  EXPECT_TRUE(sat);
  // The last in-range value does not flag.
  sat = false;
  EXPECT_EQ(hp::quantize<std::int16_t>(32767.4f, 1.0f, sat), 32767);
  EXPECT_FALSE(sat);
}

TEST(Wire, WriterReaderLittleEndianAndBounds) {
  std::array<std::uint8_t, 8> buf{};
  hp::Writer w(buf);
  w.u16(0x1234);
  w.u32(0xA1B2C3D4u);
  w.i16(-2);
  EXPECT_FALSE(w.overflow());
  w.u8(1);
  EXPECT_TRUE(w.overflow());
  EXPECT_EQ(buf[0], 0x34);
  EXPECT_EQ(buf[1], 0x12);
  EXPECT_EQ(buf[2], 0xD4);
  EXPECT_EQ(buf[5], 0xA1);
  hp::Reader r(buf);
  EXPECT_EQ(r.u16(), 0x1234);
  EXPECT_EQ(r.u32(), 0xA1B2C3D4u);
  EXPECT_EQ(r.i16(), -2);
  EXPECT_FALSE(r.overrun());
  EXPECT_EQ(r.u8(), 0);
  EXPECT_TRUE(r.overrun());
}

TEST(Wire, NonFiniteFloatIsRejectedBothWays) {
  std::array<std::uint8_t, 4> buf{};
  hp::Writer w(buf);
  w.f32(std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(w.non_finite());
  const std::array<std::uint8_t, 4> inf{0x00, 0x00, 0x80, 0x7F};
  hp::Reader r(inf);
  EXPECT_EQ(r.f32(), 0.0f);
  EXPECT_TRUE(r.non_finite());
}

TEST(Wire, Crc16CcittFalseCheckValue) {
  constexpr std::array<std::uint8_t, 9> check{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  static_assert(hp::crc16(check) == 0x29B1);
  EXPECT_EQ(hp::crc16(std::span<const std::uint8_t>{}), 0xFFFF);
  std::array<std::uint8_t, 9> flipped = check;
  flipped[4] ^= 0x01;
  EXPECT_NE(hp::crc16(flipped), 0x29B1);
}

TEST(Wire, FdLengths) {
  EXPECT_EQ(hp::fd_round_up(0), 0u);
  EXPECT_EQ(hp::fd_round_up(8), 8u);
  EXPECT_EQ(hp::fd_round_up(9), 12u);
  EXPECT_EQ(hp::fd_round_up(33), 48u);
  EXPECT_EQ(hp::fd_round_up(49), 64u);
  EXPECT_TRUE(hp::fd_valid_length(20));
  EXPECT_FALSE(hp::fd_valid_length(21));
  EXPECT_FALSE(hp::fd_valid_length(65));
}
