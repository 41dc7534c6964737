// HostSession against a scripted board on the in-process loopback bus: the handshake, the capability
// refusal, the patch download when the tool nears the surface, the patch state -> propagation -> ring
// update chain, and a board that stops answering (re-handshake). The board side is written here with
// the protocol codec, so the host is checked against the wire format, not against its own code.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <thread>

#include "hapticsim/app/host_session.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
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

  // An identity the host did not ask for (a rebooting board or a stray node), with these features.
  void identify(std::uint16_t features) {
    hp::Identity id{};
    id.version_major = hp::kProtocolVersionMajor;
    id.features = features;
    id.max_nodes = 32;
    id.loop_rate = 1000;
    send(id);
  }
  void set_features(std::uint16_t f) { features_ = f; }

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
          // As a board checks it: every face has non-zero area at the decoded home positions (board
          // nodes: home; ring nodes: their position), or the whole patch is rejected.
          for (std::size_t k = 0; k < msg.face_count; ++k) {
            std::array<std::array<double, 3>, 3> p{};
            for (std::size_t c = 0; c < 3; ++c) {
              const std::size_t v = msg.faces[k].n[c];
              const auto& src = v < msg.node_count ? msg.nodes[v].home : msg.ring[v - msg.node_count].pos;
              for (std::size_t d = 0; d < 3; ++d) p[c][d] = static_cast<double>(src[d]);
            }
            const double ux = p[1][0] - p[0][0], uy = p[1][1] - p[0][1], uz = p[1][2] - p[0][2];
            const double vx = p[2][0] - p[0][0], vy = p[2][1] - p[0][1], vz = p[2][2] - p[0][2];
            const double cx = uy * vz - uz * vy, cy = uz * vx - ux * vz, cz = ux * vy - uy * vx;
            if (!(cx * cx + cy * cy + cz * cz > 0.0)) ++flat_faces;
          }
        } else if constexpr (std::is_same_v<M, hp::RingUpdate>) {
          last_ring = msg;
          ++rings;
          for (std::size_t k = 0; k < msg.count; ++k) {
            for (const float c : hp::unpack_node_delta(msg.nodes[k], msg.scale)) max_ring_delta = std::max(max_ring_delta, std::fabs(c));
          }
        } else if constexpr (std::is_same_v<M, hp::HeartbeatHost>) {
          ++heartbeats;
        } else if constexpr (std::is_same_v<M, hp::RegisterWrite>) {
          hp::RegisterReply rep{};
          rep.reg = msg.reg;
          rep.seq = msg.seq;
          rep.status = refuse_writes ? hp::RegisterStatus::kUnsupportedFeature : hp::RegisterStatus::kOk;
          rep.value = refuse_writes ? 0u : msg.value;
          if (msg.reg == hp::Register::kTechnique) {
            technique = static_cast<int>(msg.value);
            technique_before_arm = arms == 0;
          }
          send(rep);
        } else if constexpr (std::is_same_v<M, hp::Command>) {
          if (msg.op == hp::CommandOp::kDisarm) ++disarms;
          if (msg.op == hp::CommandOp::kArm) {
            ++arms;
            if (downloads > 0) ++arms_with_patch;
          }
          hp::CommandReply rep{};
          rep.op = msg.op;
          rep.seq = msg.seq;
          rep.status = hp::CommandStatus::kOk;
          rep.state = hp::BoardState::kReady;
          send(rep);
        }
      });
    }
  }

  void tool(std::uint32_t tick, float z, bool contact, float x = 0.0012f, std::uint8_t extra_flags = 0) {
    hp::ToolState ts{};
    ts.tick = tick;
    ts.point = {x, 0.0021f, z};
    ts.axis = {0, 0, 1};
    ts.flags = static_cast<std::uint8_t>((contact ? hp::tool_flags::kInContact : 0) | extra_flags);
    send(ts);
  }

  void cut(hp::CutKind kind, float x, float z) {
    hp::CutEvent ce{};
    ce.kind = kind;
    ce.patch_id = patch.patch_id;
    ce.face = 0;
    ce.flags = static_cast<std::uint8_t>(hp::tool_flags::kInContact | (kind == hp::CutKind::kCutStop ? 0 : hp::tool_flags::kCutting));
    ce.point = {x - patch.origin[0], 0.0021f - patch.origin[1], z - patch.origin[2]};
    ce.force = 2.5f;
    send(ce);
  }

  // Services until the host's first heartbeat, then sends tool samples `z` m above the surface (not in
  // contact) until the patch arrives; returns the last tick sent.
  std::uint32_t approach(float z) {
    for (int i = 0; i < 2000 && heartbeats == 0; ++i) service();
    std::uint32_t tick = 0;
    for (int i = 0; i < 2000 && heartbeats > 0 && downloads == 0; ++i) {
      tool(++tick, z, false);
      service();
    }
    return tick;
  }

  // One tick in contact: the tool `depth` m down and every patch node with it.
  void press(std::uint32_t tick, float depth, int seq) {
    tool(tick, -depth, true);
    patch_state(depth, static_cast<std::uint8_t>(seq));
    service();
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
  bool refuse_writes = false;
  int disarms = 0;
  int technique = -1;
  bool technique_before_arm = false;
  int identity_requests = 0, downloads = 0, rings = 0, heartbeats = 0, arms = 0, arms_with_patch = 0, flat_faces = 0;
  hp::PatchDownload patch{};
  hp::RingUpdate last_ring{};
  float max_ring_delta = 0;  // m: the largest coordinate of any ring node's displacement received (NaN sticks)

 private:
  std::unique_ptr<transport::LoopbackEndpoint> ep_;
  std::uint16_t features_;
  std::uint8_t tid_ = 0;
  hp::Reassembler<2, hp::PatchDownload::kMaxSize> rx_{hp::Profile::kFd, 50000};
};

