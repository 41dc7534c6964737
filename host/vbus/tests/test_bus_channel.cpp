#include <gtest/gtest.h>

#include <vector>

#include "vbus/bus_channel.hpp"

using namespace hapticsim::vbus;
using namespace hapticsim::transport;

namespace {

constexpr std::int64_t kMs = 1'000'000;

CanFrame frame(std::uint32_t id, std::uint8_t len = 8, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::size_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(id * 7 + i);
  return f;
}

BusChannel::Options options(std::uint32_t bitrate = 1'000'000, std::size_t queue = 1024) {
  BusChannel::Options o;
  o.timing = BusTiming{bitrate, 5'000'000, Stuffing::kExact};
  o.queue_capacity = queue;
  o.seed = 42;
  return o;
}

// Drive the channel event by event up to `until`, like the server's timer does.
std::vector<Delivery> run(BusChannel& ch, std::int64_t& now, std::int64_t until) {
  std::vector<Delivery> out;
  for (int i = 0; i < 1000000; ++i) {
    const std::int64_t next = ch.next_event_ns();
    if (next > until) break;
    now = std::max(now, next);
    ch.advance(now, out);
  }
  now = until;
  ch.advance(now, out);
  return out;
}

std::int64_t dur(const CanFrame& f, const BusChannel& ch) { return frame_duration_ns(f, ch.timing()); }

}  // namespace

TEST(BusChannel, IdleBusDeliversAtTheEndOfTheFrame) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1001);
  ch.add_node(2, 1002);
  std::int64_t now = 5 * kMs;
  const CanFrame f = frame(0x123);
  ASSERT_EQ(ch.submit(1, f, now), SubmitResult::kQueued);
  std::vector<Delivery> out;
  ch.advance(now, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(ch.next_event_ns(), now + dur(f, ch));
  out = run(ch, now, 10 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].sender, 1u);
  EXPECT_EQ(out[0].frame, f);
  EXPECT_EQ(out[0].frame.timestamp_ns, 5 * kMs + dur(f, ch));
}

TEST(BusChannel, PendingFramesArbitrateByIdentifier) {
  BusChannel ch("can0", options());
  for (NodeId n = 1; n <= 4; ++n) ch.add_node(n, static_cast<std::uint16_t>(n));
  std::int64_t now = 0;
  ch.pause();
  ASSERT_EQ(ch.submit(1, frame(0x300), now), SubmitResult::kQueued);
  ASSERT_EQ(ch.submit(2, frame(0x100), now), SubmitResult::kQueued);
  ASSERT_EQ(ch.submit(3, frame(0x1000, 8, kFlagExtended), now), SubmitResult::kQueued);  // base id 0x000
  ASSERT_EQ(ch.submit(4, frame(0x200), now), SubmitResult::kQueued);
  EXPECT_EQ(ch.stats(now).pending, 4u);
  now = 1 * kMs;
  ch.resume(now);
  const auto out = run(ch, now, 10 * kMs);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].frame.id, 0x1000u);
  EXPECT_EQ(out[1].frame.id, 0x100u);
  EXPECT_EQ(out[2].frame.id, 0x200u);
  EXPECT_EQ(out[3].frame.id, 0x300u);
  // Back to back: each ends one duration after the previous.
  std::int64_t t = 1 * kMs;
  for (const Delivery& d : out) {
    t += dur(d.frame, ch);
    EXPECT_EQ(d.frame.timestamp_ns, t);
  }
}

TEST(BusChannel, FloodedBusDelaysLowPriorityFrame) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.add_node(3, 3);
  std::int64_t now = 0;
  for (int i = 0; i < 200; ++i) ASSERT_EQ(ch.submit(1, frame(0x010), now), SubmitResult::kQueued);
  now = 1000;  // the low-priority frame is offered while the flood is on the bus
  std::vector<Delivery> scratch;
  ch.advance(now, scratch);
  ASSERT_EQ(ch.submit(2, frame(0x700), now), SubmitResult::kQueued);
  ASSERT_EQ(ch.submit(3, frame(0x005), now), SubmitResult::kQueued);
  const auto out = run(ch, now, 1000 * kMs);
  ASSERT_EQ(out.size(), 202u);
  EXPECT_EQ(out[1].frame.id, 0x005u);  // high priority waits only for the frame on the bus
  EXPECT_EQ(out.back().frame.id, 0x700u);  // low priority waits for the whole flood
  std::int64_t flood = 0;
  for (int i = 0; i < 200; ++i) flood += dur(frame(0x010), ch);
  EXPECT_GE(out.back().frame.timestamp_ns, flood);
}

