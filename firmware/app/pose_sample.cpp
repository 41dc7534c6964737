#include "app/pose_sample.hpp"

#include <bit>
#include <cmath>

namespace hapticsim::fw {
namespace {

std::uint32_t get_u32(const protocol::Frame& f, std::size_t off) {
  return static_cast<std::uint32_t>(f.data[off]) | (static_cast<std::uint32_t>(f.data[off + 1]) << 8) |
         (static_cast<std::uint32_t>(f.data[off + 2]) << 16) | (static_cast<std::uint32_t>(f.data[off + 3]) << 24);
}

void put_u32(protocol::Frame& f, std::size_t off, std::uint32_t v) {
  for (std::size_t k = 0; k < 4; ++k) f.data[off + k] = static_cast<std::uint8_t>(v >> (8 * k));
}

float get_f32(const protocol::Frame& f, std::size_t off) { return std::bit_cast<float>(get_u32(f, off)); }

}  // namespace

PoseError decode_pose_sample(const protocol::Frame& f, PoseSample* out) {
  if (f.id != kPoseSampleId) return PoseError::kNotAPose;
  if (f.len != kPoseSampleLength) return PoseError::kBadLength;
  PoseSample s;
  s.seq = get_u32(f, 0);
  s.tool.point = {get_f32(f, 4), get_f32(f, 8), get_f32(f, 12)};
  s.tool.axis = {get_f32(f, 16), get_f32(f, 20), get_f32(f, 24)};
  s.buttons = f.data[28];
  const core::Vec3<float>& p = s.tool.point;
  const core::Vec3<float>& a = s.tool.axis;
  if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(a.x) && std::isfinite(a.y) &&
        std::isfinite(a.z))) {
    return PoseError::kNonFinite;
  }
  const float len = core::norm(a);
  if (!(len >= 0.5f && len <= 2.0f)) return PoseError::kBadAxis;
  s.tool.axis = a / len;
  *out = s;
  return PoseError::kOk;
}

protocol::Frame encode_pose_sample(const PoseSample& s) {
  protocol::Frame f{};
  f.id = kPoseSampleId;
  f.fd = true;
  f.len = kPoseSampleLength;
  put_u32(f, 0, s.seq);
  const float v[6] = {s.tool.point.x, s.tool.point.y, s.tool.point.z, s.tool.axis.x, s.tool.axis.y, s.tool.axis.z};
  for (std::size_t k = 0; k < 6; ++k) put_u32(f, 4 + 4 * k, std::bit_cast<std::uint32_t>(v[k]));
  f.data[28] = s.buttons;
  return f;
}

protocol::Frame encode_pose_ack(std::uint32_t seq, std::uint32_t tick) {
  protocol::Frame f{};
  f.id = kPoseAckId;
  f.fd = false;
  f.len = 8;
  put_u32(f, 0, seq);
  put_u32(f, 4, tick);
  return f;
}

}  // namespace hapticsim::fw