// Runs a session on `scene` against `board` until it ends by itself (at most `services` board services) and
// returns why it ended (RunStats::error).
std::string run_until_it_ends(transport::LoopbackBus& bus, FakeBoard& board, const char* scene, int services);

app::Options options(double seconds) {
  app::Options o;
  o.bus = "socketcand://127.0.0.1:1/can0";  // only printed: the loopback transport is passed in
  o.seconds = seconds;
  o.handshake_timeout = 1.0;
  o.ring_rate = 1000;
  return o;
}

std::string run_until_it_ends(transport::LoopbackBus& bus, FakeBoard& board, const char* scene, int services) {
  auto host_ep = bus.connect(8192);
  app::HostSession session(mesh::load_scene(scene_path(scene)), options(20), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  std::string error;
  std::atomic<bool> done{false};
  std::thread host([&] {
    error = session.run(stop).error;
    done = true;
  });
  for (int i = 0; i < services && !done; ++i) board.service();
  stop = true;
  host.join();
  return error;
}

}  // namespace

TEST(HostSession, PressDownloadsThePatchAndPropagatesTheStreamIntoRingUpdates) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  // A long run limit: the test stops the host itself; under sanitizers on a loaded machine it is slow.
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(600), *host_ep, nullptr);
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
  // Protocol 2.0: an explicit arm after the handshake and another once the patch is on the board.
  EXPECT_GE(board.arms, 2);
  EXPECT_GE(board.arms_with_patch, 1);
  EXPECT_EQ(st.command_refusals, 0u);
  // The board runs the driven tool's technique (the default scene's cautery: push face), set before it is armed.
  EXPECT_EQ(board.technique, static_cast<int>(hp::Technique::kPushFace));
  EXPECT_TRUE(board.technique_before_arm);
  EXPECT_GE(st.register_writes_ok, 1u);
  // Protocol 2.0 patches: home springs in the node records, none as a spring from a node to itself.
  for (std::size_t k = 0; k < board.patch.spring_count; ++k) EXPECT_NE(board.patch.springs[k].a, board.patch.springs[k].b);
  for (std::size_t k = 0; k < board.patch.node_count; ++k) EXPECT_FLOAT_EQ(board.patch.nodes[k].home_k_s, 10.0f);
}

