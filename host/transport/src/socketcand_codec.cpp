#include "transport/socketcand_codec.hpp"

#include <algorithm>

namespace hapticsim::transport::socketcand {
namespace {

constexpr char kHexDigits[] = "0123456789ABCDEF";

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void append_hex_byte(std::string& out, std::uint8_t b) {
  out.push_back(kHexDigits[b >> 4]);
  out.push_back(kHexDigits[b & 0xF]);
}

void append_id(std::string& out, const CanFrame& f) {
  const int digits = f.extended() ? 8 : 3;
  for (int i = digits - 1; i >= 0; --i) {
    out.push_back(kHexDigits[(f.id >> (4 * i)) & 0xFu]);
  }
}

void append_dec(std::string& out, std::uint64_t v, int min_digits) {
  char tmp[24];
  int n = 0;
  do {
    tmp[n++] = static_cast<char>('0' + static_cast<int>(v % 10));
    v /= 10;
  } while (v != 0);
  while (n < min_digits) tmp[n++] = '0';
  while (n > 0) out.push_back(tmp[--n]);
}

// Data given either as one contiguous hex token or as one token per byte (tokens first..count-1).
std::string_view parse_data(const Tokens& t, std::size_t first, CanFrame& f, std::size_t max_len) noexcept {
  std::size_t n = 0;
  for (std::size_t i = first; i < t.count; ++i) {
    const std::string_view s = t[i];
    // A token of one or two digits is one byte (python-can writes "a" for 0x0A); longer ones are contiguous hex.
    if (s.size() <= 2) {
      std::uint64_t v = 0;
      if (!parse_hex(s, v)) return "data byte is not hex";
      if (n >= max_len) return "too many data bytes";
      f.data[n++] = static_cast<std::uint8_t>(v);
      continue;
    }
    if (s.size() % 2 != 0) return "contiguous hex data has an odd number of digits";
    for (std::size_t k = 0; k < s.size(); k += 2) {
      const int hi = hex_value(s[k]);
      const int lo = hex_value(s[k + 1]);
      if (hi < 0 || lo < 0) return "data is not hex";
      if (n >= max_len) return "too many data bytes";
      f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    }
  }
  f.len = static_cast<std::uint8_t>(n);
  return {};
}

std::string_view parse_timestamp(std::string_view s, std::int64_t& ns) noexcept {
  const auto dot = s.find('.');
  if (dot == std::string_view::npos) return "timestamp must be SEC.USEC";
  std::uint64_t sec = 0;
  std::uint64_t usec = 0;
  const std::string_view frac = s.substr(dot + 1);
  if (!parse_dec(s.substr(0, dot), sec) || frac.empty() || frac.size() > 9 || !parse_dec(frac, usec)) {
    return "timestamp must be SEC.USEC in decimal";
  }
  // Scale the fraction to ns whatever its number of digits (socketcand writes 6).
  for (std::size_t i = frac.size(); i < 9; ++i) usec *= 10;
  ns = static_cast<std::int64_t>(sec * 1000000000ull + usec);
  return {};
}

}  // namespace

// ID token: 3 hex digits = standard, 8 = extended (the socketcand/python-can rule); other lengths are refused
// because the receiving side could not tell the frame format.
std::string_view parse_id(std::string_view s, CanFrame& f) noexcept {
  std::uint64_t v = 0;
  if (s.size() != 3 && s.size() != 8) return "identifier must have 3 (standard) or 8 (extended) hex digits";
  if (!parse_hex(s, v)) return "identifier is not hex";
  if (s.size() == 8) {
    if (v > kMaxExtendedId) return "extended identifier above 0x1FFFFFFF";
    f.flags |= kFlagExtended;
  } else if (v > kMaxStandardId) {
    return "standard identifier above 0x7FF";
  }
  f.id = static_cast<std::uint32_t>(v);
  return {};
}

void ElementReader::feed(const char* data, std::size_t n) {
  // Compact lazily: only when the consumed prefix dominates, so steady streaming does not memmove per element.
  if (pos_ > 0 && (pos_ >= buf_.size() || pos_ > 4096)) {
    buf_.erase(0, pos_);
    pos_ = 0;
  }
  buf_.append(data, n);
}

bool ElementReader::next(std::string_view& inner) {
  for (;;) {
    if (pos_ >= buf_.size()) return false;
    const std::size_t open = buf_.find('<', pos_);
    if (open == std::string::npos) {
      discarded_ += buf_.size() - pos_;
      pos_ = buf_.size();
      return false;
    }
    discarded_ += open - pos_;
    pos_ = open;
    const std::size_t close = buf_.find('>', open + 1);
    if (close == std::string::npos) {
      if (buf_.size() - open > max_element_) {
        discarded_ += buf_.size() - open;
        pos_ = buf_.size();
      }
      return false;
    }
    const std::size_t nested = buf_.find('<', open + 1);
    if (nested != std::string::npos && nested < close) {
      // An element that never closed before the next one started: drop the broken part.
      discarded_ += nested - open;
      pos_ = nested;
      continue;
    }
    std::size_t b = open + 1;
    std::size_t e = close;
    while (b < e && buf_[b] == ' ') ++b;
    while (e > b && buf_[e - 1] == ' ') --e;
    inner = std::string_view(buf_).substr(b, e - b);
    pos_ = close + 1;
    return true;
  }
}

bool split(std::string_view inner, Tokens& out) noexcept {
  out.count = 0;
  std::size_t i = 0;
  while (i < inner.size()) {
    while (i < inner.size() && inner[i] == ' ') ++i;
    if (i >= inner.size()) break;
    std::size_t j = i;
    while (j < inner.size() && inner[j] != ' ') ++j;
    if (out.count >= Tokens::kMaxTokens) return false;
    out.tok[out.count++] = inner.substr(i, j - i);
    i = j;
  }
  return true;
}

bool parse_hex(std::string_view s, std::uint64_t& value) noexcept {
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) s.remove_prefix(2);
  if (s.empty() || s.size() > 16) return false;
  std::uint64_t v = 0;
  for (const char c : s) {
    const int d = hex_value(c);
    if (d < 0) return false;
    v = (v << 4) | static_cast<std::uint64_t>(d);
  }
  value = v;
  return true;
}

