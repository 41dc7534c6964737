// Latency and throughput of the virtual bus: 1 sender and 2 receivers (3 clients) on loopback, at 1k and 10k
// frames/s and flat out. Not run by ctest (tools/run-tests never runs benchmarks).
//
// Baseline, measured in the same run: the same sender -> 2 receivers fan-out over plain loopback TCP with the same
// text encoding, one hop and no bus (the lower bound for any TCP relay). The virtual bus adds a second hop and,
// with its timing model on, the modelled frame time (about 50 us for an 8-byte FD frame at 1/5 Mbit/s).
// Latency = receive time - send time carried in the payload (CLOCK_MONOTONIC, same machine). "bus" columns: send
// time -> the frame's bus timestamp (end of its modelled transmission), i.e. the part of the latency that is the
// modelled bus (frame time and arbitration queueing behind earlier frames), the rest being forwarding.
// The sender keeps an absolute schedule: after a stall it catches up in a burst, which a timed bus serialises
// like a real one (so on a loaded machine the timed rows show real bus queueing of a bursty sender).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <fcntl.h>
#include <poll.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "transport/socketcand_client.hpp"
#include "transport/socketcand_codec.hpp"
#include "vbus/frame_timing.hpp"
#include "vbus/server.hpp"
#include "hapticsim/cli.hpp"

using namespace hapticsim;
using transport::CanFrame;

namespace {

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

CanFrame stamped(std::uint32_t seq) {
  CanFrame f;
  f.id = 0x100;
  f.flags = transport::kFlagFd | transport::kFlagBrs;
  f.len = 8;
  f.id = 0x100 + (seq & 0x3F);
  const std::int64_t now = mono_ns();
  std::memcpy(f.data.data(), &now, sizeof now);
  return f;
}

std::int64_t latency_of(const CanFrame& f, std::int64_t now) {
  std::int64_t sent = 0;
  std::memcpy(&sent, f.data.data(), sizeof sent);
  return now - sent;
}

struct Result {
  double sent_per_s = 0;
  double delivered_per_s = 0;
  double p50_us = 0;
  double p99_us = 0;
  double bus_p50_us = -1;  // send -> the bus timestamp of the frame (modelled bus time + queueing); vbus only
  double bus_p99_us = -1;
  std::uint64_t lost = 0;
};

double percentile(std::vector<std::int64_t>& v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]) / 1000.0;
}

// One harness thread plays all three clients (so the run needs two busy threads, not four, on a shared machine):
// it sends when the next frame is due (rate 0: in bursts, as fast as the link takes them) and otherwise waits on
// the receivers' sockets. `send(i)` offers frame i, `recv(k, now, lat)` drains receiver k.
template <typename Send, typename Recv>
Result run_harness(Send&& send, Recv&& recv, const int rx_fd[2], double rate, std::uint32_t frames) {
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  std::vector<std::vector<std::int64_t>> lat(2);
  for (auto& v : lat) v.reserve(frames);
  const auto period = rate > 0 ? static_cast<std::int64_t>(1e9 / rate) : 0;
  const std::int64_t start = mono_ns();
  std::int64_t first = 0;
  std::int64_t last = 0;
  std::int64_t sent_done = 0;
  std::uint32_t i = 0;
  std::int64_t quiet_since = 0;
  while (lat[0].size() + lat[1].size() < 2ull * frames) {
    std::int64_t now = mono_ns();
    if (i < frames) {
      // Rate 0: a burst, then service the receivers so neither side's buffers fill up.
      std::uint32_t burst = period > 0 ? frames : 32;
      while (i < frames && burst-- > 0 && (period == 0 || now >= start + static_cast<std::int64_t>(i) * period)) {
        send(i++);
      }
      if (i == frames) sent_done = mono_ns();
    } else if (quiet_since == 0) {
      quiet_since = now;
    } else if (now - quiet_since > 300'000'000) {
      break;  // what has not arrived 0.3 s after the last frame is lost
    }
    now = mono_ns();
    std::int64_t wait = 2'000'000;
    if (i < frames) {
      wait = period > 0 ? std::max<std::int64_t>(start + static_cast<std::int64_t>(i) * period - now, 0) : 0;
    }
    pollfd p[2] = {{rx_fd[0], POLLIN, 0}, {rx_fd[1], POLLIN, 0}};
    const timespec ts{static_cast<time_t>(wait / 1000000000), static_cast<long>(wait % 1000000000)};
    ppoll(p, 2, &ts, nullptr);
    for (int k = 0; k < 2; ++k) {
      auto& mine = lat[static_cast<std::size_t>(k)];
      const std::size_t before = mine.size();
      recv(k, mono_ns(), mine);
      if (mine.size() != before) {
        last = mono_ns();
        if (first == 0) first = last;
        quiet_since = 0;
      }
    }
  }
  Result r;
  const std::int64_t send_end = sent_done > 0 ? sent_done : mono_ns();
  r.sent_per_s = static_cast<double>(i) / (static_cast<double>(send_end - start) / 1e9);
  std::vector<std::int64_t> all;
  for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
  r.lost = 2ull * frames - all.size();
  r.delivered_per_s = last > first ? static_cast<double>(all.size()) / (static_cast<double>(last - first) / 1e9) : 0;
  r.p50_us = percentile(all, 0.50);
  r.p99_us = percentile(all, 0.99);
  return r;
}