// A cut sequence from the board (cut_start, the tool moving while the board reports cutting, cut_stop):
// the host subdivides the faces the tool crossed (host/cutting), the mesh grows, the patch is rebuilt on
// the new topology and downloaded again, and the run goes on (ring updates for the new patch).
TEST(HostSession, CutEventsChangeTheTopologyAndThePatchIsSentAgain) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(600), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  app::RunStats st;
  std::thread host([&] { st = session.run(stop); });
  std::uint32_t tick = board.approach(0.002f);
  ASSERT_GT(board.heartbeats, 0);
  ASSERT_EQ(board.downloads, 1);
  for (int i = 0; i < 50; ++i) board.press(++tick, 0.001f, i);
  const int before_cut = board.downloads;
  board.cut(hp::CutKind::kCutStart, 0.0012f, -0.001f);
  board.service();
  // 14 mm along +x in 0.1 mm steps: several faces of the 4 mm disc mesh.
  float x = 0.0012f;
  for (int i = 0; i < 140; ++i) {
    x += 0.0001f;
    board.tool(++tick, -0.001f, true, x, hp::tool_flags::kCutting);
    board.service();
  }
  board.cut(hp::CutKind::kCutStop, x, -0.001f);
  board.tool(++tick, -0.001f, true, x);
  // The host may lag (sanitizers, a loaded machine): wait until the re-download after the cut arrives.
  const auto give_up = std::chrono::steady_clock::now() + 180s;  // generous: no timing is asserted
  while (board.downloads == before_cut && std::chrono::steady_clock::now() < give_up) board.service();
  ASSERT_GT(board.downloads, before_cut);
  for (int i = 0; i < 200; ++i) board.service();  // the rest of the cut's re-downloads
  const int rings_after_cut = board.rings;
  // The host keeps running on the cut mesh: the new patch's stream still turns into ring updates.
  for (int i = 0; board.rings < rings_after_cut + 10 && std::chrono::steady_clock::now() < give_up; ++i) {
    board.tool(++tick, -0.001f, true, x);
    board.patch_state(0.001f, static_cast<std::uint8_t>(i));
    board.service();
  }
  stop = true;
  host.join();
  EXPECT_EQ(st.cuts_started, 1u);
  EXPECT_GT(st.cut_transitions, 1u);
  EXPECT_GT(st.faces_now, st.faces_start);
  EXPECT_GT(st.nodes_now, st.nodes_start);
  EXPECT_GT(board.downloads, before_cut);
  EXPECT_GE(st.cut_downloads, 1u);
  EXPECT_GE(board.rings, rings_after_cut + 10);
  EXPECT_EQ(board.last_ring.patch_id, board.patch.patch_id);
  EXPECT_EQ(board.flat_faces, 0) << "a patch after the cut has a zero-area face the board would reject";
  EXPECT_EQ(st.handler_errors, 0u);
  EXPECT_EQ(st.decode_errors, 0u);
}

TEST(HostSession, RefusesABoardWithoutTheNeededFeature) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kPushFace);  // no cutting: the default scene's cautery needs it
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(20), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  std::string error;
  std::atomic<bool> done{false};
  std::thread host([&] {
    error = session.run(stop).error;
    done = true;
  });
  for (int i = 0; i < 3000 && !done; ++i) board.service();
  stop = true;
  host.join();
  EXPECT_NE(error.find("lacks feature(s) cutting"), std::string::npos) << error;
  EXPECT_NE(error.find("default.toml"), std::string::npos) << error;
}

// A board that re-identifies mid-run without what the scene needs (a reboot into another image, a stray node) does
// not end the run: it is disarmed, the host keeps its state and hands the run back when a capable board answers.
// Replies to commands the host never sent are counted as unsolicited, not as refusals.
TEST(HostSession, AReidentifyingBoardNeverEndsTheRun) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(600), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  app::RunStats st;
  std::thread host([&] { st = session.run(stop); });
  for (int i = 0; i < 2000 && board.heartbeats == 0; ++i) board.service();
  ASSERT_GT(board.heartbeats, 0);
  // An identity with no features in the middle of the run, then the board answers identity requests so too.
  board.set_features(0);
  board.identify(0);
  for (int i = 0; i < 300; ++i) board.service();
  EXPECT_GE(board.disarms, 1);
  hp::CommandReply stray{};
  stray.op = hp::CommandOp::kArm;
  stray.seq = 200;  // no such command was sent
  stray.status = hp::CommandStatus::kWrongState;
  board.send(stray);
  for (int i = 0; i < 100; ++i) board.service();
  // The board comes back able to run the scene: a new handshake.
  board.set_features(hp::feature_bits::kAll);
  const int arms = board.arms;
  for (int i = 0; i < 3000 && board.arms == arms; ++i) board.service();
  stop = true;
  host.join();
  EXPECT_TRUE(st.error.empty()) << st.error;
  EXPECT_GT(board.arms, arms);
  EXPECT_GE(st.reidentifications, 1u);
  EXPECT_GE(st.handshakes, 2u);
  EXPECT_EQ(st.unsolicited_replies, 1u);
  EXPECT_EQ(st.command_refusals, 0u);
}

// A storm of leaving-patch events (a faulty or hostile board) becomes at most one download per flow-control
// interval, never a download per event, and the host's transfers stay whole.
TEST(HostSession, AContactEventStormIsCoalescedIntoFewDownloads) {
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  app::HostSession session(mesh::load_scene(scene_path("default.toml")), options(600), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  app::RunStats st;
  std::thread host([&] { st = session.run(stop); });
  for (int i = 0; i < 2000 && board.heartbeats == 0; ++i) board.service();
  std::uint32_t tick = 0;
  for (int i = 0; i < 2000 && board.downloads == 0; ++i) {
    board.tool(++tick, std::max(0.0f, 0.010f - 0.00002f * static_cast<float>(i)), false);
    board.service();
  }
  ASSERT_EQ(board.downloads, 1);
  // The tool pressed in over another part of the disc, then 50 leaving-patch events in a burst.
  for (int k = 0; k < 5; ++k) {
    board.tool(++tick, -0.001f, true, 0.012f);
    board.service();
  }
  const int before = board.downloads;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 50; ++k) {
    hp::ContactEvent ce{};
    ce.kind = hp::ContactKind::kLeavingPatch;
    ce.patch_id = board.patch.patch_id;
    board.send(ce);
    board.tool(++tick, -0.001f, true, 0.012f);
    board.service();
  }
  const double burst_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (int i = 0; i < 200; ++i) board.service();
  stop = true;
  host.join();
  const int storm = board.downloads - before;
  EXPECT_GE(storm, 1);
  // One download per 50 ms interval at most (plus the one the burst may find ready at its start).
  EXPECT_LE(storm, 2 + static_cast<int>(burst_s / 0.05)) << burst_s << " s burst";
  EXPECT_GT(st.downloads_deferred, 0u);
  EXPECT_EQ(st.decode_errors, 0u);
}

