// The native board: the firmware application of the boards (FirmwareApp, BusEndpoint, PatchContactEngine from
// firmware/app, unchanged) with host board support in place of the MCU's peripherals:
//   CAN controller  a transport::Transport (the socketcand client on the virtual bus; a loopback in tests)
//   tick timer      the caller's loop (TickScheduler): tick() once per due tick
//   encoders        the sensor link's pose samples (SENSOR_LINK.md), taken between ticks
//   motor drivers   StubActuator, which records the commanded force and duty
// The shape is the QEMU image's: bus frames and pose samples are served between ticks (the boards' main loop),
// the tick's frames go into a fixed ring that flush_bus() moves to the transport (the boards' Tx FIFO; a full
// ring drops whole frames and counts them in the endpoint's tx_dropped). Everything that calls into firmware/app
// runs inside a FirmwareRegion: no heap there. Memory: the patch buffers, the app and a ring of kTxSlots frames,
// all allocated once at construction. Single-threaded.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/bus_endpoint.hpp"
#include "app/firmware_app.hpp"
#include "app/patch_contact_engine.hpp"
#include "app/pose_sample.hpp"
#include "protocol/transport.hpp"
#include "transport/transport.hpp"

namespace hapticsim::board::native {

// The motor drivers' stand-in: what the output stage commanded, nothing else.
struct StubActuator {
  fw::Vec3f force{};          // last commanded force (N)
  fw::AxisDuty duty{};        // last per-axis duty in [-1, 1]
  float max_force_n = 0.0f;   // largest |force| commanded so far (N)
  std::uint64_t commands = 0; // ticks that commanded it
  std::uint64_t nonzero = 0;  // of those, with a non-zero force

  void command(const fw::TickOutput& o);
};

class NativeBoard {
 public:
  static constexpr std::size_t kTxSlots = 1024;

  NativeBoard(transport::Transport& bus, protocol::Profile profile);
  NativeBoard(const NativeBoard&) = delete;
  NativeBoard& operator=(const NativeBoard&) = delete;

  // Start-up: the safety layer's self test (failures are reported through `report`, may be null), then boot.
  // Returns the number of failed checks; a failure boots the app into its fault state.
  int boot(void (*report)(const char* name, bool ok));

  // Between ticks: every frame the transport holds goes to the bus endpoint (replies are queued).
  void serve_bus();
  // Between ticks: a frame from the sensor link. A valid pose sample becomes the tool state of the next tick
  // and is acknowledged after it; anything else is counted in pose_errors() and the previous pose is kept.
  void on_sensor_frame(const protocol::Frame& f);
  // One fast-loop tick on the current pose: app tick, actuator, the tick's bus output into the ring.
  void tick();
  // Moves queued frames to the transport. A frame the transport cannot take now (its buffer is full) stays
  // queued; one it refuses because the link is down is dropped and counted.
  void flush_bus();
  // The acknowledgement of the last pose sample, once a tick has run on it (at most one pending).
  bool take_pose_ack(protocol::Frame* out);

  const fw::FirmwareApp& app() const { return app_; }
  const fw::BusEndpoint& endpoint() const { return bus_; }
  const StubActuator& actuator() const { return actuator_; }
  std::uint32_t pose_samples() const { return pose_samples_; }
  std::uint32_t pose_errors() const { return pose_errors_; }
  std::size_t tx_queued() const { return tx_count_; }

 private:
  static void queue_frame(void* ctx, const protocol::Frame& f);

  transport::Transport& transport_;
  fw::PatchBuffers patches_{};
  fw::PatchContactEngine engine_;
  fw::FirmwareApp app_;
  fw::BusEndpoint bus_;
  StubActuator actuator_{};
  fw::ToolState tool_{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};  // no sample yet: the engine touches nothing
  std::uint32_t pose_seq_ = 0;
  bool pose_ack_due_ = false;
  bool pose_ack_ready_ = false;
  std::uint32_t pose_ack_seq_ = 0;
  std::uint32_t pose_ack_tick_ = 0;
  std::uint32_t pose_samples_ = 0;
  std::uint32_t pose_errors_ = 0;
  protocol::Frame tx_[kTxSlots]{};
  std::size_t tx_head_ = 0;
  std::size_t tx_count_ = 0;
};

// protocol::Frame <-> transport::CanFrame. FD frames go with BRS (as the boards' controllers send them). A
// received frame the protocol cannot carry (extended id, remote, longer than 64 bytes) gives false.
transport::CanFrame to_can_frame(const protocol::Frame& f);
bool from_can_frame(const transport::CanFrame& c, protocol::Frame* out);

}  // namespace hapticsim::board::native
