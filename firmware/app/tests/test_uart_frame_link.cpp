// UART framing to the virtual bus: pinned to the example of tools/hapticsim/vbus/UART_FRAMING.md.
#include <gtest/gtest.h>

#include <vector>

#include "app/uart_frame_link.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;

namespace {
std::vector<std::uint8_t> wire(const p::Frame& f) {
  std::uint8_t buf[fw::kUartMaxWire];
  const std::size_t n = fw::uart_encode_frame(f, buf);
  return {buf, buf + n};
}
p::Frame frame(std::uint16_t id, std::initializer_list<std::uint8_t> data, bool fd = false) {
  p::Frame f{};
  f.id = id;
  f.fd = fd;
  for (std::uint8_t b : data) f.data[f.len++] = b;
  return f;
}
int feed(fw::UartFrameDecoder& d, const std::vector<std::uint8_t>& bytes, std::vector<p::Frame>* got) {
  int n = 0;
  for (std::uint8_t b : bytes) {
    p::Frame f{};
    if (d.push(b, &f)) {
      got->push_back(f);
      ++n;
    }
  }
  return n;
}
}  // namespace

TEST(UartFrameLink, MatchesTheSpecExample) {
  const std::vector<std::uint8_t> expected = {0x01, 0x03, 0x23, 0x01, 0x01, 0x06, 0x02, 0x01, 0x02, 0xBF, 0xF9, 0x00};
  EXPECT_EQ(wire(frame(0x123, {0x01, 0x02})), expected);
  fw::UartFrameDecoder d;
  std::vector<p::Frame> got;
  ASSERT_EQ(feed(d, expected, &got), 1);
  EXPECT_EQ(got[0].id, 0x123);
  EXPECT_EQ(got[0].len, 2);
  EXPECT_FALSE(got[0].fd);
  EXPECT_EQ(got[0].data[1], 0x02);
}

TEST(UartFrameLink, RoundTripsEveryValidLength) {
  fw::UartFrameDecoder d;
  for (bool fd : {false, true}) {
    for (int len_i : {0, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64}) {
      const auto len = static_cast<std::uint8_t>(len_i);
      if (!fd && len > 8) continue;
      p::Frame f{};
      f.id = 0x7FF;
      f.fd = fd;
      f.len = len;
      for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(i % 3 == 0 ? 0u : 0xA0u + i);
      const std::vector<std::uint8_t> w = wire(f);
      ASSERT_FALSE(w.empty());
      EXPECT_LE(w.size(), fw::kUartMaxWire);
      for (std::size_t i = 0; i + 1 < w.size(); ++i) ASSERT_NE(w[i], 0) << "zero inside COBS data";
      std::vector<p::Frame> got;
      ASSERT_EQ(feed(d, w, &got), 1) << "fd " << fd << " len " << int(len);
      EXPECT_EQ(got[0].len, len);
      EXPECT_EQ(got[0].fd, fd);
      EXPECT_EQ(got[0].data, f.data);
    }
  }
  EXPECT_EQ(d.counters().dropped, 0u);
}

TEST(UartFrameLink, InvalidLengthsAreNotEncoded) {
  p::Frame f = frame(0x10, {});
  f.len = 9;  // classic frames carry at most 8
  EXPECT_TRUE(wire(f).empty());
  f.fd = true;
  f.len = 13;  // not a CAN FD length
  EXPECT_TRUE(wire(f).empty());
}

TEST(UartFrameLink, EveryCorruptedByteIsDroppedAndTheStreamRecovers) {
  const std::vector<std::uint8_t> good = wire(frame(0x201, {0x05, 0x00, 0x09}, true));
  for (std::size_t i = 0; i + 1 < good.size(); ++i) {
    fw::UartFrameDecoder d;
    std::vector<std::uint8_t> bad = good;
    bad[i] = static_cast<std::uint8_t>(bad[i] ^ 0x10);
    if (bad[i] == 0) bad[i] = 0x55;
    std::vector<p::Frame> got;
    EXPECT_EQ(feed(d, bad, &got), 0) << "byte " << i;
    EXPECT_EQ(d.counters().dropped, 1u) << "byte " << i;
    EXPECT_EQ(feed(d, good, &got), 1) << "resync after byte " << i;
  }
}

TEST(UartFrameLink, EmptyPacketsAndOversizeGarbage) {
  fw::UartFrameDecoder d;
  std::vector<p::Frame> got;
  EXPECT_EQ(feed(d, {0x00, 0x00, 0x00}, &got), 0);
  EXPECT_EQ(d.counters().dropped, 0u);  // resynchronisation zeros are not errors
  std::vector<std::uint8_t> junk(500, 0x42);
  junk.push_back(0x00);
  EXPECT_EQ(feed(d, junk, &got), 0);
  EXPECT_EQ(d.counters().dropped, 1u);
  EXPECT_EQ(feed(d, wire(frame(0x021, {1, 2, 3})), &got), 1);
}

TEST(UartFrameLink, ExtendedIdsAreIgnoredNotPassedUp) {
  // Build an extended-id packet by hand: flags 0x1, id 0x12345, no data, then CRC and COBS.
  std::uint8_t pkt[8] = {0x01, 0x45, 0x23, 0x01, 0x00, 0x00, 0, 0};
  const std::uint16_t crc = hapticsim::protocol::crc16(std::span<const std::uint8_t>(pkt, 6));
  pkt[6] = static_cast<std::uint8_t>(crc >> 8);
  pkt[7] = static_cast<std::uint8_t>(crc & 0xFF);
  // COBS by hand: zeros at 4, 5 (and maybe in the CRC, which this value avoids).
  ASSERT_NE(pkt[6], 0);
  ASSERT_NE(pkt[7], 0);
  const std::vector<std::uint8_t> w = {0x05, pkt[0], pkt[1], pkt[2], pkt[3], 0x01, 0x03, pkt[6], pkt[7], 0x00};
  fw::UartFrameDecoder d;
  std::vector<p::Frame> got;
  EXPECT_EQ(feed(d, w, &got), 0);
  EXPECT_EQ(d.counters().ignored, 1u);
  EXPECT_EQ(d.counters().dropped, 0u);
}
