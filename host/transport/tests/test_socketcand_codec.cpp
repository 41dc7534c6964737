#include <gtest/gtest.h>

#include <random>
#include <string>

#include "transport/socketcand_codec.hpp"

namespace sc = hapticsim::transport::socketcand;
using hapticsim::transport::CanFrame;
using hapticsim::transport::kFlagBrs;
using hapticsim::transport::kFlagEsi;
using hapticsim::transport::kFlagExtended;
using hapticsim::transport::kFlagFd;

namespace {

std::string_view only_element(sc::ElementReader& r, const std::string& text) {
  r.feed(text.data(), text.size());
  std::string_view inner;
  EXPECT_TRUE(r.next(inner));
  return inner;
}

CanFrame parse_send_text(const std::string& text, std::string_view& err) {
  sc::ElementReader r;
  sc::Tokens t;
  EXPECT_TRUE(sc::split(only_element(r, text), t));
  CanFrame f;
  err = sc::parse_send(t, f);
  return f;
}

CanFrame random_frame(std::mt19937& rng) {
  CanFrame f;
  const auto pick = [&](std::uint32_t n) { return std::uniform_int_distribution<std::uint32_t>(0, n - 1)(rng); };
  const bool ext = pick(2) == 1;
  const bool fd = pick(2) == 1;
  f.flags = static_cast<std::uint8_t>((ext ? kFlagExtended : 0) | (fd ? kFlagFd : 0));
  if (fd && pick(2) == 1) f.flags |= kFlagBrs;
  if (fd && pick(4) == 0) f.flags |= kFlagEsi;
  f.id = ext ? pick(0x20000000u) : pick(0x800u);
  static constexpr std::uint8_t kFdLens[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
  f.len = fd ? kFdLens[pick(11)] : static_cast<std::uint8_t>(pick(9));
  for (std::size_t i = 0; i < f.len; ++i) f.data[i] = static_cast<std::uint8_t>(pick(256));
  return f;
}

}  // namespace

TEST(SocketcandCodec, ParsesPythonCanStyleSend) {
  // python-can writes bytes without zero padding ("a" for 0x0A) and the DLC in hex.
  std::string_view err;
  const CanFrame f = parse_send_text("< send 123 3 1 a ff >", err);
  ASSERT_TRUE(err.empty()) << err;
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_FALSE(f.extended());
  ASSERT_EQ(f.len, 3);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(f.data[1], 0x0A);
  EXPECT_EQ(f.data[2], 0xFF);
}

TEST(SocketcandCodec, EightDigitIdIsExtended) {
  std::string_view err;
  const CanFrame f = parse_send_text("< send 00000123 0 >", err);
  ASSERT_TRUE(err.empty()) << err;
  EXPECT_TRUE(f.extended());
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.len, 0);
}

TEST(SocketcandCodec, RejectsBadSendsWithReason) {
  const char* bad[] = {
      "< send 12 1 00 >",         // 2-digit id: format unknown
      "< send 800 1 00 >",        // standard id out of range
      "< send 123 9 00 >",        // DLC above 8
      "< send 123 2 00 >",        // DLC does not match data
      "< send 123 1 zz >",        // not hex
      "< fdsend 123 0 0D 00 >",   // 13 is not an FD length
      "< fdsend 123 7 01 00 >",   // flags out of range
      "< fdsend 123 0 2 001 >",   // odd contiguous hex
      "< send 20000000 0 >",      // extended id too large
  };
  for (const char* text : bad) {
    std::string_view err;
    parse_send_text(text, err);
    EXPECT_FALSE(err.empty()) << text;
  }
}

TEST(SocketcandCodec, SendRoundTripsForRandomFrames) {
  std::mt19937 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const CanFrame f = random_frame(rng);
    std::string text;
    sc::append_send(text, f);
    std::string_view err;
    const CanFrame g = parse_send_text(text, err);
    ASSERT_TRUE(err.empty()) << err << " in " << text;
    EXPECT_EQ(f, g) << text;
  }
}

TEST(SocketcandCodec, FrameRoundTripsWithTimestamp) {
  std::mt19937 rng(11);
  for (int i = 0; i < 2000; ++i) {
    const CanFrame f = random_frame(rng);
    const std::int64_t ts = 1700000000LL * 1000000000LL + static_cast<std::int64_t>(rng() % 1000000) * 1000;
    std::string text;
    sc::append_frame(text, f, ts);
    sc::ElementReader r;
    sc::Tokens t;
    ASSERT_TRUE(sc::split(only_element(r, text), t));
    CanFrame g;
    const auto err = sc::parse_frame(t, g);
    ASSERT_TRUE(err.empty()) << err << " in " << text;
    EXPECT_EQ(f, g) << text;
    EXPECT_EQ(g.timestamp_ns, ts);
  }
}

TEST(SocketcandCodec, ClassicFrameTextIsWhatPythonCanParses) {
  // python-can slices "< frame " ... " >" and splits on single spaces: ID, SEC.USEC, contiguous hex.
  CanFrame f;
  f.id = 0x7FF;
  f.len = 2;
  f.data[0] = 0xAB;
  f.data[1] = 0x01;
  std::string text;
  sc::append_frame(text, f, 12 * 1000000000LL + 345678000LL);
  EXPECT_EQ(text, "< frame 7FF 12.345678 AB01 >");
  CanFrame empty;
  empty.id = 1;
  text.clear();
  sc::append_frame(text, empty, 1000000000LL);
  EXPECT_EQ(text, "< frame 001 1.000000  >");
}

TEST(SocketcandCodec, ReaderHandlesSplitsGarbageAndOverlongElements) {
  sc::ElementReader r(64);
  const std::string stream = "junk< hi >< frame 1";
  r.feed(stream.data(), stream.size());
  std::string_view inner;
  ASSERT_TRUE(r.next(inner));
  EXPECT_EQ(inner, "hi");
  EXPECT_FALSE(r.next(inner));
  const std::string rest = "23 1.000000 00 >";
  r.feed(rest.data(), rest.size());
  ASSERT_TRUE(r.next(inner));
  EXPECT_EQ(inner, "frame 123 1.000000 00");
  EXPECT_EQ(r.discarded_bytes(), 4u);
  const std::string overlong = "<" + std::string(200, 'x');
  r.feed(overlong.data(), overlong.size());
  EXPECT_FALSE(r.next(inner));
  EXPECT_GE(r.discarded_bytes(), 200u);
  const std::string broken = "< open < ok >";
  r.feed(broken.data(), broken.size());
  ASSERT_TRUE(r.next(inner));
  EXPECT_EQ(inner, "ok");
}

TEST(SocketcandCodec, SplitRefusesTooManyTokens) {
  std::string many;
  for (std::size_t i = 0; i < sc::Tokens::kMaxTokens + 1; ++i) many += "a ";
  sc::Tokens t;
  EXPECT_FALSE(sc::split(many, t));
}
