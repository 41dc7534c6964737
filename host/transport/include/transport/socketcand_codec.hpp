// The socketcand text protocol, as far as the project uses it (raw mode plus the CAN FD extension).
//
// Elements are ASCII text between '<' and '>' separated by single spaces:
//   server -> client   < hi >   < ok >   < error TEXT >
//                      < frame ID SEC.USEC HEXDATA >            classic frame, data as contiguous hex
//                      < fdframe ID SEC.USEC FLAGS HEXDATA >    CAN FD frame (project extension)
//   client -> server   < open CHANNEL >   < rawmode >
//                      < send ID DLC B0 B1 ... >                classic frame, bytes as separate hex tokens
//                      < fdsend ID FLAGS LEN DATA >             CAN FD frame (project extension)
// ID is hex; exactly 3 digits means an 11-bit identifier, 8 digits a 29-bit one (socketcand and python-can agree on
// this rule). FLAGS is hex with SocketCAN's meaning: 0x1 = BRS, 0x2 = ESI. DATA of fdsend may be contiguous hex
// or bytes as separate tokens, and must hold exactly LEN bytes. Nothing here allocates once the buffers have grown.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "transport/can_frame.hpp"

namespace hapticsim::transport::socketcand {

inline constexpr std::uint8_t kWireBrs = 0x1;
inline constexpr std::uint8_t kWireEsi = 0x2;

// Splits a received byte stream into elements. Text outside '<' '>' is discarded and counted, as is an element
// longer than max_element (a peer that never closes one cannot make the buffer grow without bound).
class ElementReader {
 public:
  explicit ElementReader(std::size_t max_element = 1024) : max_element_(max_element) {}
  void feed(const char* data, std::size_t n);
  // The next complete element's inner text without the brackets and outer spaces. The view stays valid until the
  // next call of feed() or next(). Returns false when no complete element is buffered.
  bool next(std::string_view& inner);
  [[nodiscard]] std::size_t discarded_bytes() const noexcept { return discarded_; }
  void clear() noexcept {
    buf_.clear();
    pos_ = 0;
  }

 private:
  std::string buf_;
  std::size_t pos_ = 0;
  std::size_t max_element_;
  std::size_t discarded_ = 0;
};

// Space-separated tokens of one element (at most kMaxTokens; further ones make the split fail).
struct Tokens {
  static constexpr std::size_t kMaxTokens = 72;  // "fdsend ID FLAGS LEN" + 64 byte tokens + slack
  std::array<std::string_view, kMaxTokens> tok{};
  std::size_t count = 0;
  [[nodiscard]] std::string_view operator[](std::size_t i) const noexcept { return i < count ? tok[i] : std::string_view{}; }
};
// Returns false if the element has more than kMaxTokens tokens.
bool split(std::string_view inner, Tokens& out) noexcept;

// Parse "send ..." or "fdsend ..." tokens into a frame. Returns an empty view on success, else what was wrong.
std::string_view parse_send(const Tokens& t, CanFrame& out) noexcept;
// Parse an ID token (3 hex digits standard, 8 extended) into f.id and its extended flag.
std::string_view parse_id(std::string_view s, CanFrame& f) noexcept;
// Parse "frame ..." or "fdframe ..." tokens into a frame (timestamp_ns from SEC.USEC).
std::string_view parse_frame(const Tokens& t, CanFrame& out) noexcept;

// Append one element. FD frames use the fd variants; classic ones the standard socketcand forms.
void append_send(std::string& out, const CanFrame& f);
void append_frame(std::string& out, const CanFrame& f, std::int64_t timestamp_ns);

// Hex helpers shared with the server's command parser. parse_hex accepts an optional 0x prefix.
bool parse_hex(std::string_view s, std::uint64_t& value) noexcept;
bool parse_dec(std::string_view s, std::uint64_t& value) noexcept;

}  // namespace hapticsim::transport::socketcand
