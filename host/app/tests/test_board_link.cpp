// BoardLink flow control and bus load, against a scripted transport.
#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <thread>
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
  int tool_states = 0;
  void on_identified() override {}
  void on_tool_state(const hp::ToolState&, std::int64_t) override { ++tool_states; }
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

// Queues `m`, encoded as the board sends it, `copies` times (a duplicated frame: the bus's duplicate fault).
template <typename Msg>
void deliver(ScriptedBus& bus, const Msg& m, int copies = 1) {
  for (int k = 0; k < copies; ++k) {
    std::uint8_t tid = 0;
    (void)hp::send(m, hp::Profile::kFd, tid, [&](const hp::Frame& f) {
      ht::CanFrame c{};
      c.id = f.id;
      c.len = f.len;
      c.flags = ht::kFlagFd | ht::kFlagBrs;
      for (std::size_t i = 0; i < f.len; ++i) c.data[i] = f.data[i];
      c.timestamp_ns = ht::wall_clock_ns();
      bus.inbox.push_back(c);
    });
  }
}

hp::Identity board_identity() {
  hp::Identity id{};
  id.version_major = hp::kProtocolVersionMajor;
  id.version_minor = hp::kProtocolVersionMinor;
  id.features = hp::feature_bits::kPushFace;
  id.loop_rate = 1000;
  id.serial = 0xE1A70001u;
  return id;
}

std::size_t sent_with_id(const ScriptedBus& bus, std::uint32_t id) {
  return static_cast<std::size_t>(std::count_if(bus.sent.begin(), bus.sent.end(), [&](const ht::CanFrame& f) { return f.id == id; }));
}

// The host's last technique write, as the board would answer it.
hp::RegisterReply technique_reply(const ScriptedBus& bus, hp::RegisterStatus status, std::uint32_t value) {
  hp::RegisterReply r{};
  for (const ht::CanFrame& f : bus.sent) {
    if (f.id == hp::RegisterWrite::kId) r.seq = f.data[1];  // register_write: reg u8, seq u8, value u32
  }
  r.reg = hp::Register::kTechnique;
  r.status = status;
  r.value = value;
  return r;
}

}  // namespace

// The bus's duplicate fault delivers the board's identity twice: one handshake, no re-identification, one technique
// write (a second handshake would write it again to an armed board, which refuses it).
TEST(BoardLink, ADuplicatedIdentityIsNotAReboot) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::BoardLink link(bus, hp::Profile::kFd, app::Requirements{}, "scene.toml", "test", 5.0, clock, st);
  Quiet quiet;
  link.service(clock.now());  // the handshake's identity_request
  deliver(bus, board_identity(), 2);
  link.receive(std::chrono::microseconds(0), quiet);
  EXPECT_TRUE(link.identified());
  EXPECT_EQ(st.handshakes, 1u);
  EXPECT_EQ(st.reidentifications, 0u);
  EXPECT_EQ(st.identity_repeats, 1u);
  EXPECT_EQ(sent_with_id(bus, hp::RegisterWrite::kId), 1u);
}

// Each handshake after the first is counted under its cause: here a board fault (the watchdog bit), cleared by a
// re-handshake 0.5 s later.
TEST(BoardLink, AHandshakeAfterAFaultIsCountedUnderItsCause) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::BoardLink link(bus, hp::Profile::kFd, app::Requirements{}, "scene.toml", "test", 5.0, clock, st);
  Quiet quiet;
  link.service(clock.now());
  deliver(bus, board_identity());
  link.receive(std::chrono::microseconds(0), quiet);
  hp::HeartbeatBoard hb{};
  hb.state = hp::BoardState::kTimeout;
  hb.faults = hp::fault_bits::kWatchdogExpired;
  deliver(bus, hb);
  link.receive(std::chrono::microseconds(0), quiet);
  link.service(clock.now() + 0.6);  // past the 0.5 s: the re-handshake's identity_request
  deliver(bus, board_identity());
  link.receive(std::chrono::microseconds(0), quiet);
  EXPECT_EQ(st.handshakes, 2u);
  EXPECT_EQ(st.rehandshakes_fault, 1u);
  EXPECT_EQ(st.rehandshake_fault_bits, hp::fault_bits::kWatchdogExpired);
  EXPECT_EQ(st.rehandshakes_reidentified + st.rehandshakes_reconnect + st.rehandshakes_silent, 0u);
  EXPECT_NE(app::summary_text(st).find("1 after board faults (bits 0x0001)"), std::string::npos);
}

// A board that already runs the scene's technique answers a write while armed with wrong_state and that value in
// effect: not a refusal, and a reply repeated by the bus is not counted again (four of them ended the run before).
TEST(BoardLink, ATechniqueReplyCarryingTheTechniqueInEffectIsNotARefusal) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::Requirements req{};
  req.technique = core::Technique::kPushFace;
  app::BoardLink link(bus, hp::Profile::kFd, req, "scene.toml", "test", 5.0, clock, st);
  Quiet quiet;
  link.service(clock.now());
  deliver(bus, board_identity());
  link.receive(std::chrono::microseconds(0), quiet);
  const std::size_t writes = sent_with_id(bus, hp::RegisterWrite::kId);
  deliver(bus, technique_reply(bus, hp::RegisterStatus::kWrongState, static_cast<std::uint32_t>(req.technique)), 4);
  EXPECT_NO_THROW(link.receive(std::chrono::microseconds(0), quiet));
  EXPECT_EQ(st.register_writes_ok, 1u);
  EXPECT_EQ(sent_with_id(bus, hp::RegisterWrite::kId), writes);  // nothing to retry
}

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

// A transfer's frames that reached the bus in time are one message even when the host reads them in two batches
// with a long step between: the reassembly timeout runs in the frames' bus time, not the host's reading time.
TEST(BoardLink, ATransferReadAcrossALongHostStepIsNotTimedOut) {
  ScriptedBus bus;
  app::SessionClock clock;
  app::RunStats st;
  app::BoardLink link(bus, hp::Profile::kClassic, app::Requirements{}, "scene.toml", "test", 5.0, clock, st);
  Quiet quiet;
  hp::ToolState ts{};
  ts.point = {0.01f, 0.02f, 0.0f};
  ts.axis = {0.0f, 0.0f, 1.0f};
  std::vector<ht::CanFrame> frames;
  std::uint8_t tid = 3;
  const std::int64_t t0 = ht::wall_clock_ns();
  (void)hp::send(ts, hp::Profile::kClassic, tid, [&](const hp::Frame& f) {
    ht::CanFrame c{};
    c.id = f.id;
    c.len = f.len;
    for (std::size_t i = 0; i < f.len; ++i) c.data[i] = f.data[i];
    c.timestamp_ns = t0 + static_cast<std::int64_t>(frames.size()) * 150'000;  // back to back on a 1 Mbit/s bus
    frames.push_back(c);
  });
  ASSERT_GT(frames.size(), 2u);  // classic frames: the tool state is a multi-frame transfer
  const std::size_t half = frames.size() / 2;
  for (std::size_t i = 0; i < half; ++i) bus.inbox.push_back(frames[i]);
  link.receive(std::chrono::microseconds(0), quiet);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));  // a host step longer than the 50 ms timeout
  for (std::size_t i = half; i < frames.size(); ++i) bus.inbox.push_back(frames[i]);
  link.receive(std::chrono::microseconds(0), quiet);
  EXPECT_EQ(st.decode_errors, 0u);
  EXPECT_EQ(quiet.tool_states, 1);
}
