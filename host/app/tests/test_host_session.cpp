// HostSession against a scripted board on the in-process loopback bus: the handshake, the capability
// refusal, the patch download when the tool nears the surface, the patch state -> propagation -> ring
// update chain, and a board that stops answering (re-handshake). The board side is written here with
// the protocol codec, so the host is checked against the wire format, not against its own code.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "hapticsim/app/host_session.hpp"
#include "protocol/node_stream.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/transport.hpp"
#include "scene_fixture.hpp"
#include "transport/loopback.hpp"

using namespace hapticsim;
namespace hp = hapticsim::protocol;
using namespace std::chrono_literals;

namespace {

class FakeBoard {
 public:
  explicit FakeBoard(transport::LoopbackBus& bus, std::uint16_t features) : ep_(bus.connect(8192)), features_(features) {}

  template <typename Msg>
  void send(const Msg& m) {
    (void)hp::send(m, hp::Profile::kFd, tid_, [&](const hp::Frame& f) {
      transport::CanFrame c{};
      c.id = f.id;
      c.len = f.len;
      c.flags = transport::kFlagFd | transport::kFlagBrs;
      std::copy(f.data.begin(), f.data.begin() + f.len, c.data.begin());
      c.timestamp_ns = transport::wall_clock_ns();
      (void)ep_->send(c);
    });
  }

  // Handles what the host sent; answers identity requests.
  void service() {
    ep_->poll(1ms);
    std::array<transport::CanFrame, 256> fr{};
    const std::size_t n = ep_->receive(fr);
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = rx_.feed(static_cast<std::uint16_t>(fr[i].id), std::span<const std::uint8_t>(fr[i].data.data(), fr[i].len), 0);
      if (!r.complete) continue;
      (void)hp::decode_any(r.id, r.payload, [&](const auto& msg) {
        using M = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<M, hp::IdentityRequest>) {
          ++identity_requests;
          if (answer) {
            hp::Identity id{};
            id.version_major = hp::kProtocolVersionMajor;
            id.features = features_;
            id.max_nodes = 32;
            id.loop_rate = 1000;
            send(id);
          }
        } else if constexpr (std::is_same_v<M, hp::PatchDownload>) {
          patch = msg;
          ++downloads;
        } else if constexpr (std::is_same_v<M, hp::RingUpdate>) {
          last_ring = msg;
          ++rings;
        } else if constexpr (std::is_same_v<M, hp::HeartbeatHost>) {
          ++heartbeats;
        }
      });
    }
  }

  void tool(std::uint32_t tick, float z, bool contact) {
    hp::ToolState ts{};
    ts.tick = tick;
    ts.point = {0.0012f, 0.0021f, z};
    ts.axis = {0, 0, 1};
    ts.flags = contact ? hp::tool_flags::kInContact : std::uint8_t{0};
    send(ts);
  }

  // All patch nodes pressed down by `depth` (m), in slices of 19.
  void patch_state(float depth, std::uint8_t seq) {
    for (std::uint8_t first = 0; first < patch.node_count; first = static_cast<std::uint8_t>(first + 19)) {
      hp::PatchState ps{};
      ps.patch_id = patch.patch_id;
      ps.seq = seq;
      ps.first_node = first;
      ps.count = static_cast<std::uint8_t>(std::min(19, patch.node_count - first));
      std::array<std::array<float, 3>, 19> d{};
      for (auto& v : d) v = {0, 0, -depth};
      ps.scale = hp::pack_node_deltas(std::span<const std::array<float, 3>>(d.data(), ps.count), std::span<hp::NodeDelta>(ps.nodes.data(), ps.count));
      send(ps);
    }
  }

  bool answer = true;
  int identity_requests = 0, downloads = 0, rings = 0, heartbeats = 0;
  hp::PatchDownload patch{};
  hp::RingUpdate last_ring{};

 private:
  std::unique_ptr<transport::LoopbackEndpoint> ep_;
  std::uint16_t features_;
  std::uint8_t tid_ = 0;
  hp::Reassembler<2, hp::PatchDownload::kMaxSize> rx_{hp::Profile::kFd, 50000};
};

app::Options options(double seconds) {
  app::Options o;
  o.bus = "socketcand://127.0.0.1:1/can0";  // only printed: the loopback transport is passed in
  o.seconds = seconds;
  o.handshake_timeout = 1.0;
  o.ring_rate = 1000;
  return o;
}

}  // namespace

TEST(HostSession, PressDownloadsThePatchAndPropagatesTheStreamIntoRingUpdates) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(20), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  app::RunStats st;
  std::thread host([&] { st = session.run(stop); });
  // Handshake, then the tool comes down from 10 mm: the patch must arrive before it touches.
  for (int i = 0; i < 2000 && board.heartbeats == 0; ++i) board.service();
  ASSERT_GT(board.heartbeats, 0);
  std::uint32_t tick = 0;
  for (int i = 0; i < 2000 && board.downloads == 0; ++i) {
    const float z = std::max(0.0f, 0.010f - 0.00002f * static_cast<float>(i));
    board.tool(++tick, z, false);
    board.service();
  }
  ASSERT_EQ(board.downloads, 1);
  EXPECT_GT(board.patch.node_count, 3);
  EXPECT_GT(board.patch.ring_count, 0);
  // Press: the stream drives the host's propagation, whose ring positions come back (moved down).
  for (int i = 0; i < 3000 && board.rings < 20; ++i) {
    board.tool(++tick, -0.002f, true);
    board.patch_state(0.002f, static_cast<std::uint8_t>(i));
    board.service();
  }
  stop = true;
  host.join();
  ASSERT_GE(board.rings, 20);
  EXPECT_EQ(board.last_ring.patch_id, board.patch.patch_id);
  // The ring nodes follow the pressed patch downwards (negative z displacement).
  const auto d = hp::unpack_node_delta(board.last_ring.nodes[0], board.last_ring.scale);
  EXPECT_LT(d[2], 0.0f);
  EXPECT_GT(st.propagation_steps, 0u);
  EXPECT_EQ(st.downloads, 1u);
  EXPECT_EQ(st.decode_errors, 0u);
}

TEST(HostSession, RefusesABoardWithoutTheNeededFeature) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kPushFace);  // no cutting: the default scene's cautery needs it
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(20), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  std::string error;
  std::thread host([&] {
    try {
      (void)session.run(stop);
    } catch (const app::SessionError& e) {
      error = e.what();
    }
  });
  for (int i = 0; i < 3000 && error.empty(); ++i) board.service();
  stop = true;
  host.join();
  EXPECT_NE(error.find("lacks feature(s) cutting"), std::string::npos) << error;
  EXPECT_NE(error.find("default.toml"), std::string::npos) << error;
}

TEST(HostSession, NoBoardIsAClearTimeout) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  board.answer = false;
  app::HostSession session(mesh::load_scene(scene_path("grid.toml")), options(20), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  std::string error;
  std::thread host([&] {
    try {
      (void)session.run(stop);
    } catch (const app::SessionError& e) {
      error = e.what();
    }
  });
  for (int i = 0; i < 20000 && error.empty(); ++i) board.service();
  stop = true;
  host.join();
  EXPECT_NE(error.find("no identity reply"), std::string::npos) << error;
  EXPECT_GE(board.identity_requests, 2);  // it asked again while waiting
}
