#include "vbus/server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "transport/socketcand_codec.hpp"
#include "vbus/control.hpp"

namespace hapticsim::vbus {

namespace sc = transport::socketcand;
using transport::CanFrame;

namespace {

std::int64_t mono_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::int64_t real_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

struct Server::Session {
  int fd = -1;
  std::uint16_t peer_port = 0;
  sc::ElementReader reader{4096};
  sc::Tokens tokens;
  std::string out;
  std::size_t out_pos = 0;
  int channel = -1;
  NodeId node = 0;
  bool raw = false;
  bool echo = false;
  bool closing = false;
  bool epollout = false;
  std::int64_t hold_until = 0;
  std::int64_t rx_time = 0;  // monotonic kernel receive time of the bytes being handled
  std::uint64_t overruns = 0;           // frames to this client dropped while its output was full
  std::uint64_t overruns_reported = 0;  // of those, already told to the client
  [[nodiscard]] std::size_t pending_bytes() const noexcept { return out.size() - out_pos; }
};

struct Server::Impl {
  ServerConfig cfg;
  std::vector<BusChannel> channels;
  std::vector<std::unique_ptr<Session>> sessions;
  std::vector<std::vector<Delivery>> deliveries;  // per channel, filled by advance(), emptied by fan_out()
  std::string scratch;
  int listen_fd = -1;
  int epoll_fd = -1;
  int timer_fd = -1;
  int stop_fd = -1;
  NodeId next_node = 1;
  std::int64_t wall_offset = 0;  // realtime - monotonic, fixed at start so timestamps are monotonic
  std::int64_t armed_at = -1;
  // epoll tags for the non-session descriptors (sessions use their own address).
  char tag_listen = 0;
  char tag_timer = 0;
  char tag_stop = 0;

  explicit Impl(ServerConfig c) : cfg(std::move(c)) {
    for (const ChannelSpec& spec : cfg.channels) {
      BusChannel::Options o = cfg.options;
      o.timing = spec.timing;
      channels.emplace_back(spec.name, o);
    }
    deliveries.resize(channels.size());
    for (auto& d : deliveries) d.reserve(1024);
    scratch.reserve(256);
  }

  ~Impl() {
    for (auto& s : sessions) {
      if (s->fd >= 0) ::close(s->fd);
    }
    for (int fd : {listen_fd, epoll_fd, timer_fd, stop_fd}) {
      if (fd >= 0) ::close(fd);
    }
  }

  int channel_index(std::string_view name) const {
    for (std::size_t i = 0; i < channels.size(); ++i) {
      if (channels[i].name() == name) return static_cast<int>(i);
    }
    return -1;
  }

  std::string channel_list() const {
    std::string s;
    for (const auto& c : channels) {
      if (!s.empty()) s += ',';
      s += c.name();
    }
    return s;
  }

  void watch(int fd, void* tag, std::uint32_t events) {
    epoll_event ev{};
    ev.events = events;
    ev.data.ptr = tag;
    epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev);
  }

  void reply(Session& s, std::string_view text) {
    s.out.append(text);
    flush(s, mono_ns(), true);
  }