// Virtual bus: the server in its own thread, the three socketcand clients in the harness thread.
Result run_vbus(std::uint32_t bitrate, double rate, std::uint32_t frames) {
  vbus::ServerConfig cfg;
  cfg.channels = {vbus::ChannelSpec{"can0", vbus::BusTiming{bitrate, 5'000'000, vbus::Stuffing::kExact}}};
  cfg.options.queue_capacity = 1u << 16;
  vbus::Server server(cfg);
  std::string err;
  if (!server.start(err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    std::exit(1);
  }
  std::thread srv([&] { server.run(); });
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  const std::int64_t wall_offset = static_cast<std::int64_t>(wall.tv_sec) * 1000000000 + wall.tv_nsec - mono_ns();
  std::vector<std::int64_t> bus_delay;
  bus_delay.reserve(frames);
  transport::SocketcandConfig cc;
  cc.port = server.port();
  cc.rx_capacity = 1u << 16;
  cc.tx_buffer_bytes = 16u << 20;
  transport::SocketcandClient tx(cc);
  transport::SocketcandClient rx0(cc);
  transport::SocketcandClient rx1(cc);
  transport::SocketcandClient* rx[2] = {&rx0, &rx1};
  tx.wait_ready(std::chrono::seconds(5));
  for (auto* r : rx) r->wait_ready(std::chrono::seconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(80));  // past the 50 ms handshake settle time
  const int fds[2] = {rx0.fd(), rx1.fd()};
  std::array<CanFrame, 256> buf{};
  const Result res = run_harness(
      [&](std::uint32_t i) {
        const CanFrame f = stamped(i);
        while (tx.send(f) == transport::Status::kWouldBlock) tx.poll(std::chrono::microseconds(50));
      },
      [&](int k, std::int64_t now, std::vector<std::int64_t>& out) {
        std::size_t n = 0;
        while ((n = rx[k]->receive(buf)) > 0) {
          for (std::size_t j = 0; j < n; ++j) {
            const std::int64_t l = latency_of(buf[j], now);
            out.push_back(l);
            // The bus timestamp is wall time; the payload carries monotonic send time.
            if (k == 0) bus_delay.push_back(buf[j].timestamp_ns - wall_offset - (now - l));
          }
        }
      },
      fds, rate, frames);
  server.stop();
  srv.join();
  Result r = res;
  r.bus_p50_us = percentile(bus_delay, 0.50);
  r.bus_p99_us = percentile(bus_delay, 0.99);
  return r;
}

// Baseline: the sender writes the same < fdframe > text straight to two receivers over loopback TCP.
Result run_baseline(double rate, std::uint32_t frames) {
  const int lfd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  bind(lfd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  listen(lfd, 4);
  socklen_t len = sizeof a;
  getsockname(lfd, reinterpret_cast<sockaddr*>(&a), &len);
  int cli[2];
  int srv[2];
  const int one = 1;
  for (int i = 0; i < 2; ++i) {
    cli[i] = ::socket(AF_INET, SOCK_STREAM, 0);
    connect(cli[i], reinterpret_cast<sockaddr*>(&a), sizeof a);
    fcntl(cli[i], F_SETFL, O_NONBLOCK);
    srv[i] = accept(lfd, nullptr, nullptr);
    setsockopt(srv[i], IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  transport::socketcand::ElementReader reader[2];
  transport::socketcand::Tokens tok;
  std::string text;
  std::vector<char> buf(65536);
  const Result res = run_harness(
      [&](std::uint32_t i) {
        text.clear();
        transport::socketcand::append_frame(text, stamped(i), 0);
        for (int k = 0; k < 2; ++k) {
          const ssize_t w = ::send(srv[k], text.data(), text.size(), MSG_NOSIGNAL);
          (void)w;
        }
      },
      [&](int k, std::int64_t now, std::vector<std::int64_t>& out) {
        for (;;) {
          const ssize_t n = ::recv(cli[k], buf.data(), buf.size(), 0);
          if (n <= 0) return;
          reader[k].feed(buf.data(), static_cast<std::size_t>(n));
          std::string_view inner;
          while (reader[k].next(inner)) {
            CanFrame fr;
            if (transport::socketcand::split(inner, tok) && transport::socketcand::parse_frame(tok, fr).empty()) {
              out.push_back(latency_of(fr, now));
            }
          }
        }
      },
      cli, rate, frames);
  for (int i = 0; i < 2; ++i) {
    ::close(cli[i]);
    ::close(srv[i]);
  }
  ::close(lfd);
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::no_options(argc, argv, "hapticsim_vbus_bench",
                             "usage: hapticsim_vbus_bench\n"
                             "Latency (us, send to receive) and throughput (frames/s) of the virtual bus: 1 sender and\n"
                             "2 receivers on loopback at 1k and 10k frames/s and flat out, next to plain loopback TCP\n"
                             "(the baseline, measured in the same run). No options.\n"
                             "exit status: 0 done, 1 the bus could not start, 2 bad command line (one line on stderr).\n");
  struct Row {
    const char* name;
    double rate;
    std::uint32_t frames;
  };
  const Row rates[] = {{"1k/s", 1000, 2000}, {"10k/s", 10000, 20000}, {"max", 0, 100000}};
  const vbus::BusTiming fd{1'000'000, 5'000'000, vbus::Stuffing::kWorstCase};
  const double frame_us = static_cast<double>(vbus::frame_duration_ns(stamped(0), fd)) / 1000.0;
  std::printf("3 clients (1 sender, 2 receivers) in one harness thread + the server thread; 8-byte FD+BRS frames\n");
  std::printf("timed bus: one frame holds the bus up to %.1f us (worst-case stuffing), so 10k/s is up to %.0f %% load\n",
              frame_us, frame_us * 10000.0 / 1e4);
  std::printf("%-24s %-6s %9s %12s %10s %10s %9s %10s %10s %7s\n", "path", "rate", "sent/s", "delivered/s",
              "p50 us", "p99 us", "p99/base", "bus p50", "bus p99", "lost");
  for (const Row& r : rates) {
    Result base = run_baseline(r.rate, r.frames);
    const auto print = [&](const char* name, const Result& x) {
      char bus50[16] = "-";
      char bus99[16] = "-";
      if (x.bus_p50_us >= 0) {
        std::snprintf(bus50, sizeof bus50, "%.1f", x.bus_p50_us);
        std::snprintf(bus99, sizeof bus99, "%.1f", x.bus_p99_us);
      }
      std::printf("%-24s %-6s %9.0f %12.0f %10.1f %10.1f %9.2f %10s %10s %7llu\n", name, r.name, x.sent_per_s,
                  x.delivered_per_s, x.p50_us, x.p99_us, base.p99_us > 0 ? x.p99_us / base.p99_us : 0.0, bus50,
                  bus99, static_cast<unsigned long long>(x.lost));
    };
    print("baseline tcp 1 hop", base);
    print("vbus ideal (no timing)", run_vbus(0, r.rate, r.frames));
    print("vbus FD 1M/5M timed", run_vbus(1'000'000, r.rate, r.frames));
  }
  return 0;
}