TEST(BusChannel, BabblingNodeStarvesHigherIdentifiersOnly) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::int64_t now = 0;
  Babble b;
  b.on = true;
  b.frame = frame(0x100);
  ch.set_babble(b, now);
  run(ch, now, 2 * kMs);
  ASSERT_EQ(ch.submit(1, frame(0x050), now), SubmitResult::kQueued);
  ASSERT_EQ(ch.submit(2, frame(0x200), now), SubmitResult::kQueued);
  auto out = run(ch, now, 50 * kMs);
  bool high = false;
  bool low = false;
  for (const Delivery& d : out) {
    high |= d.frame.id == 0x050;
    low |= d.frame.id == 0x200;
  }
  EXPECT_TRUE(high);
  EXPECT_FALSE(low);
  const ChannelStats s = ch.stats(now);
  EXPECT_GT(s.babbled, 300u);
  EXPECT_GT(s.load_window, 0.04);  // 50 ms of a 1 s window, almost fully busy
  b.on = false;
  ch.set_babble(b, now);
  out = run(ch, now, 60 * kMs);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.back().frame.id, 0x200u);
}

TEST(BusChannel, LoadFiguresAddUpTheFrameDurations) {
  BusChannel ch("can0", options(500'000));
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::int64_t now = 0;
  std::int64_t expected = 0;
  std::int64_t expected_100 = 0;
  for (std::uint32_t i = 0; i < 300; ++i) {
    const CanFrame f = frame(i % 3 == 0 ? 0x100 : 0x200, static_cast<std::uint8_t>(i % 9));
    ASSERT_EQ(ch.submit(1, f, now), SubmitResult::kQueued);
    expected += dur(f, ch);
    if (f.id == 0x100) expected_100 += dur(f, ch);
  }
  run(ch, now, 900 * kMs);
  const ChannelStats s = ch.stats(now);
  EXPECT_EQ(s.frames, 300u);
  EXPECT_EQ(s.busy_ns, expected);
  EXPECT_NEAR(s.load_window, static_cast<double>(expected) / 1e9, 1e-12);
  EXPECT_EQ(ch.id_stats().at(0x100).busy_ns, expected_100);
  EXPECT_EQ(ch.id_stats().at(0x100).frames, 100u);
  // A second later the window no longer holds those frames; the totals do.
  run(ch, now, 2500 * kMs);
  EXPECT_EQ(ch.stats(now).load_window, 0.0);
  EXPECT_EQ(ch.stats(now).busy_ns, expected);
}

TEST(BusChannel, DropFaultLosesFramesMatchingTheFilter) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().drop_p = 1.0;
  ch.faults().filter = IdFilter{0x100, 0x7FF};
  std::int64_t now = 0;
  for (int i = 0; i < 10; ++i) {
    ch.submit(1, frame(0x100), now);
    ch.submit(1, frame(0x101), now);
  }
  auto out = run(ch, now, 100 * kMs);
  ASSERT_EQ(out.size(), 10u);
  for (const Delivery& d : out) EXPECT_EQ(d.frame.id, 0x101u);
  EXPECT_EQ(ch.stats(now).dropped, 10u);
  // p = 0.5 over many frames: roughly half (deterministic for the seed, checked loosely).
  ch.faults().filter = IdFilter{};
  ch.faults().drop_p = 0.5;
  for (int i = 0; i < 1000; ++i) ch.submit(1, frame(0x123, 0), now);
  out = run(ch, now, 1000 * kMs);
  EXPECT_GT(out.size(), 350u);
  EXPECT_LT(out.size(), 650u);
}

TEST(BusChannel, CorruptionBecomesLostFrameAndErrorCounts) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().corrupt_p = 1.0;
  std::int64_t now = 0;
  for (int i = 0; i < 5; ++i) ch.submit(1, frame(0x123), now);
  const auto out = run(ch, now, 100 * kMs);
  EXPECT_TRUE(out.empty());
  const ChannelStats s = ch.stats(now);
  EXPECT_EQ(s.errors, 5u);
  EXPECT_EQ(s.lost_corrupt, 5u);
  EXPECT_EQ(s.busy_ns, 5 * corrupted_frame_duration_ns(frame(0x123), ch.timing()));
  const auto nodes = ch.nodes();
  EXPECT_EQ(nodes[0].tec, 5 * 8);
  EXPECT_EQ(nodes[1].rec, 5);
  EXPECT_EQ(nodes[0].state, NodeState::kErrorActive);
}