bool parse_dec(std::string_view s, std::uint64_t& value) noexcept {
  if (s.empty() || s.size() > 19) return false;
  std::uint64_t v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  value = v;
  return true;
}

std::string_view parse_send(const Tokens& t, CanFrame& out) noexcept {
  out = CanFrame{};
  if (t[0] == "send") {
    if (t.count < 3) return "send needs ID DLC [bytes]";
    if (auto e = parse_id(t[1], out); !e.empty()) return e;
    std::uint64_t dlc = 0;
    if (!parse_hex(t[2], dlc) || dlc > kMaxClassicLen) return "send DLC must be hex 0..8";
    if (auto e = parse_data(t, 3, out, kMaxClassicLen); !e.empty()) return e;
    if (out.len != dlc) return "send DLC does not match the number of data bytes";
    return {};
  }
  if (t[0] == "fdsend") {
    if (t.count < 4) return "fdsend needs ID FLAGS LEN [data]";
    if (auto e = parse_id(t[1], out); !e.empty()) return e;
    std::uint64_t fl = 0;
    std::uint64_t len = 0;
    if (!parse_hex(t[2], fl) || fl > 3) return "fdsend FLAGS must be hex 0..3 (1 = BRS, 2 = ESI)";
    if (!parse_hex(t[3], len) || !is_valid_fd_length(len)) {
      return "fdsend LEN must be hex and one of 0..8,12,16,20,24,32,48,64";
    }
    out.flags |= kFlagFd;
    if ((fl & kWireBrs) != 0) out.flags |= kFlagBrs;
    if ((fl & kWireEsi) != 0) out.flags |= kFlagEsi;
    if (auto e = parse_data(t, 4, out, kMaxFdLen); !e.empty()) return e;
    if (out.len != len) return "fdsend LEN does not match the number of data bytes";
    return {};
  }
  return "not a send element";
}

std::string_view parse_frame(const Tokens& t, CanFrame& out) noexcept {
  out = CanFrame{};
  const bool fd = t[0] == "fdframe";
  if (!fd && t[0] != "frame") return "not a frame element";
  const std::size_t need = fd ? 4 : 3;
  if (t.count < need) return fd ? "fdframe needs ID SEC.USEC FLAGS [data]" : "frame needs ID SEC.USEC [data]";
  if (auto e = parse_id(t[1], out); !e.empty()) return e;
  if (auto e = parse_timestamp(t[2], out.timestamp_ns); !e.empty()) return e;
  if (fd) {
    std::uint64_t fl = 0;
    if (!parse_hex(t[3], fl) || fl > 3) return "fdframe FLAGS must be hex 0..3";
    out.flags |= kFlagFd;
    if ((fl & kWireBrs) != 0) out.flags |= kFlagBrs;
    if ((fl & kWireEsi) != 0) out.flags |= kFlagEsi;
  }
  if (auto e = parse_data(t, need, out, fd ? kMaxFdLen : kMaxClassicLen); !e.empty()) return e;
  if (fd && !is_valid_fd_length(out.len)) return "fdframe data length is not a valid FD length";
  return {};
}

void append_send(std::string& out, const CanFrame& f) {
  if (f.fd()) {
    out += "< fdsend ";
    append_id(out, f);
    out.push_back(' ');
    out.push_back(kHexDigits[(f.brs() ? kWireBrs : 0) | ((f.flags & kFlagEsi) != 0 ? kWireEsi : 0)]);
    out.push_back(' ');
    if (f.len >= 16) out.push_back(kHexDigits[f.len >> 4]);
    out.push_back(kHexDigits[f.len & 0xF]);
    out.push_back(' ');
    for (std::size_t i = 0; i < f.len; ++i) append_hex_byte(out, f.data[i]);
    out += " >";
    return;
  }
  out += "< send ";
  append_id(out, f);
  out.push_back(' ');
  out.push_back(kHexDigits[f.len & 0xF]);
  for (std::size_t i = 0; i < f.len; ++i) {
    out.push_back(' ');
    append_hex_byte(out, f.data[i]);
  }
  out += " >";
}

void append_frame(std::string& out, const CanFrame& f, std::int64_t timestamp_ns) {
  out += f.fd() ? "< fdframe " : "< frame ";
  append_id(out, f);
  out.push_back(' ');
  const std::uint64_t ts = timestamp_ns > 0 ? static_cast<std::uint64_t>(timestamp_ns) : 0u;
  append_dec(out, ts / 1000000000ull, 1);
  out.push_back('.');
  append_dec(out, (ts % 1000000000ull) / 1000ull, 6);
  out.push_back(' ');
  if (f.fd()) {
    out.push_back(kHexDigits[(f.brs() ? kWireBrs : 0) | ((f.flags & kFlagEsi) != 0 ? kWireEsi : 0)]);
    out.push_back(' ');
  }
  // Contiguous hex as python-can's parser wants; an empty payload leaves "  >" as socketcand itself writes.
  for (std::size_t i = 0; i < f.len; ++i) append_hex_byte(out, f.data[i]);
  out += " >";
}

}  // namespace hapticsim::transport::socketcand
