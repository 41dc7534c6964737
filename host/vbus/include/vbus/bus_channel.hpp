// One named virtual CAN bus channel: node transmit queues, arbitration, frame timing, fault confinement
// counters, fault injection and load statistics. Pure logic with time passed in (monotonic ns), so it is
// tested deterministically without sockets; the server drives it with the real clock.
//
// Model:
//  - Each node (client) has a FIFO transmit queue (like a SocketCAN socket). When the bus becomes idle, the head
//    frames of all nodes that are ready at that instant arbitrate; the lowest arbitration_key() wins and holds
//    the bus for frame_duration_ns(). A frame offered to an idle bus starts at once. So a flooded bus delays
//    low-priority frames exactly as a real one does, and a node that keeps offering a high-priority frame
//    (babbling) starves every higher identifier.
//  - A frame is delivered (to every other node) when its transmission ends, stamped with that time.
//  - Fault confinement (ISO 11898-1): TEC +8 per failed transmission, -1 per success; REC +1 per error seen,
//    -1 per frame received. TEC or REC >= 128: error passive (the node waits 8 extra bit times - suspend
//    transmission - after each of its frames, and its FD frames carry ESI). TEC > 255: bus off: the queue is
//    flushed, the node neither sends nor receives, and it recovers after 128 x 11 recessive bits plus the
//    configured restart delay (if auto-recovery is on) or on command.
// Complexity: advance() is O(frames completed x nodes); no allocation after construction except for the first
// frame of a new identifier in the per-identifier statistics.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "transport/can_frame.hpp"
#include "vbus/faults.hpp"
#include "vbus/frame_timing.hpp"
#include "vbus/ring.hpp"

namespace hapticsim::vbus {

using NodeId = std::uint32_t;
inline constexpr NodeId kBabblerNode = 0;  // the virtual babbling node; client nodes start at 1
inline constexpr std::int64_t kNever = INT64_MAX;

enum class NodeState : std::uint8_t { kErrorActive, kErrorPassive, kBusOff };
[[nodiscard]] const char* to_string(NodeState s) noexcept;

enum class SubmitResult : std::uint8_t { kQueued, kQueueFull, kBusOff, kCut, kInvalid, kUnknownNode };

struct Delivery {
  NodeId sender = 0;
  transport::CanFrame frame{};  // timestamp_ns: monotonic time of delivery (the server maps it to wall time)
};

struct NodeInfo {
  NodeId id = 0;
  std::uint16_t port = 0;  // the client's TCP port, so tests can find their node
  NodeState state = NodeState::kErrorActive;
  int tec = 0;
  int rec = 0;
  bool cut = false;
  std::size_t pending = 0;
  std::uint64_t sent = 0;          // frames that completed on the bus
  std::uint64_t tx_errors = 0;     // failed transmissions (corrupted)
  std::uint64_t queue_drops = 0;   // refused because the queue was full, the node was bus-off or cut
  std::uint64_t busoff_count = 0;
  std::uint64_t rx_drops = 0;      // frames to this node the server dropped because it read too slowly
};

struct IdStats {
  std::uint64_t frames = 0;
  std::uint64_t bits = 0;
  std::int64_t busy_ns = 0;
  std::uint64_t errors = 0;
  std::uint64_t dropped = 0;
};

struct ChannelStats {
  std::uint64_t frames = 0;        // transmissions completed (duplicates included)
  std::uint64_t delivered = 0;     // frames handed to receivers (once per frame, not per receiver)
  std::uint64_t bits = 0;
  std::int64_t busy_ns = 0;        // bus time used by completed and corrupted transmissions
  std::uint64_t errors = 0;        // corrupted transmissions (error frames)
  std::uint64_t dropped = 0;       // lost to the drop fault
  std::uint64_t lost_corrupt = 0;  // corrupted and not retransmitted
  std::uint64_t duplicated = 0;
  std::uint64_t reordered = 0;
  std::uint64_t babbled = 0;
  std::uint64_t queue_drops = 0;   // frames refused at submit (each also answered to its sender)
  std::uint64_t receive_drops = 0;  // frames not written to a receiver that read too slowly (once per receiver)
  std::size_t pending = 0;         // frames waiting in node queues now
  double load_window = 0.0;        // busy fraction over the last window_ns
  std::int64_t window_ns = 1'000'000'000;
};

class BusChannel {
 public:
  struct Options {
    BusTiming timing{};
    std::size_t queue_capacity = 1024;  // per node
    bool auto_recover = true;
    std::int64_t restart_delay_ns = 0;  // added to the 128 x 11 bit recovery time
    std::uint64_t seed = 1;
  };

