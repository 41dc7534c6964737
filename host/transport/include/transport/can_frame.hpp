// One CAN or CAN FD frame as every transport and the virtual bus see it.
//
// Fixed size (no heap), trivially copyable, so queues of frames are flat arrays.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace hapticsim::transport {

// Frame flags. The values are the project's own; SocketCAN's CANFD_BRS/CANFD_ESI are mapped where needed.
inline constexpr std::uint8_t kFlagExtended = 0x01;  // 29-bit identifier
inline constexpr std::uint8_t kFlagFd = 0x02;        // CAN FD frame format (FDF)
inline constexpr std::uint8_t kFlagBrs = 0x04;       // FD bit rate switch: data phase at the data bitrate
inline constexpr std::uint8_t kFlagEsi = 0x08;       // FD error state indicator (transmitter error passive)
inline constexpr std::uint8_t kFlagRtr = 0x10;       // classic remote frame
// Received only: this transport's own frame, echoed back when its transmission ended on the bus (its timestamp is
// that end), so the sender knows it left the transmit queue. Like SocketCAN's MSG_CONFIRM.
inline constexpr std::uint8_t kFlagOwn = 0x20;

inline constexpr std::uint32_t kMaxStandardId = 0x7FFu;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFu;
inline constexpr std::size_t kMaxClassicLen = 8;
inline constexpr std::size_t kMaxFdLen = 64;

struct CanFrame {
  std::uint32_t id = 0;     // identifier without any flag bits
  std::uint8_t len = 0;     // payload length in bytes (classic 0..8, FD one of the DLC lengths up to 64)
  std::uint8_t flags = 0;   // kFlag* bits
  std::array<std::uint8_t, kMaxFdLen> data{};
  // Bus time of the frame in ns since the Unix epoch: for received frames the end of the frame on the bus as the
  // bus reports it (socketcand `sec.usec`), 0 when unknown. Ignored on send.
  std::int64_t timestamp_ns = 0;

  [[nodiscard]] constexpr bool extended() const noexcept { return (flags & kFlagExtended) != 0; }
  [[nodiscard]] constexpr bool fd() const noexcept { return (flags & kFlagFd) != 0; }
  [[nodiscard]] constexpr bool brs() const noexcept { return (flags & kFlagBrs) != 0; }
  [[nodiscard]] constexpr bool rtr() const noexcept { return (flags & kFlagRtr) != 0; }
};

// Payload lengths an FD data length code can express (ISO 11898-1: DLC 9..15 -> 12, 16, 20, 24, 32, 48, 64).
[[nodiscard]] constexpr bool is_valid_fd_length(std::size_t len) noexcept {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

// The data length code of a payload length (the smallest DLC holding it for FD).
[[nodiscard]] constexpr std::uint8_t length_to_dlc(std::size_t len) noexcept {
  if (len <= 8) return static_cast<std::uint8_t>(len);
  if (len <= 12) return 9;
  if (len <= 16) return 10;
  if (len <= 20) return 11;
  if (len <= 24) return 12;
  if (len <= 32) return 13;
  if (len <= 48) return 14;
  return 15;
}

// Why a frame cannot go on a bus, or an empty view when it can.
[[nodiscard]] constexpr std::string_view frame_problem(const CanFrame& f) noexcept {
  if (f.extended() ? f.id > kMaxExtendedId : f.id > kMaxStandardId) {
    return f.extended() ? "identifier above 0x1FFFFFFF" : "standard identifier above 0x7FF";
  }
  if (f.fd()) {
    if (!is_valid_fd_length(f.len)) return "FD length is not one of 0..8,12,16,20,24,32,48,64";
    if (f.rtr()) return "FD frames have no remote form";
  } else {
    if (f.len > kMaxClassicLen) return "classic length above 8";
    if ((f.flags & (kFlagBrs | kFlagEsi)) != 0) return "BRS/ESI flags need an FD frame";
  }
  return {};
}

[[nodiscard]] inline bool operator==(const CanFrame& a, const CanFrame& b) noexcept {
  if (a.id != b.id || a.len != b.len || a.flags != b.flags) return false;
  for (std::size_t i = 0; i < a.len; ++i) {
    if (a.data[i] != b.data[i]) return false;
  }
  return true;  // the timestamp is not part of a frame's identity
}

}  // namespace hapticsim::transport
