// Reassembly under the faults a bus produces: lost, repeated, reordered, stale and corrupted frames, timeouts,
// interleaved transfers, and exhausted slots.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "protocol/reassembler.hpp"
#include "protocol/spec_testing.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

namespace {

constexpr std::uint64_t kTimeout = 50000;  // us
using Rx = hp::Reassembler<2, hp::PatchDownload::kMaxSize>;

hp::PatchDownload some_patch(std::uint32_t seed) {
  std::mt19937 rng(seed);
  hp::PatchDownload pd{};
  hp::testing::randomize(pd, rng);
  pd.node_count = 20;
  pd.spring_count = 40;
  pd.nodes = {};
  pd.springs = {};
  for (std::size_t i = 0; i < 20; ++i) hp::testing::randomize(pd.nodes[i], rng);
  for (std::size_t i = 0; i < 40; ++i) hp::testing::randomize(pd.springs[i], rng);
  return pd;
}

std::vector<hp::Frame> frames_of(const hp::PatchDownload& pd, std::uint8_t tid, hp::Profile p = hp::Profile::kFd) {
  std::vector<hp::Frame> out;
  (void)hp::send(pd, p, tid, [&](const hp::Frame& f) { out.push_back(f); });
  return out;
}

struct Outcome {
  int complete = 0;
  int errors = 0;
  hp::Error last_error = hp::Error::kOk;
};

Outcome feed_all(Rx& rx, const std::vector<hp::Frame>& frames, std::uint64_t t0, std::uint64_t dt = 100) {
  Outcome o;
  std::uint64_t t = t0;
  for (const hp::Frame& f : frames) {
    const hp::FeedResult r = rx.feed(f.id, f.bytes(), t);
    t += dt;
    if (r.complete) ++o.complete;
    if (r.error != hp::Error::kOk) {
      ++o.errors;
      o.last_error = r.error;
    }
  }
  return o;
}

}  // namespace

TEST(Reassembler, CompletesAndDecodes) {
  const hp::PatchDownload pd = some_patch(1);
  const auto frames = frames_of(pd, 3);
  ASSERT_GT(frames.size(), 5u);
  Rx rx(hp::Profile::kFd, kTimeout);
  hp::FeedResult last{};
  for (const auto& f : frames) last = rx.feed(f.id, f.bytes(), 0);
  ASSERT_TRUE(last.complete);
  hp::PatchDownload back{};
  ASSERT_EQ(hp::decode(last.payload, back), hp::Error::kOk);
  EXPECT_TRUE(back == pd);
  EXPECT_EQ(rx.active_transfers(), 0u);
}

TEST(Reassembler, DuplicateFrameIsIgnoredAndTransferContinues) {
  const auto frames = frames_of(some_patch(2), 1);
  Rx rx(hp::Profile::kFd, kTimeout);
  std::vector<hp::Frame> dup;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    dup.push_back(frames[i]);
    if (i == 0 || i == 3) dup.push_back(frames[i]);
  }
  const Outcome o = feed_all(rx, dup, 0);
  EXPECT_EQ(o.complete, 1);
  EXPECT_EQ(o.errors, 2);
  EXPECT_EQ(o.last_error, hp::Error::kDuplicate);
}

TEST(Reassembler, ReplayedTransferIsADuplicate) {
  const auto frames = frames_of(some_patch(3), 9);
  Rx rx(hp::Profile::kFd, kTimeout);
  EXPECT_EQ(feed_all(rx, frames, 0).complete, 1);
  const Outcome again = feed_all(rx, frames, 5000);
  EXPECT_EQ(again.complete, 0);
  EXPECT_EQ(again.errors, static_cast<int>(frames.size()));
  // After the timeout the same transfer id is a new transfer (the sender wrapped around).
  EXPECT_EQ(feed_all(rx, frames, 10 * kTimeout).complete, 1);
}

TEST(Reassembler, LostFrameIsOutOfOrderAndDropsTheTransfer) {
  auto frames = frames_of(some_patch(4), 2);
  frames.erase(frames.begin() + 2);
  Rx rx(hp::Profile::kFd, kTimeout);
  std::vector<hp::Error> errs;
  for (const auto& f : frames) {
    const auto r = rx.feed(f.id, f.bytes(), 0);
    EXPECT_FALSE(r.complete);
    errs.push_back(r.error);
  }
  ASSERT_GE(errs.size(), 4u);
  EXPECT_EQ(errs.at(2), hp::Error::kOutOfOrder);
  for (std::size_t i = 3; i < errs.size(); ++i) EXPECT_EQ(errs[i], hp::Error::kNoStart);
  // The next transfer gets through.
  EXPECT_EQ(feed_all(rx, frames_of(some_patch(5), 3), 100).complete, 1);
}