TEST(BusChannel, RetransmittedCorruptionDrivesTransmitterPassiveThenBusOffThenRecovery) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().corrupt_p = 1.0;
  ch.faults().corrupt_retransmit = true;
  std::int64_t now = 0;
  ch.submit(1, frame(0x123, 8, 0), now);
  ch.submit(1, frame(0x124, 8, 0), now);
  // 16 failed attempts: TEC 128 -> error passive.
  std::vector<Delivery> out;
  while (ch.stats(now).errors < 16) out = run(ch, now, now + 100'000);
  EXPECT_EQ(ch.nodes()[0].state, NodeState::kErrorPassive);
  EXPECT_EQ(ch.nodes()[0].tec, 128);
  // 32 attempts: TEC 256 -> bus off, queue flushed, frames refused, no reception.
  while (ch.nodes()[0].state != NodeState::kBusOff) out = run(ch, now, now + 100'000);
  EXPECT_EQ(ch.stats(now).errors, 32u);
  EXPECT_EQ(ch.nodes()[0].pending, 0u);
  EXPECT_EQ(ch.submit(1, frame(0x125), now), SubmitResult::kBusOff);
  EXPECT_FALSE(ch.receives(1));
  EXPECT_EQ(ch.nodes()[0].busoff_count, 1u);
  // Recovery after 128 x 11 recessive bits (1.408 ms at 1 Mbit/s).
  ch.faults().corrupt_p = 0.0;
  run(ch, now, now + 2 * kMs);
  EXPECT_EQ(ch.nodes()[0].state, NodeState::kErrorActive);
  EXPECT_EQ(ch.nodes()[0].tec, 0);
  ASSERT_EQ(ch.submit(1, frame(0x126), now), SubmitResult::kQueued);
  out = run(ch, now, now + 2 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].frame.id, 0x126u);
}

TEST(BusChannel, BusOffWithoutAutoRecoveryWaitsForCommand) {
  auto o = options();
  o.auto_recover = false;
  BusChannel ch("can0", o);
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::int64_t now = 0;
  ASSERT_TRUE(ch.set_counters(1, 256, 0, now));
  EXPECT_EQ(ch.nodes()[0].state, NodeState::kBusOff);
  run(ch, now, 1000 * kMs);
  EXPECT_EQ(ch.nodes()[0].state, NodeState::kBusOff);
  ASSERT_TRUE(ch.recover(1));
  EXPECT_EQ(ch.submit(1, frame(0x1), now), SubmitResult::kQueued);
}

TEST(BusChannel, ErrorPassiveTransmitterSuspendsAndSetsEsi) {
  for (const bool passive : {false, true}) {
    BusChannel ch("can0", options());
    ch.add_node(1, 1);
    ch.add_node(2, 2);
    std::int64_t now = 0;
    if (passive) {
      ASSERT_TRUE(ch.set_counters(1, 130, 0, now));
      EXPECT_EQ(ch.nodes()[0].state, NodeState::kErrorPassive);
    }
    ch.pause();
    ch.submit(1, frame(0x100, 8, kFlagFd), now);
    ch.submit(1, frame(0x101, 8, kFlagFd), now);
    ch.submit(2, frame(0x200, 8, kFlagFd), now);
    ch.resume(now);
    const auto out = run(ch, now, 10 * kMs);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[0].frame.id, 0x100u);
    // Active: node 1 keeps winning. Passive: its 8-bit suspend lets node 2 in between.
    EXPECT_EQ(out[1].frame.id, passive ? 0x200u : 0x101u);
    EXPECT_EQ((out[0].frame.flags & kFlagEsi) != 0, passive);
  }
}

TEST(BusChannel, DuplicateDeliversTwiceAndUsesTheBusTwice) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().duplicate_p = 1.0;
  std::int64_t now = 0;
  ch.submit(1, frame(0x10), now);
  ch.submit(1, frame(0x11), now);
  const auto out = run(ch, now, 10 * kMs);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].frame.id, 0x10u);
  EXPECT_EQ(out[1].frame.id, 0x10u);
  EXPECT_EQ(out[2].frame.id, 0x11u);
  EXPECT_EQ(out[3].frame.id, 0x11u);
  EXPECT_EQ(ch.stats(now).duplicated, 2u);
  EXPECT_EQ(ch.stats(now).busy_ns, 2 * dur(frame(0x10), ch) + 2 * dur(frame(0x11), ch));
}

