// libFuzzer target: arbitrary frame sequences into the reassembler and the decoders of both profiles.
//
// Input layout (everything is optional; a short input simply ends the sequence):
//   byte 0: bit 0 profile (0 FD, 1 classic)
//   then per frame: [selector][length][time step][data ...]
//     selector < 0xF0 picks a known message id (selector % count), else a raw 11-bit id from the next byte.
// Invariants checked (a violation traps, which libFuzzer reports as a crash):
//   - nothing reads or writes out of bounds (ASan), no undefined behaviour (UBSan);
//   - every completed payload that decodes re-encodes and reassembles to an identical message.
#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/reassembler.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

namespace {

using Rx = hp::Reassembler<2, hp::PatchDownload::kMaxSize>;

template <typename Msg>
void check_round_trip(const Msg& m, hp::Profile profile) {
  Rx rx(profile, 1000);
  std::uint8_t tid = 7;
  bool done = false;
  const hp::EncodeResult r = hp::send(m, profile, tid, [&](const hp::Frame& f) {
    const hp::FeedResult fr = rx.feed(f.id, f.bytes(), 0);
    if (fr.error != hp::Error::kOk) __builtin_trap();
    if (fr.complete) {
      Msg back{};
      if (hp::decode(fr.payload, back) != hp::Error::kOk) __builtin_trap();
      if (!(back == m)) __builtin_trap();
      done = true;
    }
  });
  // A decoded message is always encodable: saturation is impossible (values came from the wire).
  if (r.error != hp::Error::kOk || r.saturated || !done) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const hp::Profile profile = (data[0] & 1u) != 0 ? hp::Profile::kClassic : hp::Profile::kFd;
  static Rx rx_fd(hp::Profile::kFd, 5000);
  static Rx rx_classic(hp::Profile::kClassic, 5000);
  Rx& rx = profile == hp::Profile::kFd ? rx_fd : rx_classic;
  rx = Rx(profile, 5000);  // fresh state per input: reproducible crashes
  std::size_t pos = 1;
  std::uint64_t now = 0;
  while (pos + 3 <= size) {
    const std::uint8_t sel = data[pos++];
    std::uint16_t id = 0;
    if (sel < 0xF0) {
      id = hp::kMessageIds[sel % hp::kMessageIds.size()];
    } else {
      id = static_cast<std::uint16_t>(((sel & 0x07u) << 8) | data[pos++]);
    }
    if (pos + 2 > size) break;
    std::size_t len = data[pos++] % 65u;
    now += data[pos++] * 100u;
    if (len > size - pos) len = size - pos;
    const std::span<const std::uint8_t> frame(data + pos, len);
    pos += len;

    // The payload decoders alone, on raw bytes.
    (void)hp::decode_any(id, frame, [](const auto&) {});

    const hp::FeedResult r = rx.feed(id, frame, now);
    if (r.complete) {
      if (r.error != hp::Error::kOk || r.id != id) __builtin_trap();
      (void)hp::decode_any(r.id, r.payload, [profile](const auto& msg) { check_round_trip(msg, profile); });
    }
  }
  return 0;
}
