// The frame-time model against ISO 11898-1 figures worked out by hand from the frame layout.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "protocol/frame_timing.hpp"

namespace hp = hapticsim::protocol;

namespace {

hp::FrameFormat std_id(std::uint32_t id, bool fd = false, bool brs = false) {
  hp::FrameFormat f;
  f.id = id;
  f.fd = fd;
  f.brs = brs;
  return f;
}

}  // namespace

// Evaluated by the compiler: the model is usable in constant expressions.
static_assert(hp::worst_case_frame_bits(8, false, false).total() == 135);
static_assert(hp::worst_case_frame_time_ns(64, true, true, 1'000'000, 5'000'000) == 168'800);

TEST(FrameTimingModel, ClassicWorstCase) {
  // Standard id: 34 + 8n stuffable bits (SOF..CRC), 13 fixed; floor((34 + 8n - 1) / 4) stuff bits.
  EXPECT_EQ(hp::worst_case_frame_bits(0, false, false), (hp::FrameBits{55, 0, 8}));
  EXPECT_EQ(hp::worst_case_frame_bits(8, false, false), (hp::FrameBits{135, 0, 24}));
  // Extended id: 54 + 8n stuffable, 13 fixed: 8 bytes 131 + 29 = 160 bits.
  hp::FrameFormat ext = std_id(0x1234567);
  ext.extended = true;
  EXPECT_EQ(hp::frame_bits(ext, 8, {}, hp::Stuffing::kWorstCase).total(), 160u);
  // The lower bound, and a classic frame never carries more than 8 bytes.
  EXPECT_EQ(hp::frame_bits(std_id(0x123), 8, {}, hp::Stuffing::kNone).total(), 111u);
  EXPECT_EQ(hp::worst_case_frame_bits(12, false, false), hp::worst_case_frame_bits(8, false, false));
  EXPECT_EQ(hp::worst_case_frame_time_ns(8, false, false, 1'000'000, 5'000'000), 135'000);
  EXPECT_EQ(hp::worst_case_frame_time_ns(8, false, false, 500'000, 5'000'000), 270'000);
}

TEST(FrameTimingModel, FdWorstCase) {
  // Nominal: SOF..BRS (17) + 4 stuff bits + ACK slot, ACK delimiter, EOF, IFS (12) = 33.
  // 64 bytes, data phase: ESI + DLC + data (517), stuff floor((17 + 517 - 1) / 4) - 4 = 129, stuff count and
  // CRC-21 (25) with 7 fixed stuff bits, CRC delimiter: 679 bits.
  EXPECT_EQ(hp::worst_case_frame_bits(64, true, true), (hp::FrameBits{33, 679, 133}));
  // 8 bytes: 69 + (85 / 4 - 4 = 17) + CRC-17 field 21 + 6 fixed + 1 = 114.
  EXPECT_EQ(hp::worst_case_frame_bits(8, true, true), (hp::FrameBits{33, 114, 21}));
  // 20 bytes: 165 + (181 / 4 - 4 = 41) + CRC-21 field 25 + 7 + 1 = 239.
  EXPECT_EQ(hp::worst_case_frame_bits(20, true, true).data_bits, 239u);
  // 0 bytes: 5 + (21 / 4 - 4 = 1) + 21 + 6 + 1 = 34.
  EXPECT_EQ(hp::worst_case_frame_bits(0, true, true).data_bits, 34u);
  // A length between DLC steps is sent padded to the next one.
  EXPECT_EQ(hp::worst_case_frame_bits(13, true, true), hp::worst_case_frame_bits(16, true, true));
  // 1 / 5 Mbit/s: 33 us + 679 x 200 ns.
  EXPECT_EQ(hp::worst_case_frame_time_ns(64, true, true, 1'000'000, 5'000'000), 33'000 + 679 * 200);
  // Without BRS every bit goes at the nominal rate.
  EXPECT_EQ(hp::worst_case_frame_bits(64, true, false), (hp::FrameBits{712, 0, 133}));
  EXPECT_EQ(hp::worst_case_frame_time_ns(64, true, false, 1'000'000, 5'000'000), 712'000);
  // No stuffing at all: 17 + 12 nominal, 517 + 25 + 7 + 1 data.
  EXPECT_EQ(hp::frame_bits(std_id(0x123, true, true), 64, {}, hp::Stuffing::kNone), (hp::FrameBits{29, 550, 0}));
}

TEST(FrameTimingModel, ExactStuffingOfZeroFrames) {
  // Classic, id 0, no data: SOF..DLC are 19 zeros and the CRC-15 of zeros is zero, so 34 equal bits: a stuff bit
  // after every 5 equal bits, each starting a new run, gives floor(34 / 5) = 6.
  EXPECT_EQ(hp::frame_bits(std_id(0), 0, {}, hp::Stuffing::kExact), (hp::FrameBits{34 + 6 + 13, 0, 6}));
  // FD with BRS, id 0, 8 zero bytes: SOF, id, RRS, IDE are 14 zeros (stuff after bits 5 and 10, arbitration);
  // FDF 1, res 0, BRS 1, ESI 0, DLC 1000, then 64 zeros: the run of the last three DLC zeros reaches 5 after
  // two data bits, then floor(62 / 5) = 12 more: 13 stuff bits in the data phase.
  const std::array<std::uint8_t, 8> zeros{};
  EXPECT_EQ(hp::frame_bits(std_id(0, true, true), 8, zeros, hp::Stuffing::kExact),
            (hp::FrameBits{17 + 2 + 12, 5 + 64 + 13 + 21 + 6 + 1, 15}));
  // The padding of a 10-byte FD frame is sent: 12 bytes of zeros.
  EXPECT_EQ(hp::frame_bits(std_id(0, true, true), 10, zeros, hp::Stuffing::kExact),
            hp::frame_bits(std_id(0, true, true), 12, {}, hp::Stuffing::kExact));
}

TEST(FrameTimingModel, ExactStuffingFollowsTheBits) {
  // 0x55 alternates, so the data adds no stuff bits; 0x00 bytes do.
  std::array<std::uint8_t, 8> alternating{};
  alternating.fill(0x55);
  const std::array<std::uint8_t, 8> zeros{};
  const hp::FrameBits alt = hp::frame_bits(std_id(0x2AA), 8, alternating, hp::Stuffing::kExact);
  const hp::FrameBits zero = hp::frame_bits(std_id(0x2AA), 8, zeros, hp::Stuffing::kExact);
  EXPECT_GT(zero.stuff_bits, alt.stuff_bits + 8);
  EXPECT_LE(zero.total(), hp::worst_case_frame_bits(8, false, false).total());
}

TEST(FrameTimingModel, Crc15CheckValue) {
  // CRC-15/CAN check value over the ASCII bytes "123456789" is 0x059E.
  std::array<std::uint8_t, 72> bits{};
  const char* s = "123456789";
  for (int i = 0; i < 9; ++i) {
    for (int b = 0; b < 8; ++b) bits[i * 8 + b] = static_cast<std::uint8_t>((s[i] >> (7 - b)) & 1);
  }
  EXPECT_EQ(hp::crc15(bits.data(), 72), 0x059E);
}

TEST(FrameTimingModel, IdealBusTakesNoTime) {
  EXPECT_EQ(hp::worst_case_frame_time_ns(64, true, true, 0, 0), 0);
  EXPECT_EQ(hp::bits_to_ns(3, 3'000'000), 1000);
}