TEST(BusChannel, DelayKeepsOrderWithJitter) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().delay_ns = 3 * kMs;
  ch.faults().jitter_ns = 2 * kMs;
  std::int64_t now = 0;
  for (std::uint32_t i = 0; i < 50; ++i) ch.submit(1, frame(i), now);
  const std::int64_t first_end = dur(frame(0), ch);
  auto out = run(ch, now, first_end + 3 * kMs - 1);
  EXPECT_TRUE(out.empty());
  out = run(ch, now, 100 * kMs);
  ASSERT_EQ(out.size(), 50u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].frame.id, i);
    if (i > 0) {
      EXPECT_GE(out[i].frame.timestamp_ns, out[i - 1].frame.timestamp_ns);
    }
  }
}

TEST(BusChannel, ReorderIsAGatewaySwap) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  ch.faults().reorder_p = 1.0;
  std::int64_t now = 0;
  for (std::uint32_t i = 1; i <= 4; ++i) ch.submit(1, frame(i), now);
  auto out = run(ch, now, 10 * kMs);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].frame.id, 2u);
  EXPECT_EQ(out[1].frame.id, 1u);
  EXPECT_EQ(out[2].frame.id, 4u);
  EXPECT_EQ(out[3].frame.id, 3u);
  // A lone held frame leaves after the hold time.
  ch.submit(1, frame(9), now);
  out = run(ch, now, now + ch.faults().reorder_hold_ns / 2);
  EXPECT_TRUE(out.empty());
  out = run(ch, now, now + ch.faults().reorder_hold_ns + kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].frame.id, 9u);
}

TEST(BusChannel, CutNodeNeitherSendsNorReceives) {
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::int64_t now = 0;
  ASSERT_TRUE(ch.set_cut(2, true));
  EXPECT_EQ(ch.submit(2, frame(0x1), now), SubmitResult::kCut);
  EXPECT_FALSE(ch.receives(2));
  EXPECT_TRUE(ch.receives(1));
  ASSERT_TRUE(ch.set_cut(2, false));
  EXPECT_EQ(ch.submit(2, frame(0x1), now), SubmitResult::kQueued);
  EXPECT_FALSE(ch.set_cut(99, true));
}

TEST(BusChannel, QueueFullAndInvalidFramesAreRefused) {
  BusChannel ch("can0", options(1'000'000, 4));
  ch.add_node(1, 1);
  std::int64_t now = 0;
  std::size_t queued = 0;
  for (int i = 0; i < 10; ++i) queued += ch.submit(1, frame(0x1), now) == SubmitResult::kQueued ? 1u : 0u;
  // The frame on the bus keeps its queue slot until it completes (a controller's transmit buffer).
  EXPECT_EQ(queued, 4u);
  EXPECT_EQ(ch.stats(now).queue_drops, 6u);
  EXPECT_EQ(ch.submit(1, frame(0x800), now), SubmitResult::kInvalid);
  EXPECT_EQ(ch.submit(7, frame(0x1), now), SubmitResult::kUnknownNode);
}

TEST(BusChannel, IdealBusIsInstantAndFifoAcrossNodes) {
  BusChannel ch("can0", options(0));
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::vector<Delivery> out;
  ch.submit(1, frame(0x300), 10);
  ch.submit(2, frame(0x100), 11);
  ch.advance(11, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].frame.id, 0x300u);
  EXPECT_EQ(out[0].frame.timestamp_ns, 10);
}

TEST(BusChannel, StarvedServerDoesNotReplayMissedBabble) {
  // The server did not run for a whole second while a node babbled: the model resumes from "now" instead of
  // simulating ~8000 missed frames (which would make a starved server fall further behind).
  BusChannel ch("can0", options());
  ch.add_node(1, 1);
  ch.add_node(2, 2);
  std::int64_t now = 0;
  Babble b;
  b.on = true;
  b.frame = frame(0x100);
  ch.set_babble(b, now);
  std::vector<Delivery> out;
  ch.advance(1000 * kMs, out);
  EXPECT_LT(ch.stats(1000 * kMs).babbled, 100u);
  now = 1000 * kMs;
  ASSERT_EQ(ch.submit(1, frame(0x010), now), SubmitResult::kQueued);
  out = run(ch, now, now + kMs);
  bool got = false;
  for (const Delivery& d : out) got |= d.frame.id == 0x010;
  EXPECT_TRUE(got);
}
