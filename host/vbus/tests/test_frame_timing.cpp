#include <gtest/gtest.h>

#include <array>
#include <initializer_list>
#include <random>

#include "vbus/frame_timing.hpp"

using namespace hapticsim::vbus;
using hapticsim::transport::CanFrame;
using namespace hapticsim::transport;

namespace {
CanFrame frame(std::uint32_t id, std::uint8_t len, std::uint8_t flags = 0, std::uint8_t fill = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::size_t i = 0; i < len; ++i) f.data[i] = fill;
  return f;
}
}  // namespace

TEST(FrameTiming, ClassicWorstCaseMatchesTheTextbookFormula) {
  // Standard: 47 + 8n bits, of which 34 + 8n are stuffable; extended: 67 + 8n and 54 + 8n.
  for (std::uint8_t n = 0; n <= 8; ++n) {
    const FrameBits s = frame_bits(frame(0x555, n, 0, 0xAA), Stuffing::kWorstCase);
    EXPECT_EQ(s.total(), 47u + 8u * n + (34u + 8u * n - 1u) / 4u) << "standard, n=" << int(n);
    EXPECT_EQ(s.data_bits, 0u);
    const FrameBits e = frame_bits(frame(0x1555555, n, kFlagExtended), Stuffing::kWorstCase);
    EXPECT_EQ(e.total(), 67u + 8u * n + (54u + 8u * n - 1u) / 4u) << "extended, n=" << int(n);
    EXPECT_EQ(frame_bits(frame(0x555, n), Stuffing::kNone).total(), 47u + 8u * n);
    EXPECT_EQ(frame_bits(frame(0x1555555, n, kFlagExtended), Stuffing::kNone).total(), 67u + 8u * n);
  }
  // The DESIGN.md figure: 8 bytes take 111..135 bits.
  EXPECT_EQ(frame_bits(frame(0x123, 8), Stuffing::kNone).total(), 111u);
  EXPECT_EQ(frame_bits(frame(0x123, 8), Stuffing::kWorstCase).total(), 135u);
}

TEST(FrameTiming, ExactStuffingOfAllZeroFrame) {
  // id 0, no data: SOF..DLC is 19 zero bits and the CRC-15 of zeros is zero, so 34 equal bits in a row.
  // A stuff bit follows every 5 equal bits and starts a new run: floor(34 / 5) = 6 stuff bits.
  const FrameBits b = frame_bits(frame(0, 0), Stuffing::kExact);
  EXPECT_EQ(b.stuff_bits, 34u / 5u);
  EXPECT_EQ(b.total(), 34u + 34u / 5u + 13u);
}

TEST(FrameTiming, ExactLiesBetweenNoneAndWorstCase) {
  std::mt19937 rng(3);
  for (int i = 0; i < 3000; ++i) {
    CanFrame f;
    const bool ext = (rng() & 1u) != 0;
    const bool fd = (rng() & 2u) != 0;
    f.flags = static_cast<std::uint8_t>((ext ? kFlagExtended : 0) | (fd ? kFlagFd : 0) | (fd && (rng() & 4u) ? kFlagBrs : 0));
    f.id = static_cast<std::uint32_t>(rng()) & (ext ? 0x1FFFFFFFu : 0x7FFu);
    static constexpr std::uint8_t kFd[] = {0, 3, 8, 12, 16, 20, 24, 32, 48, 64};
    f.len = fd ? kFd[rng() % 10] : static_cast<std::uint8_t>(rng() % 9);
    // Runs of equal bytes provoke stuffing; random bytes rarely do.
    const std::uint8_t fill = static_cast<std::uint8_t>(rng());
    for (std::size_t k = 0; k < f.len; ++k) f.data[k] = (rng() & 1u) ? fill : static_cast<std::uint8_t>(rng());
    const FrameBits lo = frame_bits(f, Stuffing::kNone);
    const FrameBits ex = frame_bits(f, Stuffing::kExact);
    const FrameBits hi = frame_bits(f, Stuffing::kWorstCase);
    EXPECT_LE(lo.total(), ex.total());
    EXPECT_LE(ex.total(), hi.total());
    EXPECT_LE(lo.nominal_bits, ex.nominal_bits);
    EXPECT_LE(ex.nominal_bits, hi.nominal_bits);
    EXPECT_EQ(ex.total(), lo.total() + ex.stuff_bits);
  }
}

