// BoardLink flow control and bus load, against a scripted transport.
#include <gtest/gtest.h>

#include <deque>
#include <vector>

#include "hapticsim/app/board_link.hpp"
#include "hapticsim/app/host_session.hpp"

namespace {
using namespace hapticsim;
namespace hp = hapticsim::protocol;
namespace ht = hapticsim::transport;

// Takes at most `room` frames (then kWouldBlock); frames queued with deliver() are received.
class ScriptedBus final : public ht::Transport {
 public:
  std::size_t room = 1000;
  std::vector<ht::CanFrame> sent;
  std::deque<ht::CanFrame> inbox;

  ht::Status send(const ht::CanFrame& f) override {
    if (room == 0) return ht::Status::kWouldBlock;
    --room;
    sent.push_back(f);
    return ht::Status::kOk;
  }
  std::size_t receive(std::span<ht::CanFrame> out) override {
    std::size_t n = 0;
    while (n < out.size() && !inbox.empty()) {
      out[n++] = inbox.front();
      inbox.pop_front();
    }
    return n;
  }
  void poll(std::chrono::nanoseconds) override {}
  [[nodiscard]] ht::LinkState state() const override { return ht::LinkState::kReady; }
  [[nodiscard]] ht::TransportStats stats() const override { return {}; }
  [[nodiscard]] std::size_t tx_room() const override { return room; }
};

struct Quiet final : app::BoardListener {
  void on_identified() override {}
  void on_tool_state(const hp::ToolState&, std::int64_t) override {}
  void on_patch_state(const hp::PatchState&, std::int64_t) override {}
  void on_force_report(const hp::ForceReport&) override {}
  void on_contact_event(const hp::ContactEvent&) override {}
  void on_cut_event(const hp::CutEvent&) override {}
};

hp::RingUpdate ring(std::uint8_t count) {
  hp::RingUpdate u{};
  u.patch_id = 1;
  u.count = count;
  return u;
}

}  // namespace

// A multi-frame message goes out whole or not at all: with room for fewer frames than it needs, none is sent.
TEST(BoardLink, AMessageGoesOutWholeOrNotAtAll) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::BoardLink link(bus, hp::Profile::kClassic, app::Requirements{}, "scene.toml", "test", 5.0, clock, st);
  ASSERT_TRUE(link.send(ring(10)));
  const std::size_t frames = bus.sent.size();
  ASSERT_GT(frames, 1u);  // classic frames: the update is a multi-frame transfer
  bus.sent.clear();
  bus.room = frames - 1;
  EXPECT_FALSE(link.send(ring(10)));
  EXPECT_TRUE(bus.sent.empty());  // no frame of the transfer left: the board never sees one with frames missing
  EXPECT_EQ(st.tx_deferred, 1u);
  bus.room = frames;
  EXPECT_TRUE(link.send(ring(10)));
  EXPECT_EQ(bus.sent.size(), frames);
}

// Under overload (frames back to back and overlapping on the clock) the bus load stays a fraction of at most 1.
TEST(BoardLink, BusLoadIsAMeasuredFractionNeverAboveOne) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::BoardLink link(bus, hp::Profile::kFd, app::Requirements{}, "scene.toml", "test", 5.0, clock, st);
  Quiet quiet;
  const std::int64_t now = ht::wall_clock_ns();
  for (int i = 0; i < 2000; ++i) {
    ht::CanFrame f{};
    f.id = 0x7F0;  // no message of the protocol: only the bus time counts
    f.len = 64;
    f.flags = ht::kFlagFd | ht::kFlagBrs;
    f.timestamp_ns = now - 1'000'000 + i * 100;  // 2,000 frames stamped within 0.2 ms: far more than the bus carries
    bus.inbox.push_back(f);
  }
  link.receive(std::chrono::microseconds(0), quiet);
  link.stop();
  EXPECT_GT(st.bus_busy_s, 0.0);
  EXPECT_LE(st.bus_busy_s, st.bus_span_s);
  EXPECT_GT(link.bus_load(), 0.0);
  EXPECT_LE(link.bus_load(), 1.0);
  // The summary's figure is the same measured fraction.
  const std::string s = app::summary_json(st);
  const auto at = s.find("\"bus_load\": ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_LE(std::stod(s.substr(at + 12)), 1.0);
}
