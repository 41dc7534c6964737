// The server over real loopback sockets, with the C++ socketcand client transport.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "transport/socketcand_client.hpp"
#include "vbus/server.hpp"

using namespace hapticsim::vbus;
using namespace hapticsim::transport;
using namespace std::chrono_literals;

namespace {

class RunningServer {
 public:
  explicit RunningServer(std::uint16_t port = 0, std::uint32_t bitrate = 1'000'000) {
    ServerConfig cfg;
    cfg.port = port;
    cfg.channels = {ChannelSpec{"can0", BusTiming{bitrate, 5'000'000, Stuffing::kExact}},
                    ChannelSpec{"can1", BusTiming{500'000, 2'000'000, Stuffing::kExact}}};
    server_ = std::make_unique<Server>(cfg);
    std::string err;
    ok_ = server_->start(err);
    EXPECT_TRUE(ok_) << err;
    if (ok_) thread_ = std::thread([this] { server_->run(); });
  }
  ~RunningServer() {
    server_->stop();
    if (thread_.joinable()) thread_.join();
  }
  [[nodiscard]] std::uint16_t port() const { return server_->port(); }

 private:
  std::unique_ptr<Server> server_;
  std::thread thread_;
  bool ok_ = false;
};

SocketcandConfig client_cfg(std::uint16_t port, const char* channel, bool own = false) {
  SocketcandConfig c;
  c.port = port;
  c.channel = channel;
  c.receive_own = own;
  c.reconnect_min = 10ms;
  c.reconnect_max = 100ms;
  return c;
}

// Receive until `n` frames arrived or 5 s passed (a timeout, not a timing assertion).
std::vector<CanFrame> collect(SocketcandClient& c, std::size_t n) {
  std::vector<CanFrame> got;
  std::array<CanFrame, 64> buf{};
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (got.size() < n && std::chrono::steady_clock::now() < deadline) {
    c.poll(20ms);
    const std::size_t k = c.receive(buf);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(k));
  }
  return got;
}

CanFrame make(std::uint32_t id, std::uint8_t len, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::size_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(0xC0 + i);
  return f;
}

// A blocking raw TCP client for exact protocol checks and control commands.
class Raw {
 public:
  explicit Raw(std::uint16_t port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    EXPECT_EQ(::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    timeval tv{5, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Raw() { ::close(fd_); }
  void send(const std::string& s) { EXPECT_EQ(::send(fd_, s.data(), s.size(), 0), static_cast<ssize_t>(s.size())); }
  // One recv, as python-can's handshake does.
  std::string recv_once() {
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  }
  // Read until a complete element arrives (replies may be split by TCP).
  std::string element() {
    while (pending_.find('>') == std::string::npos) {
      const std::string more = recv_once();
      if (more.empty()) break;
      pending_ += more;
    }
    const auto e = pending_.find('>');
    if (e == std::string::npos) return {};
    std::string el = pending_.substr(0, e + 1);
    pending_.erase(0, e + 1);
    return el;
  }
  std::string command(const std::string& s) {
    send(s);
    return element();
  }

 private:
  int fd_ = -1;
  std::string pending_;
};

// A free port below the kernel's ephemeral range (32768..60999 by default). The restart test needs the port to stay
// ours while no server holds it; an ephemeral one could be handed to another test's server in that gap.
std::uint16_t free_port_below_ephemeral_range() {
  std::random_device rd;
  for (int attempt = 0; attempt < 200; ++attempt) {
    const auto port = static_cast<std::uint16_t>(20000 + rd() % 12000);
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    if (ok) return port;
  }
  return 0;
}

std::uint64_t stat_value(const std::string& reply, const std::string& key) {
  const auto p = reply.find(" " + key + "=");
  if (p == std::string::npos) return UINT64_MAX;
  return std::stoull(reply.substr(p + key.size() + 2));
}

}  // namespace

TEST(Server, ClassicAndFdFramesBothWays) {
  RunningServer srv;
  SocketcandClient a(client_cfg(srv.port(), "can0"));
  SocketcandClient b(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(a.wait_ready(5s));
  ASSERT_TRUE(b.wait_ready(5s));
  const CanFrame classic = make(0x123, 8);
  const CanFrame ext = make(0x1ABCDEF, 3, kFlagExtended);
  const CanFrame fd = make(0x321, 64, kFlagFd | kFlagBrs);
  const CanFrame fd_ext = make(0x10000, 12, kFlagFd | kFlagExtended);
  ASSERT_EQ(a.send(classic), Status::kOk);
  ASSERT_EQ(a.send(ext), Status::kOk);
  ASSERT_EQ(a.send(fd), Status::kOk);
  auto got = collect(b, 3);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0], classic);
  EXPECT_EQ(got[1], ext);
  EXPECT_EQ(got[2], fd);
  EXPECT_GT(got[0].timestamp_ns, 0);
  EXPECT_LE(got[0].timestamp_ns, got[2].timestamp_ns);
  ASSERT_EQ(b.send(fd_ext), Status::kOk);
  got = collect(a, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], fd_ext);
  // The sender does not hear itself unless it asked for echo.
  std::array<CanFrame, 4> buf{};
  EXPECT_EQ(b.receive(buf), 0u);
  // Frames a socketcand raw mode cannot express are refused by the client, not sent.
  EXPECT_EQ(a.send(make(0x1, 0, kFlagRtr)), Status::kInvalid);
  EXPECT_EQ(a.send(make(0x800, 1)), Status::kInvalid);
}

TEST(Server, ChannelsAreSeparateBusesAndEchoIsPerClient) {
  RunningServer srv;
  SocketcandClient a(client_cfg(srv.port(), "can0", true));
  SocketcandClient b(client_cfg(srv.port(), "can0"));
  SocketcandClient c(client_cfg(srv.port(), "can1"));
  SocketcandClient d(client_cfg(srv.port(), "can1"));
  for (auto* x : {&a, &b, &c, &d}) ASSERT_TRUE(x->wait_ready(5s));
  // Let a's < vbus_echo on > reach the server before it sends (the client sends it right after the handshake).
  Raw ctl(srv.port());
  ctl.element();
  ASSERT_EQ(ctl.command("< vbus_channels >"), "< vbus_channels can0 can1 >");
  a.poll(10ms);
  ASSERT_EQ(a.send(make(0x10, 1)), Status::kOk);
  ASSERT_EQ(c.send(make(0x20, 2)), Status::kOk);
  const auto on_b = collect(b, 1);
  const auto on_d = collect(d, 1);
  ASSERT_EQ(on_b.size(), 1u);
  EXPECT_EQ(on_b[0].id, 0x10u);
  ASSERT_EQ(on_d.size(), 1u);
  EXPECT_EQ(on_d[0].id, 0x20u);
  const auto own = collect(a, 1);
  ASSERT_EQ(own.size(), 1u);
  EXPECT_EQ(own[0].id, 0x10u);
  std::array<CanFrame, 4> buf{};
  EXPECT_EQ(c.receive(buf), 0u);  // c hears d's channel only, and d sent nothing
}

TEST(Server, HandshakeRepliesArriveAloneEvenOnABusyChannel) {
  RunningServer srv;
  SocketcandClient flood(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(flood.wait_ready(5s));
  Raw ctl(srv.port());
  ASSERT_EQ(ctl.element(), "< hi >");
  ASSERT_EQ(ctl.command("< vbus_fault can0 babble id=0x7F0 len=8 >"), "< ok >");
  for (int i = 0; i < 3; ++i) {
    Raw r(srv.port());
    EXPECT_EQ(r.recv_once(), "< hi >");
    r.send("< open can0 >");
    EXPECT_EQ(r.recv_once(), "< ok >");
    r.send("< rawmode >");
    EXPECT_EQ(r.recv_once(), "< ok >");
    EXPECT_EQ(r.element().rfind("< frame 7F0 ", 0), 0u);  // and then the babble arrives
  }
  EXPECT_EQ(ctl.command("< vbus_fault can0 babble off >"), "< ok >");
}

TEST(Server, BadInputGetsAnErrorAndTheServerCarriesOn) {
  RunningServer srv;
  Raw r(srv.port());
  ASSERT_EQ(r.element(), "< hi >");
  EXPECT_EQ(r.command("< send 123 1 00 >"), "< error send before open: open a channel first >");
  EXPECT_NE(r.command("< open can7 >").find("unknown channel 'can7', expected one of can0,can1"), std::string::npos);
  EXPECT_EQ(r.command("< open can0 >"), "< ok >");
  EXPECT_EQ(r.command("< send 12 1 00 >"), "< error identifier must have 3 (standard) or 8 (extended) hex digits >");
  EXPECT_EQ(r.command("< fdsend 123 0 0D 00 >"), "< error fdsend LEN must be hex and one of 0..8,12,16,20,24,32,48,64 >");
  r.send("garbage without brackets");
  EXPECT_EQ(r.command("< bcmmode >"), "< error only rawmode is supported >");
  EXPECT_EQ(r.command("< echo >"), "< echo >");
}

TEST(Server, FaultsAndStatisticsThroughTheControlCommands) {
  RunningServer srv;
  SocketcandClient a(client_cfg(srv.port(), "can0"));
  SocketcandClient b(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(a.wait_ready(5s));
  ASSERT_TRUE(b.wait_ready(5s));
  Raw ctl(srv.port());
  ctl.element();
  ASSERT_EQ(ctl.command("< vbus_fault can0 drop p=1 >"), "< ok >");
  for (std::uint32_t i = 0; i < 20; ++i) ASSERT_EQ(a.send(make(0x100 + i, 8)), Status::kOk);
  std::string stats;
  for (int i = 0; i < 500 && stat_value(stats, "dropped") != 20; ++i) {
    a.poll(1ms);
    stats = ctl.command("< vbus_stats can0 >");
  }
  EXPECT_EQ(stat_value(stats, "dropped"), 20u) << stats;
  EXPECT_EQ(stat_value(stats, "delivered"), 0u);
  ASSERT_EQ(ctl.command("< vbus_fault can0 clear >"), "< ok >");
  ASSERT_EQ(a.send(make(0x7AB, 2)), Status::kOk);
  const auto got = collect(b, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x7ABu);
  // Cut b by its TCP port: a's frames stop reaching it; the bus still carries them.
  ASSERT_EQ(ctl.command("< vbus_fault can0 cut port=" + std::to_string(b.local_port()) + " >"), "< ok >");
  const std::string nodes = ctl.command("< vbus_nodes can0 >");
  EXPECT_NE(nodes.find("port=" + std::to_string(b.local_port()) + ",state=active,tec=0,rec=0,cut=1"), std::string::npos)
      << nodes;
  const std::string ids = ctl.command("< vbus_ids can0 >");
  EXPECT_NE(ids.find("id=7AB,frames=1,"), std::string::npos) << ids;
}

TEST(Server, ClientReconnectsAfterServerRestart) {
  const std::uint16_t port = free_port_below_ephemeral_range();
  ASSERT_NE(port, 0);
  auto first = std::make_unique<RunningServer>(port);
  ASSERT_EQ(first->port(), port);
  SocketcandClient a(client_cfg(port, "can0"));
  ASSERT_TRUE(a.wait_ready(5s));
  EXPECT_EQ(a.stats().connects, 1u);
  first.reset();  // the server goes away
  for (int i = 0; i < 500 && a.state() == LinkState::kReady; ++i) a.poll(10ms);
  EXPECT_NE(a.state(), LinkState::kReady);
  EXPECT_EQ(a.send(make(0x1, 1)), Status::kNotConnected);
  RunningServer second(port);
  ASSERT_EQ(second.port(), port);
  ASSERT_TRUE(a.wait_ready(10s));
  EXPECT_EQ(a.stats().connects, 2u);
  SocketcandClient b(client_cfg(port, "can0"));
  ASSERT_TRUE(b.wait_ready(5s));
  ASSERT_EQ(a.send(make(0x55, 4)), Status::kOk);
  const auto got = collect(b, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x55u);
}

TEST(Server, AnUnknownChannelEndsTheClientsWaitWithTheServersReason) {
  RunningServer srv;
  SocketcandClient c(client_cfg(srv.port(), "nope"));
  // The wait ends on the refusal, long before its timeout (which is only the test's guard).
  EXPECT_FALSE(c.wait_ready(30s));
  EXPECT_TRUE(c.refused());
  EXPECT_NE(c.last_error().find("unknown channel 'nope'"), std::string::npos) << c.last_error();
  EXPECT_NE(c.last_error().find("can0"), std::string::npos) << c.last_error();
  SocketcandClient ok(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(ok.wait_ready(5s));
  EXPECT_FALSE(ok.refused());
  EXPECT_TRUE(ok.last_error().empty()) << ok.last_error();
}

TEST(Server, ANonListeningPortIsNamedAsConnectRefused) {
  std::uint16_t port = 0;
  {
    RunningServer gone;
    port = gone.port();
  }
  SocketcandClient c(client_cfg(port, "can0"));
  EXPECT_FALSE(c.wait_ready(300ms));
  EXPECT_FALSE(c.refused());
  EXPECT_NE(c.last_error().find("connect: Connection refused"), std::string::npos) << c.last_error();
}

TEST(Server, RefusesNonLoopbackHost) {
  ServerConfig cfg;
  cfg.host = "0.0.0.0";
  cfg.channels = {ChannelSpec{"can0", {}}};
  Server s(cfg);
  std::string err;
  EXPECT_FALSE(s.start(err));
  EXPECT_NE(err.find("loopback only"), std::string::npos);
}

TEST(Server, SurvivesRandomAndMutatedInput) {
  RunningServer srv;
  SocketcandClient peer(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(peer.wait_ready(5s));
  const std::vector<std::string> seeds = {
      "< open can0 >", "< rawmode >", "< send 123 2 01 02 >", "< fdsend 00000123 1 40 " + std::string(128, 'A') + " >",
      "< vbus_fault can0 drop p=0.5 >", "< vbus_fault can0 babble id=0x7FF len=8 period_us=1000 >",
      "< vbus_node can0 node=1 tec=300 >", "< vbus_config can0 bitrate=125000 >", "< vbus_stats can0 >",
      "< vbus_ids can0 >", "< vbus_nodes can0 >", "< vbus_fault can0 reorder p=1 hold_us=100 >",
      "< vbus_fault can0 corrupt p=0.5 retransmit=1 >", "< vbus_pause can0 >", "< vbus_resume can0 >"};
  std::mt19937 rng(1234);
  const char alphabet[] = "<> =0123456789abcdefxX.-_,:ABCDEFvbus";
  for (int round = 0; round < 3; ++round) {
    Raw r(srv.port());
    std::string blob;
    for (int i = 0; i < 400; ++i) {
      std::string s = seeds[rng() % seeds.size()];
      const int edits = static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !s.empty(); ++e) {
        const std::size_t at = rng() % s.size();
        switch (rng() % 3) {
          case 0: s[at] = alphabet[rng() % (sizeof alphabet - 1)]; break;
          case 1: s.erase(at, 1 + rng() % 4); break;
          default: s.insert(at, std::string(1 + rng() % 8, alphabet[rng() % (sizeof alphabet - 1)])); break;
        }
      }
      blob += s;
      if (rng() % 50 == 0) blob += std::string(3000, 'z');  // overlong garbage
    }
    r.send(blob);
    r.send("< vbus_fault can0 clear >< vbus_config can0 bitrate=1000000 >< vbus_resume can0 >< echo >");
    // Every reply up to our echo arrives; the server is still serving.
    std::string el;
    for (int i = 0; i < 100000 && el != "< echo >"; ++i) {
      el = r.element();
      if (el.empty()) break;  // the 5 s receive timeout passed: the server stopped answering
    }
    EXPECT_EQ(el, "< echo >");
  }
  Raw check(srv.port());
  EXPECT_EQ(check.element(), "< hi >");
  EXPECT_EQ(check.command("< vbus_channels >"), "< vbus_channels can0 can1 >");
}

// A full transmit queue drops frames, and every dropped frame is answered to its sender and counted.
TEST(Server, EveryFrameTheBusRefusesIsAnsweredToItsSenderAndCounted) {
  RunningServer srv;
  Raw ctl(srv.port());
  ctl.element();
  Raw node(srv.port());
  ASSERT_EQ(node.element(), "< hi >");
  ASSERT_EQ(node.command("< open can0 >"), "< ok >");
  ASSERT_EQ(node.command("< rawmode >"), "< ok >");
  // A held bus: nothing leaves the node's queue, so frames beyond its capacity cannot be queued.
  ASSERT_EQ(ctl.command("< vbus_pause can0 >"), "< ok >");
  constexpr std::size_t kCapacity = BusChannel::Options{}.queue_capacity;
  constexpr std::size_t kExtra = 7;
  std::string burst;
  for (std::size_t i = 0; i < kCapacity + kExtra; ++i) burst += "< send 123 2 AA BB >";
  node.send(burst);
  for (std::size_t i = 0; i < kExtra; ++i) {
    EXPECT_EQ(node.element(), "< error send 123: transmit queue full (" + std::to_string(kCapacity) +
                                  " frames), frame dropped >");
  }
  const std::string stats = ctl.command("< vbus_stats can0 >");
  EXPECT_EQ(stat_value(stats, "queue_drops"), kExtra) << stats;
  EXPECT_EQ(stat_value(stats, "pending"), kCapacity) << stats;
  EXPECT_EQ(stat_value(stats, "receive_drops"), 0u) << stats;
  // A cut node's frames never reach the bus: refused and answered the same way.
  ASSERT_EQ(ctl.command("< vbus_resume can0 >"), "< ok >");
  const std::string nodes = ctl.command("< vbus_nodes can0 >");
  const auto at = nodes.find("node=");
  ASSERT_NE(at, std::string::npos) << nodes;
  const std::string id = nodes.substr(at + 5, nodes.find(',', at) - at - 5);
  ASSERT_EQ(ctl.command("< vbus_fault can0 cut node=" + id + " >"), "< ok >");
  node.send("< fdsend 0000ABCD 1 2 0102 >");
  EXPECT_EQ(node.element(), "< error send 0000ABCD: node is cut off the bus, frame dropped >");
  EXPECT_NE(ctl.command("< vbus_nodes can0 >").find(",queue_drops=" + std::to_string(kExtra + 1) + ","),
            std::string::npos);
}

// Flow control by confirmation: a client never has more frames in flight than its window, so its queue on the bus
// never overflows however long the bus is held; the echoes of its frames open the window again.
TEST(Server, AConfirmingClientNeverOverrunsItsQueueOnTheBus) {
  RunningServer srv;
  Raw ctl(srv.port());
  ctl.element();
  SocketcandConfig cfg = client_cfg(srv.port(), "can0");
  cfg.confirm_window = 64;
  SocketcandClient a(cfg);
  SocketcandClient b(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(a.wait_ready(5s));
  ASSERT_TRUE(b.wait_ready(5s));
  EXPECT_TRUE(a.confirms_own());
  ASSERT_EQ(ctl.command("< vbus_pause can0 >"), "< ok >");
  std::size_t accepted = 0;
  for (int i = 0; i < 2000; ++i) {
    const Status s = a.send(make(0x300, 8));
    if (s == Status::kOk) ++accepted;
    else EXPECT_EQ(s, Status::kWouldBlock);
  }
  EXPECT_EQ(accepted, cfg.confirm_window);
  EXPECT_EQ(a.tx_room(), 0u);
  ASSERT_EQ(ctl.command("< vbus_resume can0 >"), "< ok >");
  const auto got = collect(b, accepted);
  EXPECT_EQ(got.size(), accepted);
  // Every echo confirmed: the whole window is free again, flagged echoes came back to the sender.
  std::array<CanFrame, 128> buf{};
  std::size_t own = 0;
  for (int i = 0; i < 500 && a.stats().tx_confirmed < accepted; ++i) {
    a.poll(2ms);
    const std::size_t k = a.receive(buf);
    for (std::size_t j = 0; j < k; ++j) own += (buf[j].flags & kFlagOwn) != 0 ? 1u : 0u;
  }
  EXPECT_EQ(a.stats().tx_confirmed, accepted);
  EXPECT_EQ(a.tx_room(), cfg.confirm_window);
  EXPECT_GT(own, 0u);
  EXPECT_EQ(stat_value(ctl.command("< vbus_stats can0 >"), "queue_drops"), 0u);
}

// Without a window the same burst overruns the node's queue, and each refusal reaches the C++ client's statistics.
TEST(Server, AClientWithoutAWindowIsToldOfEveryFrameTheBusDropped) {
  RunningServer srv;
  Raw ctl(srv.port());
  ctl.element();
  SocketcandClient a(client_cfg(srv.port(), "can0"));
  ASSERT_TRUE(a.wait_ready(5s));
  ASSERT_EQ(ctl.command("< vbus_pause can0 >"), "< ok >");
  constexpr std::size_t kCapacity = BusChannel::Options{}.queue_capacity;
  for (std::size_t i = 0; i < kCapacity + 10; ++i) ASSERT_EQ(a.send(make(0x301, 8)), Status::kOk);
  for (int i = 0; i < 500 && a.stats().tx_refused < 10; ++i) a.poll(2ms);
  EXPECT_EQ(a.stats().tx_refused, 10u);
  EXPECT_EQ(stat_value(ctl.command("< vbus_stats can0 >"), "queue_drops"), 10u);
}
