// Compiled by the protocol_cortex_m4_compile test with arm-none-eabi-g++ and the firmware flags: proves the codec
// builds for the board without exceptions, RTTI or heap. Instantiates the templates the firmware uses.
#include "protocol/crc16.hpp"
#include "protocol/error.hpp"
#include "protocol/frame_timing.hpp"
#include "protocol/node_stream.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/spec_board.hpp"
#include "protocol/spec_enums.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/spec_registers.hpp"
#include "protocol/transport.hpp"
#include "protocol/wire.hpp"

namespace hp = hapticsim::protocol;

// The board's receiver: patch downloads plus the classic-profile multi-frame host messages.
hp::Reassembler<3, hp::PatchDownload::kMaxSize> g_rx(hp::Profile::kFd, 50000);

extern "C" unsigned protocol_check(const unsigned char* data, unsigned len, unsigned id, unsigned long long now) {
  unsigned seen = 0;
  const hp::FeedResult r = g_rx.feed(static_cast<std::uint16_t>(id), std::span<const std::uint8_t>(data, len), now);
  if (r.complete) {
    const hp::Error e = hp::decode_any(r.id, r.payload, [&seen](const auto& msg) { seen += static_cast<unsigned>(sizeof(msg)); });
    seen += static_cast<unsigned>(e);
  }
  hp::ToolState ts{};
  ts.point = {0.01f, 0.02f, 0.03f};
  std::uint8_t tid = 0;
  (void)hp::send(ts, hp::Profile::kFd, tid, [&seen](const hp::Frame& f) { seen += f.len; });
  constexpr std::array<std::uint8_t, 9> kCheck{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  static_assert(hp::crc16(kCheck) == 0x29B1, "CRC-16/CCITT-FALSE check value");
  static_assert(hp::worst_case_frame_bits(64, true, true).total() == 33 + 679, "FD frame bits");
  static_assert(hp::next_state(hp::BoardState::kIdle, hp::BoardEvent::kArm) == hp::BoardState::kReady, "board table");
  static_assert(hp::register_index(hp::Register::kForceLimit) < hp::kRegisters.size(), "register index");
  seen += hp::drives_outputs(static_cast<hp::BoardState>(len % 6u)) ? 1u : 0u;
  return seen;
}