// A board that will not run the scene's technique would render another technique's force: the run ends with a
// message naming the scene and the technique.
TEST(HostSession, RefusedTechniqueEndsTheRunClearly) {
  transport::LoopbackBus bus;
  FakeBoard board(bus, hp::feature_bits::kAll);
  board.refuse_writes = true;
  const std::string error = run_until_it_ends(bus, board, "grid.toml", 3000);
  EXPECT_NE(error.find("refused technique 2"), std::string::npos) << error;
  EXPECT_NE(error.find("grid.toml"), std::string::npos) << error;
}

TEST(HostSession, NoBoardIsAClearTimeout) {
  transport::LoopbackBus bus;
  FakeBoard board(bus, hp::feature_bits::kAll);
  board.answer = false;
  const std::string error = run_until_it_ends(bus, board, "grid.toml", 20000);
  EXPECT_NE(error.find("no identity reply"), std::string::npos) << error;
  EXPECT_GE(board.identity_requests, 2);  // it asked again while waiting
}

// A scene within the explicit bound at rest (undamped, dt at 0.99 of it, so the policy keeps it) and a press
// of five edge lengths at once: the stretched springs stiffen the mesh beyond the bound and the run blows up.
// The host's guard catches it (counted, logged, in the summary) and rolls it back, so every ring it sends
// stays a press: finite and within the scene's bounds.
TEST(HostSession, ABlowUpInTheRunIsCaughtAndNoRingCarriesIt) {
  mesh::Scene scene = mesh::load_scene(scene_path("default.toml"));
  for (auto& o : scene.objects) {
    std::fill(o.mesh.kd.begin(), o.mesh.kd.end(), 0.0);
    std::fill(o.mesh.home_kd.begin(), o.mesh.home_kd.end(), 0.0);
  }
  const double dt_max = physics::scene_stability(scene, physics::scene_propagation_config(scene)).bound.dt_max;
  scene.solver.dt = 0.99 * dt_max;
  scene.solver.substeps = 1;
  const physics::Bounds box = physics::scene_bounds(scene);
  transport::LoopbackBus bus;
  auto host_ep = bus.connect(8192);
  FakeBoard board(bus, hp::feature_bits::kAll);
  app::HostSession session(std::move(scene), options(600), *host_ep, nullptr);
  std::atomic<bool> stop{false};
  app::RunStats st;
  std::thread host([&] { st = session.run(stop); });
  std::uint32_t tick = board.approach(0.002f);
  ASSERT_EQ(board.downloads, 1) << "handshake and patch download first (heartbeats " << board.heartbeats << ")";
  const auto give_up = std::chrono::steady_clock::now() + 180s;  // generous: no timing is asserted
  for (int i = 0; (i < 400 || board.rings < 20) && std::chrono::steady_clock::now() < give_up; ++i) board.press(++tick, 0.02f, i);
  stop = true;
  host.join();
  EXPECT_GT(st.guard_non_finite + st.guard_energy_growth + st.guard_out_of_bounds, 0u) << "the press did not blow the run up";
  EXPECT_TRUE(st.guard_switched_to_implicit);
  EXPECT_NE(st.guard_last_event.find("rolled back to the last good state"), std::string::npos) << st.guard_last_event;
  EXPECT_NE(app::summary_text(st).find("UNSTABLE: run-time guard caught"), std::string::npos);
  EXPECT_NE(app::summary_json(st).find("\"guard_switched_to_implicit\": true"), std::string::npos);
  ASSERT_GE(board.rings, 20);
  // Every ring displacement finite and no larger than the scene's bounds allow (the press is 2 cm).
  EXPECT_TRUE(std::isfinite(board.max_ring_delta));
  EXPECT_LT(board.max_ring_delta, box.hi.x - box.lo.x);
  EXPECT_EQ(st.handler_errors, 0u);
}
