// Tool-pose samples over a byte link: the QEMU image's stand-in for the encoders. On a real board the tool
// point and axis come from the encoders through the mechanism's kinematics; QEMU has no encoders, so the
// bench (which plays the mechanism and the hand) sends the pose on a second UART in the same packet framing
// as the CAN frames of UART0 (tools/hapticsim/vbus/UART_FRAMING.md), as a frame with a reserved id.
// The format is firmware/board/qemu-mps2-an386/SENSOR_LINK.md; firmware/tools/qemu_sensor_link.py is the bench
// side. O(1), no allocation.
#pragma once

#include <cstdint>

#include "app/contact_engine.hpp"
#include "protocol/transport.hpp"

namespace hapticsim::fw {

inline constexpr std::uint16_t kPoseSampleId = 0x7E0;  // bench -> board, 32-byte FD frame
inline constexpr std::uint16_t kPoseAckId = 0x7E1;     // board -> bench, 8-byte frame
inline constexpr std::uint8_t kPoseSampleLength = 32;

struct PoseSample {
  std::uint32_t seq = 0;
  ToolState tool{};
  std::uint8_t buttons = 0;
};

enum class PoseError : std::uint8_t { kOk, kNotAPose, kBadLength, kNonFinite, kBadAxis };

// Decodes and checks a sample: finite values, |axis| within [0.5, 2] (normalised here). Nothing is written to
// *out unless kOk.
PoseError decode_pose_sample(const protocol::Frame& f, PoseSample* out);
protocol::Frame encode_pose_sample(const PoseSample& s);
// The acknowledgement: the sequence number applied and the board tick it was applied at.
protocol::Frame encode_pose_ack(std::uint32_t seq, std::uint32_t tick);

}  // namespace hapticsim::fw
