#include "app/uart_frame_link.hpp"

#include <span>

#include "protocol/crc16.hpp"

namespace hapticsim::fw {
namespace {

constexpr std::uint8_t kFlagExtended = 0x1, kFlagFd = 0x2, kFlagBrs = 0x4;

bool valid_length(std::size_t len, bool fd) {
  if (len <= 8) return true;
  if (!fd) return false;
  return len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

}  // namespace

std::size_t uart_encode_frame(const protocol::Frame& f, std::uint8_t* out) {
  if (!valid_length(f.len, f.fd) || f.id > 0x7FFu) return 0;
  std::uint8_t pkt[kUartMaxPacket];
  std::size_t n = 0;
  pkt[n++] = static_cast<std::uint8_t>(f.fd ? (kFlagFd | kFlagBrs) : 0u);
  pkt[n++] = static_cast<std::uint8_t>(f.id & 0xFFu);
  pkt[n++] = static_cast<std::uint8_t>(f.id >> 8);
  pkt[n++] = 0;
  pkt[n++] = 0;
  pkt[n++] = f.len;
  for (std::size_t i = 0; i < f.len; ++i) pkt[n++] = f.data[i];
  const std::uint16_t crc = protocol::crc16(std::span<const std::uint8_t>(pkt, n));
  pkt[n++] = static_cast<std::uint8_t>(crc >> 8);
  pkt[n++] = static_cast<std::uint8_t>(crc & 0xFFu);

  // COBS: each block starts with the distance to the next zero (or to the end / 254 bytes).
  std::size_t w = 1, code_at = 0;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (pkt[i] == 0) {
      out[code_at] = code;
      code_at = w++;
      code = 1;
      continue;
    }
    out[w++] = pkt[i];
    if (++code == 0xFF) {
      out[code_at] = code;
      code_at = w++;
      code = 1;
    }
  }
  out[code_at] = code;
  out[w++] = 0x00;
  return w;
}

bool UartFrameDecoder::push(std::uint8_t byte, protocol::Frame* out) {
  if (byte != 0x00) {
    if (n_ < sizeof(buf_)) {
      buf_[n_++] = byte;
    } else {
      overflow_ = true;  // keep swallowing until the delimiter, then drop the whole packet
    }
    return false;
  }
  const bool ok = finish(out);
  n_ = 0;
  overflow_ = false;
  return ok;
}

bool UartFrameDecoder::finish(protocol::Frame* out) {
  if (n_ == 0 && !overflow_) return false;  // empty packet: resynchronisation, not an error
  if (overflow_) {
    ++counters_.dropped;
    return false;
  }
  std::uint8_t pkt[kUartMaxEncoded];
  std::size_t m = 0;
  std::size_t i = 0;
  while (i < n_) {
    const std::uint8_t code = buf_[i++];
    if (code == 0 || i + code - 1 > n_) {
      ++counters_.dropped;
      return false;
    }
    for (std::uint8_t k = 1; k < code; ++k) pkt[m++] = buf_[i++];
    if (code != 0xFF && i < n_) pkt[m++] = 0;
  }
  if (m < 8) {
    ++counters_.dropped;
    return false;
  }
  const std::uint16_t crc = protocol::crc16(std::span<const std::uint8_t>(pkt, m - 2));
  if (pkt[m - 2] != (crc >> 8) || pkt[m - 1] != (crc & 0xFFu)) {
    ++counters_.dropped;
    return false;
  }
  const std::uint8_t type_flags = pkt[0];
  const std::uint32_t id = static_cast<std::uint32_t>(pkt[1]) | (static_cast<std::uint32_t>(pkt[2]) << 8) |
                           (static_cast<std::uint32_t>(pkt[3]) << 16) | (static_cast<std::uint32_t>(pkt[4]) << 24);
  const std::size_t len = pkt[5];
  const bool fd = (type_flags & kFlagFd) != 0;
  const bool ext = (type_flags & kFlagExtended) != 0;
  if (len + 8 != m || !valid_length(len, fd) || id > (ext ? 0x1FFFFFFFu : 0x7FFu)) {
    ++counters_.dropped;
    return false;
  }
  if ((type_flags >> 4) != 0 || ext) {
    ++counters_.ignored;
    return false;
  }
  out->id = static_cast<std::uint16_t>(id);
  out->fd = fd;
  out->len = static_cast<std::uint8_t>(len);
  out->data = {};
  for (std::size_t k = 0; k < len; ++k) out->data[k] = pkt[6 + k];
  ++counters_.frames;
  return true;
}

}  // namespace hapticsim::fw