TEST(FrameTiming, FdFieldsAndBitRateSwitch) {
  for (const std::uint8_t n : std::initializer_list<std::uint8_t>{0, 8, 12, 16, 20, 32, 64}) {
    const CanFrame f = frame(0x123, n, kFlagFd | kFlagBrs);
    const FrameBits b = frame_bits(f, Stuffing::kNone);
    // Nominal rate: SOF, 11 id, RRS, IDE, FDF, res, BRS = 17 bits, then ACK slot, ACK delimiter, EOF, IFS = 12.
    EXPECT_EQ(b.nominal_bits, 17u + 12u);
    // Data phase: ESI, DLC, data, stuff count + CRC-17/21 with fixed stuff bits (1 + field / 4), CRC delimiter.
    const std::uint32_t field = 4u + (n <= 16 ? 17u : 21u);
    EXPECT_EQ(b.data_bits, 5u + 8u * n + field + 1u + field / 4u + 1u) << int(n);
    const BusTiming t{1'000'000, 5'000'000, Stuffing::kNone};
    EXPECT_EQ(frame_duration_ns(f, t), bits_to_ns(b.nominal_bits, 1'000'000) + bits_to_ns(b.data_bits, 5'000'000));
    // Without BRS the whole frame goes at the nominal rate.
    const FrameBits slow = frame_bits(frame(0x123, n, kFlagFd), Stuffing::kNone);
    EXPECT_EQ(slow.data_bits, 0u);
    EXPECT_EQ(slow.nominal_bits, b.total());
  }
  // Extended FD: 36 arbitration bits.
  EXPECT_EQ(frame_bits(frame(0x1234567, 8, kFlagFd | kFlagBrs | kFlagExtended), Stuffing::kNone).nominal_bits, 36u + 12u);
}

TEST(FrameTiming, AdapterPassesTheFrameToTheModel) {
  // The CanFrame's flags and data reach protocol::frame_bits. With 64 bytes the DLC is 1111, so BRS, ESI = 1 and
  // the DLC make six equal bits (one stuff bit more than with ESI = 0); 0x55 data needs no stuff bits.
  namespace hp = hapticsim::protocol;
  CanFrame f = frame(0, 64, kFlagFd | kFlagBrs);
  const std::array<std::uint8_t, 64> zeros{};
  hp::FrameFormat fmt;
  fmt.fd = fmt.brs = true;
  const FrameBits plain = frame_bits(f, Stuffing::kExact);
  EXPECT_EQ(plain, hp::frame_bits(fmt, 64, zeros, Stuffing::kExact));
  f.flags |= kFlagEsi;
  fmt.esi = true;
  const FrameBits esi = frame_bits(f, Stuffing::kExact);
  EXPECT_EQ(esi, hp::frame_bits(fmt, 64, zeros, Stuffing::kExact));
  EXPECT_EQ(esi.stuff_bits, plain.stuff_bits + 1);
  f.data.fill(0x55);
  EXPECT_LT(frame_bits(f, Stuffing::kExact).stuff_bits, esi.stuff_bits);
}

TEST(FrameTiming, DesignBudgetFdCarries90BytesInTwoFrames) {
  // DESIGN.md: 90 bytes of patch positions in 2 FD frames at 1/5 Mbit/s is about 25 % load at 1 kHz.
  const BusTiming t{1'000'000, 5'000'000, Stuffing::kWorstCase};
  const std::int64_t per_update = frame_duration_ns(frame(0x100, 64, kFlagFd | kFlagBrs), t) +
                                  frame_duration_ns(frame(0x101, 32, kFlagFd | kFlagBrs), t);
  const double load = static_cast<double>(per_update) / 1e6;  // per 1 ms update
  EXPECT_GT(load, 0.15);
  EXPECT_LT(load, 0.35);
}

TEST(FrameTiming, DurationScalesWithBitrateAndIdealBusIsInstant) {
  const CanFrame f = frame(0x123, 8);
  const BusTiming fast{1'000'000, 5'000'000, Stuffing::kWorstCase};
  const BusTiming slow{125'000, 5'000'000, Stuffing::kWorstCase};
  EXPECT_EQ(frame_duration_ns(f, fast), 135'000);
  EXPECT_EQ(frame_duration_ns(f, slow), 8 * 135'000);
  EXPECT_EQ(frame_duration_ns(f, BusTiming{0, 0, Stuffing::kExact}), 0);
  // A CRC error: the frame up to the ACK delimiter (10 bits less) plus 23 bits of error signalling.
  EXPECT_EQ(corrupted_frame_duration_ns(f, fast), (135 - 10 + 23) * 1000);
}

TEST(FrameTiming, ArbitrationKeyFollowsWireOrder) {
  EXPECT_LT(arbitration_key(frame(0x100, 0)), arbitration_key(frame(0x101, 0)));
  // Same base id: standard data < standard remote < extended.
  const CanFrame std_data = frame(0x100, 0);
  const CanFrame std_rtr = frame(0x100, 0, kFlagRtr);
  const CanFrame ext = frame(0x100u << 18, 0, kFlagExtended);
  EXPECT_LT(arbitration_key(std_data), arbitration_key(std_rtr));
  EXPECT_LT(arbitration_key(std_rtr), arbitration_key(ext));
  // An extended frame with a lower base id beats a standard one with a higher id.
  EXPECT_LT(arbitration_key(frame(0x0FFu << 18, 0, kFlagExtended)), arbitration_key(frame(0x100, 0)));
  // Between extended frames the extension bits decide.
  EXPECT_LT(arbitration_key(frame(0x1000, 0, kFlagExtended)), arbitration_key(frame(0x1001, 0, kFlagExtended)));
}
