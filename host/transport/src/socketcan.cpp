#include "transport/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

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

}  // namespace

bool SocketCan::available(std::string& reason) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    reason = std::string("socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: ") + std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

SocketCan::SocketCan(SocketCanConfig config) : cfg_(std::move(config)), rx_(cfg_.rx_capacity) { try_open(); }
SocketCan::~SocketCan() { close_socket(); }

void SocketCan::close_socket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void SocketCan::try_open() {
  next_attempt_ns_ = mono_ns() + std::chrono::nanoseconds(cfg_.reconnect_interval).count();
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    last_error_ = std::string("socket(PF_CAN): ") + std::strerror(errno);
    return;
  }
  const int on = 1;
  if (cfg_.fd_frames && setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
    last_error_ = std::string("CAN_RAW_FD_FRAMES: ") + std::strerror(errno);
    ::close(fd);
    return;
  }
  if (cfg_.receive_own) setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, cfg_.interface.c_str(), IFNAMSIZ - 1);
  if (ioctl(fd, SIOCGIFINDEX, &ifr) != 0) {
    last_error_ = "interface " + cfg_.interface + ": " + std::strerror(errno);
    ::close(fd);
    return;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    last_error_ = "bind " + cfg_.interface + ": " + std::strerror(errno);
    ::close(fd);
    return;
  }
  fd_ = fd;
  last_error_.clear();
  ++stats_.connects;
}

Status SocketCan::send(const CanFrame& frame) {
  if (!frame_problem(frame).empty()) return Status::kInvalid;
  if (fd_ < 0 && mono_ns() >= next_attempt_ns_) try_open();
  if (fd_ < 0) return Status::kNotConnected;
  if (frame.fd() && !cfg_.fd_frames) return Status::kInvalid;
  canfd_frame k{};
  k.can_id = frame.id | (frame.extended() ? CAN_EFF_FLAG : 0u) | (frame.rtr() ? CAN_RTR_FLAG : 0u);
  k.len = frame.len;
  if (frame.brs()) k.flags |= CANFD_BRS;
  if ((frame.flags & kFlagEsi) != 0) k.flags |= CANFD_ESI;
  std::memcpy(k.data, frame.data.data(), frame.len);
  const std::size_t size = frame.fd() ? CANFD_MTU : CAN_MTU;
  const ssize_t n = ::write(fd_, &k, size);
  if (n == static_cast<ssize_t>(size)) {
    ++stats_.sent;
    return Status::kOk;
  }
  if (n < 0 && (errno == EAGAIN || errno == ENOBUFS)) return Status::kWouldBlock;
  last_error_ = std::string("write: ") + std::strerror(errno);
  close_socket();  // ENETDOWN and friends: reopen after the interval
  return Status::kNotConnected;
}

void SocketCan::read_input() {
  while (fd_ >= 0) {
    canfd_frame k{};
    const ssize_t n = ::read(fd_, &k, sizeof k);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return;
      if (errno == EINTR) continue;
      last_error_ = std::string("read: ") + std::strerror(errno);
      close_socket();
      return;
    }
    if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
      ++stats_.protocol_errors;
      continue;
    }
    if ((k.can_id & CAN_ERR_FLAG) != 0) continue;  // error frames are not data
    CanFrame f;
    f.flags = static_cast<std::uint8_t>(((k.can_id & CAN_EFF_FLAG) != 0 ? kFlagExtended : 0) |
                                        ((k.can_id & CAN_RTR_FLAG) != 0 ? kFlagRtr : 0));
    f.id = k.can_id & ((k.can_id & CAN_EFF_FLAG) != 0 ? CAN_EFF_MASK : CAN_SFF_MASK);
    if (n == static_cast<ssize_t>(CANFD_MTU)) {
      f.flags = static_cast<std::uint8_t>(f.flags | kFlagFd | ((k.flags & CANFD_BRS) != 0 ? kFlagBrs : 0) |
                                          ((k.flags & CANFD_ESI) != 0 ? kFlagEsi : 0));
    }
    f.len = k.len > kMaxFdLen ? static_cast<std::uint8_t>(kMaxFdLen) : k.len;
    std::memcpy(f.data.data(), k.data, f.len);
    f.timestamp_ns = wall_clock_ns();
    if (rx_.push(f)) {
      ++stats_.received;
    } else {
      ++stats_.rx_overruns;
    }
  }
}

std::size_t SocketCan::receive(std::span<CanFrame> out) {
  if (fd_ < 0 && mono_ns() >= next_attempt_ns_) try_open();
  read_input();
  std::size_t n = 0;
  while (n < out.size() && rx_.pop(out[n])) ++n;
  return n;
}

void SocketCan::poll(std::chrono::nanoseconds timeout) {
  if (fd_ < 0) {
    if (mono_ns() >= next_attempt_ns_) try_open();
    if (fd_ < 0) {
      const std::int64_t ns = std::min<std::int64_t>(timeout.count(), next_attempt_ns_ - mono_ns());
      if (ns > 0) {
        const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
        nanosleep(&ts, nullptr);
      }
      return;
    }
  }
  if (!rx_.empty()) return;
  pollfd p{fd_, POLLIN, 0};
  const std::int64_t ns = timeout.count() < 0 ? 0 : timeout.count();
  const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
  ppoll(&p, 1, &ts, nullptr);
  read_input();
}

}  // namespace hapticsim::transport
