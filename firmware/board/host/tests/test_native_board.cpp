// The native board's own parts: the tick scheduler's catch-up rule, the command line, the frame conversion,
// the heap trap, and the board on an in-process bus answering as the protocol says.
#include <gtest/gtest.h>

#include <array>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "app/features.hpp"
#include "host/heap_guard.hpp"
#include "host/native_board.hpp"
#include "host/native_options.hpp"
#include "host/tick_scheduler.hpp"
#include "protocol/spec_messages.hpp"
#include "transport/loopback.hpp"

namespace hn = hapticsim::board::native;
namespace proto = hapticsim::protocol;
namespace tr = hapticsim::transport;

namespace {

constexpr std::int64_t kP = 100'000;  // 10 kHz

TEST(TickScheduler, OnTimeWakeUpsRunOneTickEachWithoutOverruns) {
  hn::TickScheduler s(1'000, kP, 10);
  EXPECT_EQ(s.due(999), 0u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(s.due(1'000 + i * kP + kP / 2), 1u) << i;
  EXPECT_EQ(s.stats().ticks, 50u);
  EXPECT_EQ(s.stats().overruns, 0u);
  EXPECT_EQ(s.stats().skipped, 0u);
  EXPECT_EQ(s.stats().max_late_ns, kP / 2);
  EXPECT_EQ(s.next_deadline_ns(), 1'000 + 50 * kP);
}

TEST(TickScheduler, LateWakeUpCatchesUpAndCountsOverruns) {
  hn::TickScheduler s(0, kP, 10);
  // 3.5 periods late: the ticks of deadlines 0, P, 2P, 3P are due; those of 0, P and 2P start a period late or more.
  EXPECT_EQ(s.due(3 * kP + kP / 2), 4u);
  EXPECT_EQ(s.stats().overruns, 3u);
  EXPECT_EQ(s.stats().skipped, 0u);
  EXPECT_EQ(s.stats().max_late_ns, 3 * kP + kP / 2);
  EXPECT_EQ(s.due(4 * kP), 1u);  // back on the grid
  EXPECT_EQ(s.stats().overruns, 3u);
}

TEST(TickScheduler, CatchUpIsBoundedAndTheRestSkipped) {
  hn::TickScheduler s(0, kP, 10);
  EXPECT_EQ(s.due(100 * kP), 10u);  // 101 owed
  EXPECT_EQ(s.stats().skipped, 91u);
  EXPECT_EQ(s.stats().ticks, 10u);
  EXPECT_EQ(s.next_deadline_ns(), 101 * kP);
  EXPECT_EQ(s.due(101 * kP), 1u);
  EXPECT_EQ(s.stats().skipped, 91u);
}

hn::ParseResult parse(std::initializer_list<const char*> args, hn::Options* o, std::string* err) {
  std::array<const char*, 24> argv{"hapticsim-board-native"};
  int argc = 1;
  for (const char* a : args) argv[static_cast<std::size_t>(argc++)] = a;
  return hn::parse_options(argc, argv.data(), o, err);
}

TEST(NativeOptions, DefaultsAndValues) {
  hn::Options o;
  std::string err;
  ASSERT_EQ(parse({"--bus-port", "4000"}, &o, &err), hn::ParseResult::kRun) << err;
  EXPECT_EQ(o.bus_port, 4000);
  EXPECT_EQ(o.bus_host, "127.0.0.1");
  EXPECT_EQ(o.channel, "can0");
  EXPECT_FALSE(o.classic);
  EXPECT_EQ(o.sensor_port, 0);
  EXPECT_EQ(o.max_catchup, 100u);
  EXPECT_DOUBLE_EQ(o.duration_s, 0.0);
  ASSERT_EQ(parse({"--bus-port=1", "--channel", "can1", "--profile", "classic", "--sensor-port", "5000",
                   "--max-catchup", "7", "--duration", "1.5", "--bus-host", "::1"},
                  &o, &err),
            hn::ParseResult::kRun)
      << err;
  EXPECT_EQ(o.channel, "can1");
  EXPECT_TRUE(o.classic);
  EXPECT_EQ(o.sensor_port, 5000);
  EXPECT_EQ(o.max_catchup, 7u);
  EXPECT_DOUBLE_EQ(o.duration_s, 1.5);
  EXPECT_EQ(o.bus_host, "::1");
  EXPECT_EQ(parse({"--help"}, &o, &err), hn::ParseResult::kHelp);
}

TEST(NativeOptions, BadUsageNamesTheOptionAndTheExpectation) {
  hn::Options o;
  std::string err;
  struct Case {
    std::initializer_list<const char*> args;
    const char* want;
  };
  const Case cases[] = {
      {{}, "--bus-port is required"},
      {{"--bus-port", "0"}, "--bus-port '0': expected a TCP port 1..65535"},
      {{"--bus-port", "70000"}, "--bus-port '70000': expected a TCP port 1..65535"},
      {{"--bus-port", "12x"}, "--bus-port '12x'"},
      {{"--bus-port", "1", "--bus-host", "10.0.0.1"}, "--bus-host '10.0.0.1': expected a loopback address"},
      {{"--bus-port", "1", "--profile", "fdx"}, "--profile 'fdx': expected fd or classic"},
      {{"--bus-port", "1", "--max-catchup", "0"}, "--max-catchup '0': expected a tick count 1..100000"},
      {{"--bus-port", "1", "--duration", "-1"}, "--duration '-1': expected seconds"},
      {{"--bus-port", "1", "--duration", "nan"}, "--duration 'nan'"},
      {{"--bus-port", "1", "--frobnicate"}, "unknown option '--frobnicate'"},
      {{"--bus-port"}, "--bus-port: missing value"},
  };
  for (const auto& [args, want] : cases) {
    err.clear();
    EXPECT_EQ(parse(args, &o, &err), hn::ParseResult::kError) << want;
    EXPECT_NE(err.find(want), std::string::npos) << "got: " << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
}

TEST(FrameConversion, RoundTripAndRefusals) {
  proto::Frame f{};
  f.id = 0x123;
  f.len = 12;
  f.fd = true;
  for (std::uint8_t i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  const tr::CanFrame c = hn::to_can_frame(f);
  EXPECT_TRUE(c.fd());
  EXPECT_TRUE(c.brs());
  EXPECT_TRUE(tr::frame_problem(c).empty());
  proto::Frame back{};
  ASSERT_TRUE(hn::from_can_frame(c, &back));
  EXPECT_EQ(back.id, f.id);
  EXPECT_EQ(back.len, f.len);
  EXPECT_TRUE(back.fd);
  EXPECT_EQ(back.data, f.data);
  tr::CanFrame ext = c;
  ext.flags |= tr::kFlagExtended;
  EXPECT_FALSE(hn::from_can_frame(ext, &back));
}

TEST(HeapGuardDeathTest, AllocationInsideTheFirmwareRegionEndsTheProcess) {
  auto outside = std::make_unique<int>(1);  // allowed: the host side of the board
  EXPECT_EQ(*outside, 1);
  EXPECT_EXIT(
      {
        hn::FirmwareRegion region;
        int* volatile inside = new int(2);  // volatile: the allocation cannot be elided
        delete inside;
      },
      ::testing::ExitedWithCode(hn::kExitHeapInFirmware), "operator new inside the firmware");
}

// The board on an in-process bus, the host side a second endpoint of it.
struct Rig {
  tr::LoopbackBus bus;
  std::unique_ptr<tr::LoopbackEndpoint> board_end = bus.connect();
  std::unique_ptr<tr::LoopbackEndpoint> host_end = bus.connect();
  std::unique_ptr<hn::NativeBoard> board = std::make_unique<hn::NativeBoard>(*board_end, proto::Profile::kFd);

  template <typename Msg>
  void host_send(const Msg& m) {
    std::uint8_t tid = 0;
    (void)proto::send(m, proto::Profile::kFd, tid,
                      [&](const proto::Frame& f) { ASSERT_EQ(host_end->send(hn::to_can_frame(f)), tr::Status::kOk); });
  }
  std::vector<proto::Frame> host_receive() {
    std::vector<proto::Frame> out;
    std::array<tr::CanFrame, 64> in{};
    for (std::size_t n = host_end->receive(in); n > 0; n = host_end->receive(in)) {
      for (std::size_t i = 0; i < n; ++i) {
        proto::Frame f{};
        if (hn::from_can_frame(in[i], &f)) out.push_back(f);
      }
    }
    return out;
  }
};

TEST(NativeBoard, AnswersIdentityAndRegistersOnTheBus) {
  Rig r;
  ASSERT_EQ(r.board->boot(nullptr), 0);
  r.host_send(proto::IdentityRequest{proto::kProtocolVersionMajor, proto::kProtocolVersionMinor});
  r.host_send(proto::RegisterRead{proto::Register::kLoopRate, 9});
  r.board->serve_bus();
  r.board->flush_bus();
  const auto got = r.host_receive();
  ASSERT_EQ(got.size(), 2u);
  proto::Identity id{};
  ASSERT_EQ(got[0].id, proto::Identity::kId);
  ASSERT_EQ(proto::decode(got[0].bytes(), id), proto::Error::kOk);
  EXPECT_EQ(id.features, hapticsim::fw::kCapabilities);
  proto::RegisterReply rep{};
  ASSERT_EQ(proto::decode(got[1].bytes(), rep), proto::Error::kOk);
  EXPECT_EQ(rep.status, proto::RegisterStatus::kOk);
  EXPECT_EQ(rep.value, 10000u);
  EXPECT_EQ(rep.seq, 9);
  EXPECT_EQ(r.board->endpoint().counters().rx_frames, 2u);
}

TEST(NativeBoard, TicksEmitTheHeartbeatAndDriveTheActuatorStub) {
  Rig r;
  ASSERT_EQ(r.board->boot(nullptr), 0);
  // The default heartbeat period is 100 ms: 1000 ticks at 10 kHz hold at least one.
  for (int i = 0; i < 1000; ++i) r.board->tick();
  r.board->flush_bus();
  int heartbeats = 0;
  for (const proto::Frame& f : r.host_receive()) heartbeats += f.id == proto::HeartbeatBoard::kId ? 1 : 0;
  EXPECT_GE(heartbeats, 1);
  EXPECT_EQ(r.board->app().uptime_ticks(), 1000u);
  EXPECT_EQ(r.board->actuator().commands, 1000u);
  EXPECT_EQ(r.board->actuator().nonzero, 0u);  // idle and no tool: no force
}

TEST(NativeBoard, PoseSampleIsAcknowledgedAfterTheTickThatRanOnIt) {
  Rig r;
  ASSERT_EQ(r.board->boot(nullptr), 0);
  hapticsim::fw::PoseSample s;
  s.seq = 42;
  s.tool.point = {0.01f, 0.02f, 0.03f};
  s.tool.axis = {0.0f, 0.0f, 1.0f};
  r.board->on_sensor_frame(hapticsim::fw::encode_pose_sample(s));
  proto::Frame ack{};
  EXPECT_FALSE(r.board->take_pose_ack(&ack));  // no tick ran on it yet
  r.board->tick();
  r.board->tick();
  ASSERT_TRUE(r.board->take_pose_ack(&ack));
  EXPECT_FALSE(r.board->take_pose_ack(&ack));
  EXPECT_EQ(ack.id, hapticsim::fw::kPoseAckId);
  EXPECT_EQ(ack.data[0], 42);
  EXPECT_EQ(ack.data[4], 1);  // the tick after the first tick on the sample
  EXPECT_EQ(r.board->pose_samples(), 1u);
  proto::Frame bad = hapticsim::fw::encode_pose_sample(s);
  bad.len = 8;
  r.board->on_sensor_frame(bad);
  EXPECT_EQ(r.board->pose_errors(), 1u);
}

}  // namespace
