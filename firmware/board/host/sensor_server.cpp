#include "host/sensor_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hapticsim::board::native {

SensorServer::~SensorServer() {
  close_client();
  if (listen_ >= 0) ::close(listen_);
}

bool SensorServer::open(const std::string& host, std::uint16_t port, std::string* error) {
  sockaddr_storage addr{};
  socklen_t len = 0;
  int family = AF_INET;
  auto* a4 = reinterpret_cast<sockaddr_in*>(&addr);
  auto* a6 = reinterpret_cast<sockaddr_in6*>(&addr);
  if (inet_pton(AF_INET, host.c_str(), &a4->sin_addr) == 1) {
    a4->sin_family = AF_INET;
    a4->sin_port = htons(port);
    len = sizeof(sockaddr_in);
  } else if (inet_pton(AF_INET6, host.c_str(), &a6->sin6_addr) == 1) {
    family = AF_INET6;
    a6->sin6_family = AF_INET6;
    a6->sin6_port = htons(port);
    len = sizeof(sockaddr_in6);
  } else {
    *error = "sensor link address '" + host + "': expected a numeric loopback address";
    return false;
  }
  listen_ = ::socket(family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const int one = 1;
  if (listen_ < 0 || setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
      ::bind(listen_, reinterpret_cast<sockaddr*>(&addr), len) != 0 || ::listen(listen_, 2) != 0) {
    *error = "sensor link " + host + ":" + std::to_string(port) + ": " + std::strerror(errno);
    return false;
  }
  sockaddr_storage bound{};
  socklen_t blen = sizeof bound;
  if (getsockname(listen_, reinterpret_cast<sockaddr*>(&bound), &blen) != 0) {
    *error = std::string("sensor link: getsockname: ") + std::strerror(errno);
    return false;
  }
  port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&bound)->sin_port
                                  : reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  return true;
}

void SensorServer::close_client() {
  if (client_ >= 0) ::close(client_);
  client_ = -1;
  out_len_ = 0;
  rx_ = fw::UartFrameDecoder{};
}

void SensorServer::poll(void (*on_frame)(void* ctx, const protocol::Frame& f), void* ctx) {
  if (listen_ >= 0) {
    const int c = ::accept4(listen_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c >= 0) {
      close_client();
      client_ = c;
      ++clients_;
      const int one = 1;
      setsockopt(client_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      // A lone delimiter resynchronises the client's decoder, as the QEMU image does after reset.
      out_[out_len_++] = 0x00;
    }
  }
  if (client_ < 0) return;
  std::uint8_t buf[1024];
  for (;;) {
    const ssize_t n = ::recv(client_, buf, sizeof buf, 0);
    if (n > 0) {
      for (ssize_t i = 0; i < n; ++i) {
        protocol::Frame f{};
        if (rx_.push(buf[i], &f)) on_frame(ctx, f);
      }
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    close_client();  // closed by the bench, or a socket error
    return;
  }
  flush();
}

void SensorServer::send(const protocol::Frame& f) {
  if (client_ < 0) return;
  std::uint8_t wire[fw::kUartMaxWire];
  const std::size_t n = fw::uart_encode_frame(f, wire);
  if (n == 0 || sizeof out_ - out_len_ < n) return;
  std::memcpy(out_ + out_len_, wire, n);
  out_len_ += n;
  flush();
}

void SensorServer::flush() {
  std::size_t sent = 0;
  while (client_ >= 0 && sent < out_len_) {
    const ssize_t n = ::send(client_, out_ + sent, out_len_ - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    close_client();
    return;
  }
  if (sent > 0 && sent < out_len_) std::memmove(out_, out_ + sent, out_len_ - sent);
  out_len_ -= sent;
}

}  // namespace hapticsim::board::native
