#include <gtest/gtest.h>

#include <array>
#include <thread>

#include "transport/loopback.hpp"

using namespace hapticsim::transport;
using namespace std::chrono_literals;

namespace {
CanFrame make(std::uint32_t id, std::uint8_t len, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::size_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(id + i);
  return f;
}
}  // namespace

TEST(Loopback, EveryOtherEndpointReceivesNotTheSender) {
  LoopbackBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  auto c = bus.connect();
  ASSERT_EQ(a->send(make(0x10, 8)), Status::kOk);
  ASSERT_EQ(a->send(make(0x11, 64, kFlagFd | kFlagBrs)), Status::kOk);
  std::array<CanFrame, 4> out{};
  for (auto* ep : {b.get(), c.get()}) {
    ASSERT_EQ(ep->receive(out), 2u);
    EXPECT_EQ(out[0], make(0x10, 8));
    EXPECT_EQ(out[1], make(0x11, 64, kFlagFd | kFlagBrs));
    EXPECT_GT(out[0].timestamp_ns, 0);
  }
  EXPECT_EQ(a->receive(out), 0u);
}

TEST(Loopback, EchoDeliversToTheSenderToo) {
  LoopbackBus bus(true);
  auto a = bus.connect();
  ASSERT_EQ(a->send(make(0x1, 1)), Status::kOk);
  std::array<CanFrame, 2> out{};
  EXPECT_EQ(a->receive(out), 1u);
}

TEST(Loopback, RejectsInvalidFramesAndCountsOverruns) {
  LoopbackBus bus;
  auto a = bus.connect();
  auto b = bus.connect(3);
  EXPECT_EQ(a->send(make(0x800, 1)), Status::kInvalid);   // standard id out of range
  EXPECT_EQ(a->send(make(0x1, 9)), Status::kInvalid);     // classic length 9
  EXPECT_EQ(a->send(make(0x1, 13, kFlagFd)), Status::kInvalid);
  for (std::uint32_t i = 0; i < 5; ++i) ASSERT_EQ(a->send(make(i, 0)), Status::kOk);
  EXPECT_EQ(b->stats().received, 3u);
  EXPECT_EQ(b->stats().rx_overruns, 2u);
  std::array<CanFrame, 8> out{};
  ASSERT_EQ(b->receive(out), 3u);
  EXPECT_EQ(out[0].id, 0u);  // oldest kept, newest lost
}

TEST(Loopback, PollWakesOnAFrameFromAnotherThread) {
  LoopbackBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  std::thread t([&] { a->send(make(0x42, 2)); });
  std::array<CanFrame, 1> out{};
  std::size_t n = 0;
  for (int i = 0; i < 100 && n == 0; ++i) {
    b->poll(100ms);
    n = b->receive(out);
  }
  t.join();
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(out[0].id, 0x42u);
}

TEST(Loopback, EndpointOutlivesBus) {
  std::unique_ptr<LoopbackEndpoint> a;
  {
    LoopbackBus bus;
    a = bus.connect();
  }
  EXPECT_EQ(a->send(make(1, 0)), Status::kOk);
}