  // Write buffered output. Frames wait while the session settles after its rawmode reply; replies do not.
  void flush(Session& s, std::int64_t now, bool force = false) {
    if (s.closing || (!force && now < s.hold_until)) return;
    while (s.out_pos < s.out.size()) {
      const ssize_t n = ::send(s.fd, s.out.data() + s.out_pos, s.out.size() - s.out_pos, MSG_NOSIGNAL);
      if (n > 0) {
        s.out_pos += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      s.closing = true;
      return;
    }
    if (s.out_pos == s.out.size()) {
      s.out.clear();
      s.out_pos = 0;
    } else if (s.out_pos > (1u << 16)) {
      s.out.erase(0, s.out_pos);
      s.out_pos = 0;
    }
    const bool want = s.pending_bytes() > 0;
    if (want != s.epollout) {
      epoll_event ev{};
      ev.events = EPOLLIN | EPOLLRDHUP | (want ? EPOLLOUT : 0u);
      ev.data.ptr = &s;
      epoll_ctl(epoll_fd, EPOLL_CTL_MOD, s.fd, &ev);
      s.epollout = want;
    }
  }

  void accept_all() {
    for (;;) {
      sockaddr_storage peer{};
      socklen_t len = sizeof peer;
      const int fd = accept4(listen_fd, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      // Kernel receive timestamps: a frame enters the bus model when it arrived, not when this thread got to
      // it, so a descheduled server does not turn its own delay into a backlog of frames on the modelled bus.
      setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
      auto s = std::make_unique<Session>();
      s->fd = fd;
      s->echo = cfg.echo_default;
      s->peer_port = ntohs(peer.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&peer)->sin6_port
                                                      : reinterpret_cast<sockaddr_in*>(&peer)->sin_port);
      watch(fd, s.get(), EPOLLIN | EPOLLRDHUP);
      Session& ref = *s;
      sessions.push_back(std::move(s));
      reply(ref, "< hi >");
    }
  }

  void read_session(Session& s) {
    char buf[16384];
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    for (;;) {
      // TCP reports one receive timestamp per read: that of the last segment consumed. When frames have piled up
      // (the server was descheduled), read them in small steps so each keeps roughly its own arrival time;
      // otherwise a stall would enter the bus model as one burst and come out amplified by the serialisation.
      // Above 16 KiB waiting (a flood) accuracy is given up for throughput.
      int avail = 0;
      ioctl(s.fd, FIONREAD, &avail);
      const std::size_t chunk = (avail > 96 && avail < 16384) ? 64 : sizeof buf;
      iovec iov{buf, chunk};
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof control;
      const ssize_t n = ::recvmsg(s.fd, &msg, 0);
      if (n > 0) {
        const std::int64_t now = mono_ns();
        s.rx_time = now;
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts{};
            std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
            const std::int64_t at = static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec - wall_offset;
            // Never in the future, and at most 100 ms back (a wall-clock step must not rewrite history).
            s.rx_time = std::clamp(at, now - 100'000'000, now);
          }
        }
        s.reader.feed(buf, static_cast<std::size_t>(n));
        std::string_view inner;
        while (!s.closing && s.reader.next(inner)) handle(s, inner);
        if (chunk == sizeof buf && static_cast<std::size_t>(n) < sizeof buf) return;
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
      s.closing = true;
      return;
    }
  }

  void handle(Session& s, std::string_view inner) {
    if (!sc::split(inner, s.tokens)) {
      reply(s, "< error too many tokens in one element >");
      return;
    }
    const sc::Tokens& t = s.tokens;
    const std::string_view cmd = t[0];
    const std::int64_t now = mono_ns();
    if (cmd == "send" || cmd == "fdsend") {
      if (s.channel < 0) {
        reply(s, "< error send before open: open a channel first >");
        return;
      }
      CanFrame f;
      const std::string_view err = sc::parse_send(t, f);
      if (!err.empty()) {
        scratch = "< error ";
        scratch.append(err);
        scratch += " >";
        reply(s, scratch);
        return;
      }
      BusChannel& ch = channels[static_cast<std::size_t>(s.channel)];
      ch.advance(now, deliveries[static_cast<std::size_t>(s.channel)]);
      const SubmitResult r = ch.submit(s.node, f, std::min(s.rx_time, now));
      // Every frame the bus refuses is answered to its sender (and counted in queue_drops): no silent drop.
      if (r != SubmitResult::kQueued) reply(s, refusal(f, r));
      return;
    }
    if (cmd == "open") {
      if (s.channel >= 0) {
        reply(s, "< error channel already open >");
        return;
      }
      const int idx = channel_index(t[1]);
      if (t.count != 2 || idx < 0) {
        scratch = "< error open: unknown channel '";
        scratch.append(t[1]);
        scratch += "', expected one of " + channel_list() + " >";
        reply(s, scratch);
        return;
      }
      s.channel = idx;
      s.node = next_node++;
      channels[static_cast<std::size_t>(idx)].add_node(s.node, s.peer_port);
      reply(s, "< ok >");
      return;
    }
    if (cmd == "rawmode") {
      if (s.channel < 0) {
        reply(s, "< error rawmode before open >");
        return;
      }
      reply(s, "< ok >");
      s.raw = true;
      s.hold_until = now + cfg.settle_ns;
      return;
    }
    if (cmd == "echo") {
      reply(s, "< echo >");
      return;
    }
    if (cmd == "bcmmode" || cmd == "controlmode" || cmd == "isotpmode") {
      reply(s, "< error only rawmode is supported >");
      return;
    }
    if (cmd == "vbus_echo") {
      if (t[1] != "on" && t[1] != "off") {
        reply(s, "< error vbus_echo: expected on or off >");
        return;
      }
      s.echo = t[1] == "on";
      reply(s, "< ok >");
      return;
    }
    if (cmd.substr(0, 5) == "vbus_") {
      // Bring every bus up to now first so a control change applies from this instant on.
      for (std::size_t ci = 0; ci < channels.size(); ++ci) channels[ci].advance(now, deliveries[ci]);
      ControlContext ctx{channels, now};
      scratch.clear();
      execute_control(ctx, t, scratch);
      reply(s, scratch);
      return;
    }
    scratch = "< error unknown command '";
    scratch.append(cmd);
    scratch += "' >";
    reply(s, scratch);
  }

