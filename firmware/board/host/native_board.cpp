#include "host/native_board.hpp"

#include <cmath>
#include <span>

#include "app/build_info.hpp"
#include "app/self_test.hpp"
#include "host/heap_guard.hpp"

namespace hapticsim::board::native {

void StubActuator::command(const fw::TickOutput& o) {
  force = o.force;
  duty = o.duty;
  ++commands;
  const float n = std::sqrt(o.force.x * o.force.x + o.force.y * o.force.y + o.force.z * o.force.z);
  if (n > 0.0f) ++nonzero;
  if (n > max_force_n) max_force_n = n;
}

transport::CanFrame to_can_frame(const protocol::Frame& f) {
  transport::CanFrame c;
  c.id = f.id;
  c.len = f.len;
  c.flags = f.fd ? static_cast<std::uint8_t>(transport::kFlagFd | transport::kFlagBrs) : std::uint8_t{0};
  for (std::size_t i = 0; i < f.len && i < c.data.size(); ++i) c.data[i] = f.data[i];
  return c;
}

bool from_can_frame(const transport::CanFrame& c, protocol::Frame* out) {
  if (c.extended() || c.rtr() || c.id > transport::kMaxStandardId || c.len > out->data.size()) return false;
  out->id = static_cast<std::uint16_t>(c.id);
  out->len = c.len;
  out->fd = c.fd();
  for (std::size_t i = 0; i < c.len; ++i) out->data[i] = c.data[i];
  return true;
}

NativeBoard::NativeBoard(transport::Transport& bus, protocol::Profile profile)
    : transport_(bus),
      engine_(patches_),
      app_(engine_, fw::firmware_build_info()),
      bus_(app_, fw::firmware_build_info(), profile, &engine_) {}

int NativeBoard::boot(void (*report)(const char* name, bool ok)) {
  static void (*sink)(const char*, bool) = nullptr;
  sink = report;
  FirmwareRegion region;
  const int failures = fw::run_self_test([](const char* name, bool ok) {
    if (sink != nullptr) sink(name, ok);
  });
  app_.boot(failures == 0);
  return failures;
}

void NativeBoard::queue_frame(void* ctx, const protocol::Frame& f) {
  auto* self = static_cast<NativeBoard*>(ctx);
  if (self->tx_count_ == kTxSlots) {
    self->bus_.note_tx_dropped();
    return;
  }
  self->tx_[(self->tx_head_ + self->tx_count_) % kTxSlots] = f;
  ++self->tx_count_;
}

void NativeBoard::serve_bus() {
  transport::CanFrame in[64];
  for (;;) {
    const std::size_t n = transport_.receive(std::span<transport::CanFrame>(in));
    for (std::size_t i = 0; i < n; ++i) {
      protocol::Frame f{};
      if (!from_can_frame(in[i], &f)) continue;  // not a protocol frame: a CAN controller's filter drops it
      FirmwareRegion region;
      bus_.on_frame(f, &NativeBoard::queue_frame, this);
    }
    if (n < std::size(in)) return;
  }
}

void NativeBoard::on_sensor_frame(const protocol::Frame& f) {
  fw::PoseSample s;
  FirmwareRegion region;
  if (fw::decode_pose_sample(f, &s) != fw::PoseError::kOk) {
    ++pose_errors_;
    return;
  }
  tool_ = s.tool;
  pose_seq_ = s.seq;
  pose_ack_due_ = true;
  ++pose_samples_;
}

void NativeBoard::tick() {
  FirmwareRegion region;
  const fw::ToolState tool = tool_;  // the one this tick runs on, streamed with its output
  const fw::TickOutput o = app_.tick(tool);
  actuator_.command(o);
  bus_.on_tick(o, tool, &NativeBoard::queue_frame, this);
  if (pose_ack_due_) {
    // Acknowledged after the first tick that ran on the sample (SENSOR_LINK.md): a bench times motion by it.
    pose_ack_due_ = false;
    pose_ack_ready_ = true;
    pose_ack_seq_ = pose_seq_;
    pose_ack_tick_ = app_.uptime_ticks();
  }
}

bool NativeBoard::take_pose_ack(protocol::Frame* out) {
  if (!pose_ack_ready_) return false;
  pose_ack_ready_ = false;
  FirmwareRegion region;
  *out = fw::encode_pose_ack(pose_ack_seq_, pose_ack_tick_);
  return true;
}

void NativeBoard::flush_bus() {
  while (tx_count_ > 0) {
    const transport::Status s = transport_.send(to_can_frame(tx_[tx_head_]));
    if (s == transport::Status::kWouldBlock) return;
    if (s != transport::Status::kOk) {
      FirmwareRegion region;
      bus_.note_tx_dropped();
    }
    tx_head_ = (tx_head_ + 1) % kTxSlots;
    --tx_count_;
  }
}

}  // namespace hapticsim::board::native