  BusChannel(std::string name, Options options);

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] const BusTiming& timing() const noexcept { return opt_.timing; }
  void set_timing(const BusTiming& t) noexcept { opt_.timing = t; }
  void set_auto_recover(bool on, std::int64_t restart_delay_ns) noexcept;
  void seed(std::uint64_t s) { rng_.seed(s); }

  void add_node(NodeId id, std::uint16_t port);
  void remove_node(NodeId id);

  // Offer a frame for transmission at `now`. Call advance(now) first so the bus state is current.
  SubmitResult submit(NodeId id, const transport::CanFrame& f, std::int64_t now);
  // Run the bus up to `now`, appending every delivery that is due to `out`.
  void advance(std::int64_t now, std::vector<Delivery>& out);
  // When advance() next has work to do (kNever if nothing is scheduled).
  [[nodiscard]] std::int64_t next_event_ns() const noexcept;
  // The server dropped a delivered frame to node `id` (its reader fell behind): counted in the statistics.
  void note_receive_drop(NodeId id) noexcept;
  // Whether a node currently receives frames (not cut, not bus off).
  [[nodiscard]] bool receives(NodeId id) const noexcept;

  // Faults and control.
  FaultSet& faults() noexcept { return faults_; }
  bool set_cut(NodeId id, bool cut);
  bool set_counters(NodeId id, int tec, int rec, std::int64_t now);
  bool recover(NodeId id);
  void set_babble(const Babble& b, std::int64_t now) noexcept {
    faults_.babble = b;
    babble_next_ = now;
  }
  [[nodiscard]] bool paused() const noexcept { return paused_; }
  void pause() noexcept { paused_ = true; }
  void resume(std::int64_t now) noexcept;
  void reset_stats() noexcept;
  // Length of the load window (default 1 s).
  void set_window(std::int64_t ns) noexcept { stats_.window_ns = ns; }

  [[nodiscard]] ChannelStats stats(std::int64_t now) const;
  [[nodiscard]] const std::map<std::uint32_t, IdStats>& id_stats() const noexcept { return id_stats_; }
  // Window statistics per identifier key (id | 0x80000000 for extended): frames and busy ns in the last window.
  void window_by_id(std::int64_t now, std::map<std::uint32_t, IdStats>& out) const;
  [[nodiscard]] std::vector<NodeInfo> nodes() const;
  [[nodiscard]] NodeId node_by_port(std::uint16_t port) const noexcept;

  // Identifier key used in the statistics: the id, with bit 31 set for extended ids.
  [[nodiscard]] static constexpr std::uint32_t stats_key(const transport::CanFrame& f) noexcept {
    return f.id | (f.extended() ? 0x80000000u : 0u);
  }

 private:
  struct Pending {
    transport::CanFrame frame{};
    std::int64_t submitted_ns = 0;
    bool duplicate = false;  // the retransmitted copy of the duplicate fault (not duplicated again)
  };
  struct Node {
    NodeInfo info{};
    Ring<Pending> queue;
    std::int64_t ready_at = 0;      // error-passive suspend ends
    std::int64_t busoff_until = kNever;
    bool alive = false;
  };
  struct Transmission {
    bool active = false;
    std::size_t slot = 0;  // node slot, or babbler_slot
    Pending p{};
    std::int64_t end = 0;
    std::int64_t duration = 0;
    bool corrupt = false;
  };
  struct Scheduled {
    std::int64_t due = 0;
    Delivery d{};
  };
  struct WindowEntry {
    std::int64_t end = 0;
    std::int64_t busy = 0;
    std::uint32_t key = 0;
  };
  static constexpr std::size_t kBabblerSlot = SIZE_MAX;

  Node* find(NodeId id) noexcept;
  const Node* find(NodeId id) const noexcept;
  double uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_); }
  bool start_next(std::int64_t now);
  void finish();
  void deliver(const Pending& p, NodeId sender, std::int64_t end);
  void release_due(std::int64_t now, std::vector<Delivery>& out);
  void update_state(Node& n, std::int64_t now);
  void record_window(std::int64_t end, std::int64_t busy, std::uint32_t key);
  [[nodiscard]] std::int64_t bit_ns(std::uint32_t bits) const noexcept { return bits_to_ns(bits, opt_.timing.nominal_bps); }

  std::string name_;
  Options opt_;
  FaultSet faults_{};
  std::mt19937_64 rng_;
  std::vector<Node> nodes_;
  Transmission tx_{};
  std::int64_t bus_free_at_ = 0;
  std::int64_t babble_next_ = 0;
  bool paused_ = false;
  Ring<Scheduled> outgoing_;
  std::int64_t last_due_ = 0;
  bool held_valid_ = false;
  Scheduled held_{};
  Ring<WindowEntry> window_;
  ChannelStats stats_{};
  std::map<std::uint32_t, IdStats> id_stats_;
};

}  // namespace hapticsim::vbus
