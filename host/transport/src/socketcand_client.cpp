#include "transport/socketcand_client.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace hapticsim::transport {
namespace {

std::int64_t mono_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

timespec to_timespec(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  return ts;
}

}  // namespace

SocketcandClient::SocketcandClient(SocketcandConfig config)
    : cfg_(std::move(config)),
      backoff_ns_(std::chrono::nanoseconds(cfg_.reconnect_min).count()),
      rx_(cfg_.rx_capacity),
      in_flight_(cfg_.confirm_window) {
  out_.reserve(4096);
  service();
}

SocketcandClient::~SocketcandClient() { close_link(); }

LinkState SocketcandClient::state() const {
  switch (phase_) {
    case Phase::kIdle: return LinkState::kDisconnected;
    case Phase::kReady: return LinkState::kReady;
    default: return LinkState::kConnecting;
  }
}

void SocketcandClient::close_link() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  local_port_ = 0;
  phase_ = Phase::kIdle;
  reader_.clear();
  out_.clear();
  out_pos_ = 0;
  in_flight_.clear();
  confirming_ = false;
  echo_asked_ = false;
}

void SocketcandClient::disconnect() {
  close_link();
  next_attempt_ns_ = mono_ns() + backoff_ns_;
}

void SocketcandClient::start_connect(std::int64_t now) {
  // Whatever happens next, the following attempt waits longer (reset on a completed handshake).
  next_attempt_ns_ = now + backoff_ns_;
  backoff_ns_ = std::min<std::int64_t>(backoff_ns_ * 2, std::chrono::nanoseconds(cfg_.reconnect_max).count());

  sockaddr_storage addr{};
  socklen_t len = 0;
  int family = AF_INET;
  auto* a4 = reinterpret_cast<sockaddr_in*>(&addr);
  auto* a6 = reinterpret_cast<sockaddr_in6*>(&addr);
  if (inet_pton(AF_INET, cfg_.host.c_str(), &a4->sin_addr) == 1) {
    a4->sin_family = AF_INET;
    a4->sin_port = htons(cfg_.port);
    len = sizeof(sockaddr_in);
  } else if (inet_pton(AF_INET6, cfg_.host.c_str(), &a6->sin6_addr) == 1) {
    family = AF_INET6;
    a6->sin6_family = AF_INET6;
    a6->sin6_port = htons(cfg_.port);
    len = sizeof(sockaddr_in6);
  } else {
    ++stats_.protocol_errors;  // not a numeric address: nothing to connect to, keep backing off
    last_error_ = "host '" + cfg_.host + "': expected a numeric IPv4 or IPv6 address";
    return;
  }
  fd_ = ::socket(family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    last_error_ = std::string("socket: ") + std::strerror(errno);
    return;
  }
  const int one = 1;
  setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  const int rc = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), len);
  if (rc == 0) {
    phase_ = Phase::kAwaitHi;
  } else if (errno == EINPROGRESS) {
    phase_ = Phase::kConnecting;
  } else {
    last_error_ = std::string("connect: ") + std::strerror(errno);
    close_link();
    return;
  }
  sockaddr_storage local{};
  socklen_t llen = sizeof local;
  if (getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &llen) == 0) {
    local_port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&local)->sin_port
                                          : reinterpret_cast<sockaddr_in6*>(&local)->sin6_port);
  }
}

void SocketcandClient::check_connect() {
  pollfd p{fd_, POLLOUT, 0};
  if (::poll(&p, 1, 0) <= 0) return;
  int err = 0;
  socklen_t len = sizeof err;
  getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
  if (err != 0) {
    last_error_ = std::string("connect: ") + std::strerror(err);
    close_link();
    return;
  }
  phase_ = Phase::kAwaitHi;
}

void SocketcandClient::refuse(std::string_view inner) {
  ++stats_.protocol_errors;
  const auto first = inner.find_first_not_of(' ');
  const auto last = inner.find_last_not_of(' ');
  last_error_ = first == std::string_view::npos ? std::string("an empty reply")
                                                : std::string(inner.substr(first, last - first + 1));
  refused_ = true;
  disconnect();
}

void SocketcandClient::write_text(std::string_view text) {
  out_.append(text);
  flush();
}

