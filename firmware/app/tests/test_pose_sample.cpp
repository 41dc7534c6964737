// The QEMU sensor link's pose samples (firmware/board/qemu-mps2-an386/SENSOR_LINK.md).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "app/pose_sample.hpp"
#include "app/uart_frame_link.hpp"

namespace fw = hapticsim::fw;

TEST(PoseSample, RoundTripsThroughTheUartFraming) {
  fw::PoseSample s;
  s.seq = 0xA1B2C3D4u;
  s.tool.point = {0.01f, -0.02f, 0.0305f};
  s.tool.axis = {0.0f, 0.6f, 0.8f};
  s.buttons = 5;
  std::uint8_t wire[fw::kUartMaxWire];
  const std::size_t n = fw::uart_encode_frame(fw::encode_pose_sample(s), wire);
  ASSERT_GT(n, 0u);
  fw::UartFrameDecoder dec;
  hapticsim::protocol::Frame f{};
  bool got = false;
  for (std::size_t i = 0; i < n; ++i) got = dec.push(wire[i], &f) || got;
  ASSERT_TRUE(got);
  fw::PoseSample back;
  ASSERT_EQ(fw::decode_pose_sample(f, &back), fw::PoseError::kOk);
  EXPECT_EQ(back.seq, s.seq);
  EXPECT_EQ(back.tool.point, s.tool.point);
  EXPECT_NEAR(back.tool.axis.y, 0.6f, 1e-6f);
  EXPECT_NEAR(back.tool.axis.z, 0.8f, 1e-6f);
  EXPECT_EQ(back.buttons, 5u);
}

TEST(PoseSample, PinsTheByteLayout) {
  fw::PoseSample s;
  s.seq = 1;
  s.tool.point = {1.0f, 0.0f, 0.0f};
  s.tool.axis = {0.0f, 0.0f, 1.0f};
  const hapticsim::protocol::Frame f = fw::encode_pose_sample(s);
  EXPECT_EQ(f.id, 0x7E0u);
  EXPECT_EQ(f.len, 32u);
  EXPECT_EQ(f.data[0], 1u);
  // 1.0f little-endian at offset 4, 1.0f at offset 24 (axis z).
  EXPECT_EQ(f.data[4], 0x00u);
  EXPECT_EQ(f.data[7], 0x3Fu);
  EXPECT_EQ(f.data[6], 0x80u);
  EXPECT_EQ(f.data[27], 0x3Fu);
}

TEST(PoseSample, RefusesWhatTheEngineCannotUse) {
  fw::PoseSample s;
  s.tool.axis = {0.0f, 0.0f, 1.0f};
  fw::PoseSample out;
  out.seq = 99;
  s.tool.point.x = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(fw::decode_pose_sample(fw::encode_pose_sample(s), &out), fw::PoseError::kNonFinite);
  s.tool.point.x = 0.0f;
  s.tool.axis = {0.0f, 0.0f, 0.0f};
  EXPECT_EQ(fw::decode_pose_sample(fw::encode_pose_sample(s), &out), fw::PoseError::kBadAxis);
  s.tool.axis = {0.0f, 0.0f, std::numeric_limits<float>::infinity()};
  EXPECT_EQ(fw::decode_pose_sample(fw::encode_pose_sample(s), &out), fw::PoseError::kNonFinite);
  hapticsim::protocol::Frame f = fw::encode_pose_sample(s);
  f.len = 24;
  EXPECT_EQ(fw::decode_pose_sample(f, &out), fw::PoseError::kBadLength);
  f.id = 0x123;
  EXPECT_EQ(fw::decode_pose_sample(f, &out), fw::PoseError::kNotAPose);
  EXPECT_EQ(out.seq, 99u);  // untouched
}

TEST(PoseSample, AckCarriesSequenceAndTick) {
  const hapticsim::protocol::Frame f = fw::encode_pose_ack(0x01020304u, 0x0A0B0C0Du);
  EXPECT_EQ(f.id, 0x7E1u);
  EXPECT_EQ(f.len, 8u);
  EXPECT_EQ(f.data[0], 0x04u);
  EXPECT_EQ(f.data[7], 0x0Au);
}