TEST(Reassembler, SwappedFramesAreOutOfOrder) {
  auto frames = frames_of(some_patch(6), 2);
  std::swap(frames[1], frames[2]);
  Rx rx(hp::Profile::kFd, kTimeout);
  const Outcome o = feed_all(rx, frames, 0);
  EXPECT_EQ(o.complete, 0);
  EXPECT_GE(o.errors, 1);
}

TEST(Reassembler, ContinuationWithoutStartIsStale) {
  const auto frames = frames_of(some_patch(7), 2);
  Rx rx(hp::Profile::kFd, kTimeout);
  const auto r = rx.feed(frames[1].id, frames[1].bytes(), 0);
  EXPECT_EQ(r.error, hp::Error::kNoStart);
}

TEST(Reassembler, FrameOfAnotherTransferIsStale) {
  const auto a = frames_of(some_patch(8), 1);
  const auto b = frames_of(some_patch(9), 2);
  Rx rx(hp::Profile::kFd, kTimeout);
  ASSERT_EQ(rx.feed(a[0].id, a[0].bytes(), 0).error, hp::Error::kOk);
  EXPECT_EQ(rx.feed(b[1].id, b[1].bytes(), 10).error, hp::Error::kNoStart);
  // The transfer in progress is unharmed.
  std::vector<hp::Frame> rest(a.begin() + 1, a.end());
  EXPECT_EQ(feed_all(rx, rest, 20).complete, 1);
}

TEST(Reassembler, TimeoutDropsTheTransfer) {
  const auto frames = frames_of(some_patch(10), 1);
  Rx rx(hp::Profile::kFd, kTimeout);
  ASSERT_EQ(rx.feed(frames[0].id, frames[0].bytes(), 0).error, hp::Error::kOk);
  ASSERT_EQ(rx.feed(frames[1].id, frames[1].bytes(), 100).error, hp::Error::kOk);
  EXPECT_EQ(rx.feed(frames[2].id, frames[2].bytes(), 100 + kTimeout + 1).error, hp::Error::kTimeout);
  EXPECT_EQ(rx.active_transfers(), 0u);
}

TEST(Reassembler, ExpireFreesSlots) {
  const auto frames = frames_of(some_patch(11), 1);
  Rx rx(hp::Profile::kFd, kTimeout);
  ASSERT_EQ(rx.feed(frames[0].id, frames[0].bytes(), 0).error, hp::Error::kOk);
  EXPECT_EQ(rx.active_transfers(), 1u);
  rx.expire(kTimeout / 2);
  EXPECT_EQ(rx.active_transfers(), 1u);
  rx.expire(2 * kTimeout);
  EXPECT_EQ(rx.active_transfers(), 0u);
}

TEST(Reassembler, NewStartAbandonsUnfinishedTransfer) {
  const auto a = frames_of(some_patch(12), 1);
  const auto b = frames_of(some_patch(13), 2);
  Rx rx(hp::Profile::kFd, kTimeout);
  ASSERT_EQ(rx.feed(a[0].id, a[0].bytes(), 0).error, hp::Error::kOk);
  EXPECT_EQ(feed_all(rx, b, 10).complete, 1);
}

TEST(Reassembler, CorruptedPayloadFailsTheCrc) {
  auto frames = frames_of(some_patch(14), 1);
  frames[3].data[20] ^= 0x10;
  Rx rx(hp::Profile::kFd, kTimeout);
  const Outcome o = feed_all(rx, frames, 0);
  EXPECT_EQ(o.complete, 0);
  EXPECT_EQ(o.last_error, hp::Error::kCrc);
}

TEST(Reassembler, WrongFrameLengthsAreRejected) {
  auto frames = frames_of(some_patch(15), 1);
  Rx rx(hp::Profile::kFd, kTimeout);
  hp::Frame shorter = frames[0];
  shorter.len = 48;  // a valid CAN FD length, but frame 0 of a longer transfer must be full
  EXPECT_EQ(rx.feed(shorter.id, shorter.bytes(), 0).error, hp::Error::kBadLength);
  hp::Frame odd = frames[0];
  odd.len = 50;  // not a CAN FD length
  EXPECT_EQ(rx.feed(odd.id, odd.bytes(), 0).error, hp::Error::kBadLength);
  const std::uint8_t tiny[2] = {0, 0};
  EXPECT_EQ(rx.feed(hp::PatchDownload::kId, tiny, 0).error, hp::Error::kBadLength);
  EXPECT_EQ(rx.feed(0x7FF, tiny, 0).error, hp::Error::kUnknownId);
}