void SocketcandClient::flush() {
  while (fd_ >= 0 && out_pos_ < out_.size()) {
    const ssize_t n = ::send(fd_, out_.data() + out_pos_, out_.size() - out_pos_, MSG_NOSIGNAL);
    if (n > 0) {
      out_pos_ += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    disconnect();
    return;
  }
  if (out_pos_ == out_.size()) {
    out_.clear();
    out_pos_ = 0;
  }
}

void SocketcandClient::handle(std::string_view inner) {
  if (!socketcand::split(inner, tokens_)) {
    ++stats_.protocol_errors;
    return;
  }
  const std::string_view cmd = tokens_[0];
  switch (phase_) {
    case Phase::kAwaitHi:
      if (cmd == "hi") {
        phase_ = Phase::kAwaitOpen;
        write_text("< open " + cfg_.channel + " >");
      } else {
        refuse(inner);
      }
      return;
    case Phase::kAwaitOpen:
      if (cmd == "ok") {
        phase_ = Phase::kAwaitRaw;
        write_text("< rawmode >");
      } else {
        refuse(inner);  // e.g. < error open: unknown channel ... >: retried later, the server may be reconfigured
      }
      return;
    case Phase::kAwaitRaw:
      if (cmd == "ok") {
        phase_ = Phase::kReady;
        ++stats_.connects;
        backoff_ns_ = std::chrono::nanoseconds(cfg_.reconnect_min).count();
        last_error_.clear();
        refused_ = false;
        if (cfg_.receive_own || cfg_.confirm_window > 0) {
          write_text("< vbus_echo on >");
          echo_asked_ = true;
          confirming_ = cfg_.confirm_window > 0;  // counted from the first frame; off again if the server refuses
        }
      } else {
        refuse(inner);
      }
      return;
    case Phase::kReady: {
      if (cmd == "frame" || cmd == "fdframe") {
        CanFrame f;
        if (!socketcand::parse_frame(tokens_, f).empty()) {
          ++stats_.protocol_errors;
          return;
        }
        if (confirming_) confirm(f);
        if (rx_.push(f)) {
          ++stats_.received;
        } else {
          ++stats_.rx_overruns;
        }
        return;
      }
      if (cmd == "error") {
        if (echo_asked_ && tokens_.count > 3 && tokens_[3] == "'vbus_echo'") {
          // A socketcand server without the virtual bus's extensions: no echoes, so no confirmation.
          echo_asked_ = false;
          confirming_ = false;
          in_flight_.clear();
        } else if (tokens_.count > 2 && tokens_[1] == "send" && inner.find("frame dropped") != std::string_view::npos) {
          dropped_by_bus();
        }
        return;
      }
      if (cmd == "ok" && echo_asked_) echo_asked_ = false;
      // Anything else is not ours to act on.
      return;
    }
    default:
      return;
  }
}

// An echo of the oldest frames in flight is ours: it and any older one still waiting (lost to a fault) are done.
// Only the first few are searched, so a frame from another node that happens to be equal is rarely taken for ours.
void SocketcandClient::confirm(CanFrame& f) {
  const std::size_t n = std::min<std::size_t>(in_flight_.size(), 16);
  for (std::size_t i = 0; i < n; ++i) {
    if (in_flight_.at(i) == f) {
      for (std::size_t k = 0; k <= i; ++k) in_flight_.erase(0);
      ++stats_.tx_confirmed;
      f.flags |= kFlagOwn;
      return;
    }
  }
}

// `< error send ID: ..., frame dropped >`: the oldest frame in flight with that identifier never reached the bus.
void SocketcandClient::dropped_by_bus() {
  ++stats_.tx_refused;
  if (!confirming_) return;
  std::string_view id = tokens_[2];
  if (!id.empty() && id.back() == ':') id.remove_suffix(1);
  CanFrame probe;
  if (!socketcand::parse_id(id, probe).empty()) return;
  for (std::size_t i = 0; i < in_flight_.size(); ++i) {
    if (in_flight_.at(i).id == probe.id && in_flight_.at(i).extended() == probe.extended()) {
      in_flight_.erase(i);
      return;
    }
  }
}

void SocketcandClient::expire_in_flight(std::int64_t now) {
  const std::int64_t limit = std::chrono::nanoseconds(cfg_.confirm_timeout).count();
  CanFrame f;
  while (!in_flight_.empty() && now - in_flight_.at(0).timestamp_ns > limit) in_flight_.pop(f);
}

std::size_t SocketcandClient::tx_room() const {
  if (phase_ != Phase::kReady) return 0;
  const std::size_t pending = out_.size() - out_pos_;
  // An fdsend element of 64 bytes is under 160 characters.
  std::size_t room = pending >= cfg_.tx_buffer_bytes ? 0 : (cfg_.tx_buffer_bytes - pending) / 160 + 1;
  if (confirming_) room = std::min(room, cfg_.confirm_window - in_flight_.size());
  return room;
}

void SocketcandClient::read_input() {
  char buf[16384];
  while (fd_ >= 0) {
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n > 0) {
      reader_.feed(buf, static_cast<std::size_t>(n));
      std::string_view inner;
      while (fd_ >= 0 && reader_.next(inner)) handle(inner);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    last_error_ = n == 0 ? "the server closed the connection" : std::string("recv: ") + std::strerror(errno);
    disconnect();  // orderly close (n == 0) or a reset: the server went away
    return;
  }
}

void SocketcandClient::service() {
  const std::int64_t now = mono_ns();
  if (phase_ == Phase::kIdle && now >= next_attempt_ns_) start_connect(now);
  if (phase_ == Phase::kConnecting) check_connect();
  if (phase_ >= Phase::kAwaitHi) {
    read_input();
    flush();
  }
  if (confirming_) expire_in_flight(now);
}

Status SocketcandClient::append(const CanFrame& frame) {
  if (!frame_problem(frame).empty() || frame.rtr()) return Status::kInvalid;
  if (phase_ != Phase::kReady) return Status::kNotConnected;
  if (out_.size() - out_pos_ > cfg_.tx_buffer_bytes) return Status::kWouldBlock;
  if (confirming_ && in_flight_.size() >= cfg_.confirm_window) return Status::kWouldBlock;
  socketcand::append_send(out_, frame);
  if (confirming_) {
    CanFrame f = frame;
    f.timestamp_ns = mono_ns();
    f.flags = static_cast<std::uint8_t>(f.flags & (kFlagExtended | kFlagFd | kFlagBrs));  // as the echo carries it
    in_flight_.push(f);
  }
  ++stats_.sent;
  return Status::kOk;
}

Status SocketcandClient::send(const CanFrame& frame) {
  if (!frame_problem(frame).empty() || frame.rtr()) return Status::kInvalid;
  service();
  const Status st = append(frame);
  if (st == Status::kOk) flush();
  return st;
}

std::size_t SocketcandClient::send_many(std::span<const CanFrame> frames) {
  service();
  std::size_t n = 0;
  while (n < frames.size() && append(frames[n]) == Status::kOk) ++n;
  if (n > 0) flush();
  return n;
}

std::size_t SocketcandClient::receive(std::span<CanFrame> out) {
  if (rx_.size() < out.size()) service();
  std::size_t n = 0;
  while (n < out.size() && rx_.pop(out[n])) ++n;
  return n;
}

void SocketcandClient::poll(std::chrono::nanoseconds timeout) {
  const std::int64_t deadline = mono_ns() + timeout.count();
  const Phase start_phase = phase_;
  for (;;) {
    service();
    if (!rx_.empty() || phase_ != start_phase) return;
    const std::int64_t now = mono_ns();
    if (now >= deadline) return;
    std::int64_t wait = deadline - now;
    if (fd_ < 0) {
      wait = std::min(wait, std::max<std::int64_t>(next_attempt_ns_ - now, 0));
      const timespec ts = to_timespec(wait);
      nanosleep(&ts, nullptr);
      continue;
    }
    pollfd p{fd_, static_cast<short>(POLLIN | (phase_ == Phase::kConnecting || out_pos_ < out_.size() ? POLLOUT : 0)),
             0};
    const timespec ts = to_timespec(wait);
    ppoll(&p, 1, &ts, nullptr);
  }
}

bool SocketcandClient::wait_ready(std::chrono::nanoseconds timeout) {
  const std::int64_t deadline = mono_ns() + timeout.count();
  refused_ = false;
  while (phase_ != Phase::kReady && !refused_) {
    const std::int64_t now = mono_ns();
    if (now >= deadline) break;
    poll(std::chrono::nanoseconds(deadline - now));
  }
  return phase_ == Phase::kReady;
}

}  // namespace hapticsim::transport
