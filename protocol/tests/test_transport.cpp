// Framing: single frames with CAN FD padding, multi-frame segmentation in both profiles, and the round trip
// through the reassembler for every message type.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <tuple>
#include <vector>

#include "protocol/reassembler.hpp"
#include "protocol/spec_testing.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

namespace {

template <typename Msg>
std::vector<hp::Frame> frames_of(const Msg& m, hp::Profile p, std::uint8_t tid = 0) {
  std::vector<hp::Frame> out;
  const hp::EncodeResult r = hp::send(m, p, tid, [&](const hp::Frame& f) { out.push_back(f); });
  EXPECT_EQ(r.error, hp::Error::kOk);
  return out;
}

using Rx = hp::Reassembler<2, hp::PatchDownload::kMaxSize>;

template <typename Msg>
void through_bus(std::mt19937& rng, hp::Profile p, int iterations) {
  Rx rx(p, 1000);
  std::uint8_t tid = 0;
  for (int it = 0; it < iterations; ++it) {
    Msg m{};
    hp::testing::randomize(m, rng);
    std::vector<hp::Frame> frames;
    ASSERT_EQ(hp::send(m, p, tid, [&](const hp::Frame& f) { frames.push_back(f); }).error, hp::Error::kOk);
    ASSERT_FALSE(frames.empty());
    int completed = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const hp::Frame& f = frames[i];
      ASSERT_EQ(f.fd, p == hp::Profile::kFd);
      ASSERT_LE(f.len, hp::frame_capacity(p));
      if (p == hp::Profile::kFd) {
        ASSERT_TRUE(hp::fd_valid_length(f.len));
      }
      const hp::FeedResult r = rx.feed(f.id, f.bytes(), static_cast<std::uint64_t>(it) * 10u);
      ASSERT_EQ(r.error, hp::Error::kOk) << Msg::kName << " frame " << i << " " << hp::error_name(r.error);
      if (r.complete) {
        ++completed;
        ASSERT_EQ(i + 1, frames.size());
        Msg back{};
        ASSERT_EQ(hp::decode(r.payload, back), hp::Error::kOk) << Msg::kName;
        ASSERT_TRUE(back == m) << Msg::kName;
      }
    }
    ASSERT_EQ(completed, 1) << Msg::kName;
  }
}

}  // namespace

TEST(Transport, EveryMessageThroughBothProfiles) {
  std::mt19937 rng(777);
  for (hp::Profile p : {hp::Profile::kFd, hp::Profile::kClassic}) {
    std::apply([&](auto... tag) { (through_bus<decltype(tag)>(rng, p, decltype(tag)::kMultiFrame ? 40 : 300), ...); },
               hp::testing::AllMessages{});
  }
}

TEST(Transport, SingleFrameIsPaddedToFdLength) {
  hp::PatchState ps{};
  ps.count = 13;  // 7 + 39 = 46 bytes -> 48-byte frame
  for (std::size_t i = 0; i < 13; ++i) ps.nodes[i].d = {1, -2, 3};
  const std::vector<hp::Frame> f = frames_of(ps, hp::Profile::kFd);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].len, 48);
  EXPECT_EQ(f[0].data[46], 0);
  EXPECT_EQ(f[0].data[47], 0);
  EXPECT_FALSE(hp::is_multi_frame(hp::PatchState::kId, hp::Profile::kFd));
  EXPECT_TRUE(hp::is_multi_frame(hp::PatchState::kId, hp::Profile::kClassic));
  EXPECT_TRUE(hp::is_multi_frame(hp::PatchDownload::kId, hp::Profile::kFd));
  EXPECT_FALSE(hp::is_multi_frame(0x7FF, hp::Profile::kFd));
}

TEST(Transport, MultiFrameLayout) {
  hp::ToolState ts{};  // 20 bytes: classic needs 2 + 20 + 2 = 24 stream bytes in 5-byte chunks -> 5 frames
  const std::vector<hp::Frame> f = frames_of(ts, hp::Profile::kClassic, 42);
  ASSERT_EQ(f.size(), 5u);
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_EQ(f[i].data[0], 42);
    EXPECT_EQ(f[i].data[1], i);
    EXPECT_EQ(f[i].data[2], 0);
    EXPECT_EQ(f[i].len, i + 1 < f.size() ? 8 : 3 + 4);
  }
  EXPECT_EQ(f[0].data[3], 20);  // payload length, LE
  EXPECT_EQ(f[0].data[4], 0);
}

TEST(Transport, TransferIdIncrementsPerMultiFrameTransfer) {
  hp::PatchDownload pd{};
  std::uint8_t tid = 255;
  std::vector<hp::Frame> f;
  (void)hp::send(pd, hp::Profile::kFd, tid, [&](const hp::Frame& fr) { f.push_back(fr); });
  EXPECT_EQ(tid, 0);  // wraps
  EXPECT_EQ(f[0].data[0], 255);
  hp::ToolState ts{};
  (void)hp::send(ts, hp::Profile::kFd, tid, [](const hp::Frame&) {});
  EXPECT_EQ(tid, 0);  // single-frame messages do not use transfer ids
}

TEST(Transport, FullCapacityPatchFramesCount) {
  std::mt19937 rng(5);
  hp::PatchDownload pd{};
  hp::testing::randomize(pd, rng);
  pd.features = hp::feature_bits::kAll;
  pd.node_count = 32;
  pd.spring_count = 128;
  pd.face_count = 64;
  pd.ring_count = 32;
  for (auto& s : pd.springs) hp::testing::randomize(s, rng);
  std::vector<std::uint8_t> buf(hp::PatchDownload::kMaxSize);
  const hp::EncodeResult r = hp::encode(pd, buf);
  ASSERT_EQ(r.error, hp::Error::kOk);
  EXPECT_EQ(r.size, hp::PatchDownload::kMaxSize);
  const std::size_t stream = r.size + 4u;
  EXPECT_EQ(frames_of(pd, hp::Profile::kFd).size(), (stream + 60) / 61);
  EXPECT_EQ(frames_of(pd, hp::Profile::kClassic).size(), (stream + 4) / 5);
}