  // `< error send ID: WHY, frame dropped >` for a frame the bus refused.
  const std::string& refusal(const CanFrame& f, SubmitResult r) {
    char id[16];
    std::snprintf(id, sizeof id, f.extended() ? "%08X" : "%03X", static_cast<unsigned>(f.id));
    scratch = "< error send ";
    scratch += id;
    switch (r) {
      case SubmitResult::kQueueFull:
        scratch += ": transmit queue full (" + std::to_string(cfg.options.queue_capacity) + " frames)";
        break;
      case SubmitResult::kBusOff: scratch += ": node is bus-off"; break;
      case SubmitResult::kCut: scratch += ": node is cut off the bus"; break;
      default: scratch += ": frame refused by the bus"; break;
    }
    scratch += ", frame dropped >";
    return scratch;
  }

  void fan_out(std::int64_t now) {
    for (std::size_t ci = 0; ci < channels.size(); ++ci) {
      BusChannel& ch = channels[ci];
      std::vector<Delivery>& due = deliveries[ci];
      ch.advance(now, due);
      for (const Delivery& d : due) {
        scratch.clear();
        sc::append_frame(scratch, d.frame, d.frame.timestamp_ns + wall_offset);
        for (auto& sp : sessions) {
          Session& s = *sp;
          if (s.closing || !s.raw || s.channel != static_cast<int>(ci)) continue;
          if (s.node == d.sender && !s.echo) continue;
          if (!ch.receives(s.node)) continue;
          if (s.pending_bytes() > cfg.max_output_bytes) {
            ++s.overruns;
            ch.note_receive_drop(s.node);
            continue;
          }
          if (s.overruns > s.overruns_reported) {
            // The reader caught up: tell it how many frames it lost, in order with the frames it gets.
            char note[160];
            std::snprintf(note, sizeof note,
                          "< error receive: %llu frame(s) to this node dropped, it read more than %zu bytes behind >",
                          static_cast<unsigned long long>(s.overruns - s.overruns_reported), cfg.max_output_bytes);
            s.out.append(note);
            s.overruns_reported = s.overruns;
          }
          s.out.append(scratch);
        }
      }
      due.clear();
    }
    for (auto& sp : sessions) {
      if (sp->pending_bytes() > 0) flush(*sp, now);
    }
  }