TEST(Reassembler, AnnouncedLengthBeyondCapacity) {
  auto frames = frames_of(some_patch(16), 1);
  frames[0].data[3] = 0xFF;
  frames[0].data[4] = 0xFF;
  hp::Reassembler<1, 256> small(hp::Profile::kFd, kTimeout);
  EXPECT_EQ(small.feed(frames[0].id, frames[0].bytes(), 0).error, hp::Error::kTooLong);
  Rx rx(hp::Profile::kFd, kTimeout);
  EXPECT_EQ(rx.feed(frames[0].id, frames[0].bytes(), 0).error, hp::Error::kTooLong);  // beyond the message max
}

TEST(Reassembler, InterleavedTransfersOfTwoIdsInClassicProfile) {
  // Classic CAN: heartbeat_host (16 B) and time_sync_request (8 B... fits) vs tool_state: use two multi-frame ids.
  hp::HeartbeatHost hb{};
  hb.seq = 7;
  hp::RegisterReply rr{};  // 7 bytes: single frame even in classic
  hp::TimeSyncReply ts{};  // 12 bytes: multi-frame in classic
  ts.board_tick = 123456;
  std::vector<hp::Frame> fa;
  std::vector<hp::Frame> fb;
  std::uint8_t tid = 0;
  (void)hp::send(hb, hp::Profile::kClassic, tid, [&](const hp::Frame& f) { fa.push_back(f); });
  (void)hp::send(ts, hp::Profile::kClassic, tid, [&](const hp::Frame& f) { fb.push_back(f); });
  ASSERT_GT(fa.size(), 1u);
  ASSERT_GT(fb.size(), 1u);
  Rx rx(hp::Profile::kClassic, kTimeout);
  int done = 0;
  for (std::size_t i = 0; i < std::max(fa.size(), fb.size()); ++i) {
    for (const auto* list : {&fa, &fb}) {
      if (i >= list->size()) continue;
      const auto r = rx.feed((*list)[i].id, (*list)[i].bytes(), i);
      ASSERT_EQ(r.error, hp::Error::kOk);
      if (r.complete) {
        ++done;
        if (r.id == hp::TimeSyncReply::kId) {
          hp::TimeSyncReply back{};
          ASSERT_EQ(hp::decode(r.payload, back), hp::Error::kOk);
          EXPECT_EQ(back.board_tick, 123456u);
        }
      }
    }
  }
  EXPECT_EQ(done, 2);
  EXPECT_FALSE(hp::is_multi_frame(hp::RegisterReply::kId, hp::Profile::kClassic));
  (void)rr;
}

TEST(Reassembler, AllSlotsBusyIsReported) {
  hp::Reassembler<1, hp::PatchDownload::kMaxSize> rx(hp::Profile::kClassic, kTimeout);
  std::vector<hp::Frame> fa;
  std::vector<hp::Frame> fb;
  std::uint8_t tid = 0;
  (void)hp::send(hp::HeartbeatHost{}, hp::Profile::kClassic, tid, [&](const hp::Frame& f) { fa.push_back(f); });
  (void)hp::send(hp::TimeSyncReply{}, hp::Profile::kClassic, tid, [&](const hp::Frame& f) { fb.push_back(f); });
  ASSERT_EQ(rx.feed(fa[0].id, fa[0].bytes(), 0).error, hp::Error::kOk);
  EXPECT_EQ(rx.feed(fb[0].id, fb[0].bytes(), 10).error, hp::Error::kNoSlot);
  // Once the first transfer has timed out its slot is reused.
  EXPECT_EQ(rx.feed(fb[0].id, fb[0].bytes(), 10 + 2 * kTimeout).error, hp::Error::kOk);
}

TEST(Reassembler, RandomFaultInjectionNeverDeliversWrongMessages) {
  // Drop, duplicate and corrupt frames at random: whatever completes must equal what was sent.
  std::mt19937 rng(99);
  Rx rx(hp::Profile::kFd, kTimeout);
  std::uint64_t t = 0;
  int delivered = 0;
  for (int n = 0; n < 60; ++n) {
    const hp::PatchDownload pd = some_patch(static_cast<std::uint32_t>(100 + n));
    const auto frames = frames_of(pd, static_cast<std::uint8_t>(n));
    for (const auto& f0 : frames) {
      const auto roll = static_cast<unsigned>(rng() % 100u);
      if (roll < 3) continue;  // lost
      hp::Frame f = f0;
      if (roll < 5) f.data[static_cast<std::size_t>(rng() % f.len)] ^= static_cast<std::uint8_t>(1u << (rng() % 8u));  // corrupted
      for (int rep = 0; rep < (roll >= 95 ? 2 : 1); ++rep) {
        const auto r = rx.feed(f.id, f.bytes(), t += 50);
        if (r.complete) {
          hp::PatchDownload back{};
          // A corrupted frame that passes the CRC is possible only with probability 2^-16 per transfer.
          if (hp::decode(r.payload, back) == hp::Error::kOk) {
            EXPECT_TRUE(back == pd);
            ++delivered;
          }
        }
      }
    }
  }
  EXPECT_GT(delivered, 10);
}