  void reap() {
    for (std::size_t i = 0; i < sessions.size();) {
      Session& s = *sessions[i];
      if (!s.closing) {
        ++i;
        continue;
      }
      if (s.channel >= 0) channels[static_cast<std::size_t>(s.channel)].remove_node(s.node);
      epoll_ctl(epoll_fd, EPOLL_CTL_DEL, s.fd, nullptr);
      ::close(s.fd);
      sessions.erase(sessions.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }

  void arm_timer() {
    std::int64_t next = kNever;
    for (const BusChannel& ch : channels) next = std::min(next, ch.next_event_ns());
    // A held session's frames go out when its hold ends. A hold that ended already but was not yet flushed
    // (this loop ran late, past hold_until, before any fan_out) still needs the timer, at once: filtering on
    // hold_until > now here disarmed the timer and left the frames queued until some unrelated event came.
    // A session waiting for the socket to take more (epollout) is woken by epoll, not by the timer.
    for (const auto& s : sessions) {
      if (s->pending_bytes() > 0 && !s->epollout && !s->closing) next = std::min(next, s->hold_until);
    }
    if (next == armed_at) return;
    itimerspec its{};
    if (next != kNever) {
      const std::int64_t at = std::max<std::int64_t>(next, 1);
      its.it_value.tv_sec = static_cast<time_t>(at / 1000000000);
      its.it_value.tv_nsec = static_cast<long>(at % 1000000000);
    }
    timerfd_settime(timer_fd, TFD_TIMER_ABSTIME, &its, nullptr);
    armed_at = next;
  }
};

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
Server::~Server() = default;

bool Server::start(std::string& error) {
  Impl& m = *impl_;
  if (m.channels.empty()) {
    error = "no channels configured";
    return false;
  }
  sockaddr_storage addr{};
  socklen_t len = 0;
  int family = AF_INET;
  auto* a4 = reinterpret_cast<sockaddr_in*>(&addr);
  auto* a6 = reinterpret_cast<sockaddr_in6*>(&addr);
  if (m.cfg.host == "127.0.0.1") {
    a4->sin_family = AF_INET;
    a4->sin_port = htons(m.cfg.port);
    inet_pton(AF_INET, "127.0.0.1", &a4->sin_addr);
    len = sizeof(sockaddr_in);
  } else if (m.cfg.host == "::1") {
    family = AF_INET6;
    a6->sin6_family = AF_INET6;
    a6->sin6_port = htons(m.cfg.port);
    a6->sin6_addr = in6addr_loopback;
    len = sizeof(sockaddr_in6);
  } else {
    error = "host '" + m.cfg.host + "': the virtual bus binds loopback only, expected 127.0.0.1 or ::1";
    return false;
  }
  m.listen_fd = ::socket(family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const int one = 1;
  setsockopt(m.listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (m.listen_fd < 0 || bind(m.listen_fd, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
      listen(m.listen_fd, 64) != 0) {
    error = "bind " + m.cfg.host + ":" + std::to_string(m.cfg.port) + ": " + std::strerror(errno);
    return false;
  }
  sockaddr_storage bound{};
  socklen_t blen = sizeof bound;
  getsockname(m.listen_fd, reinterpret_cast<sockaddr*>(&bound), &blen);
  port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&bound)->sin_port
                                  : reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  m.epoll_fd = epoll_create1(EPOLL_CLOEXEC);
  m.timer_fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  m.stop_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (m.epoll_fd < 0 || m.timer_fd < 0 || m.stop_fd < 0) {
    error = std::string("epoll/timerfd/eventfd: ") + std::strerror(errno);
    return false;
  }
  m.watch(m.listen_fd, &m.tag_listen, EPOLLIN);
  m.watch(m.timer_fd, &m.tag_timer, EPOLLIN);
  m.watch(m.stop_fd, &m.tag_stop, EPOLLIN);
  // Frames end at sub-100 us instants; the default 50 us timer slack would add that much latency to each.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  m.wall_offset = real_ns() - mono_ns();
  return true;
}

void Server::stop() noexcept {
  if (impl_->stop_fd >= 0) {
    const std::uint64_t one = 1;
    const ssize_t r = ::write(impl_->stop_fd, &one, sizeof one);
    (void)r;
  }
}

void Server::run() {
  Impl& m = *impl_;
  epoll_event events[64];
  bool running = true;
  while (running) {
    m.arm_timer();
    const int n = epoll_wait(m.epoll_fd, events, 64, -1);
    if (n < 0 && errno != EINTR) break;
    for (int i = 0; i < n; ++i) {
      void* tag = events[i].data.ptr;
      if (tag == &m.tag_listen) {
        m.accept_all();
      } else if (tag == &m.tag_timer) {
        std::uint64_t expirations = 0;
        const ssize_t r = ::read(m.timer_fd, &expirations, sizeof expirations);
        (void)r;
        m.armed_at = -1;
      } else if (tag == &m.tag_stop) {
        running = false;
      } else {
        auto* s = static_cast<Session*>(tag);
        if ((events[i].events & EPOLLIN) != 0) m.read_session(*s);
        if ((events[i].events & (EPOLLHUP | EPOLLERR)) != 0) s->closing = true;
        if ((events[i].events & EPOLLRDHUP) != 0) m.read_session(*s);  // drain, then the recv of 0 closes it
        if (!s->closing && (events[i].events & EPOLLOUT) != 0) m.flush(*s, mono_ns());
      }
    }
    m.fan_out(mono_ns());
    m.reap();
  }
}

}  // namespace hapticsim::vbus
