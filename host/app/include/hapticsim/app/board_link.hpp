// The host's end of the CAN link to one board (protocol/README.md): messages encoded and reassembled by the
// protocol codec over a transport, and the link's own protocol:
//   - handshake: identity_request every 200 ms until an identity whose features cover the scene's needs
//     (otherwise SessionError naming every missing feature); SessionError after the handshake timeout;
//   - the driven tool's technique written to the board's `technique` register after each handshake, before
//     the board is armed (an armed board answers wrong_state: disarm, write, arm; any other refusal ends the
//     run, as the board would render another technique's force);
//   - host heartbeat `running` at 10 Hz; `command arm` after the handshake, after the first patch that follows
//     it, and when a board heartbeat reports idle or timeout (watchdog) while the host runs it;
//   - a board fault starts the handshake again after 0.5 s; so do a reconnect and a board silent for 1 s;
//   - an identity mid-run (a reboot) is a new handshake; one that lacks what the scene needs disarms the board and
//     the run goes on waiting for a board that can run it (only the run's first board ends the run);
//   - the same identity again within 0.5 s of the last one or of the last identity_request (the bus duplicated the
//     frame, or the board answered an earlier request of this handshake) is a repeat, not a reboot: ignored;
//   - each handshake after the first is counted under its cause (RunStats::rehandshakes_*);
//   - the technique write succeeds when the reply to the latest write carries the requested technique as the value
//     in effect (whatever its status); replies to earlier writes (repeated or late frames) are ignored;
//   - a command reply whose sequence number is not among the last commands sent is counted as unsolicited.
// Link messages are handled here; the application's (tool and patch state, force report, contact and cut
// events) go to a BoardListener. A handler that throws is counted and its message dropped: the run goes on.
// Flow control: a message goes out whole or not at all. Its frames are encoded first and sent only when the
// transport has room for all of them (Transport::tx_room); otherwise nothing is sent and it counts as deferred.
// Bus load: the measured busy fraction, the union of the bus time of every frame seen on the bus (received frames
// and the transport's echoes of our own, at their bus end time), never above 1.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "hapticsim/app/capabilities.hpp"
#include "hapticsim/app/run_stats.hpp"
#include "hapticsim/app/session_clock.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/transport.hpp"
#include "transport/transport.hpp"

namespace hapticsim::app {

class BoardListener {
 public:
  virtual ~BoardListener() = default;
  // A handshake completed (the first one or again after a fault or reconnect): the board holds no patch.
  virtual void on_identified() = 0;
  virtual void on_tool_state(const protocol::ToolState& m, std::int64_t frame_ns) = 0;
  virtual void on_patch_state(const protocol::PatchState& m, std::int64_t frame_ns) = 0;
  virtual void on_force_report(const protocol::ForceReport& m) = 0;
  virtual void on_contact_event(const protocol::ContactEvent& m) = 0;
  virtual void on_cut_event(const protocol::CutEvent& m) = 0;
};

// Downloads use their own transfer ids, so a long patch transfer never shares an id with a short message.
enum class TransferChannel : std::uint8_t { kDownload = 0, kOther = 1 };

class BoardLink {
 public:
  BoardLink(transport::Transport& bus, protocol::Profile profile, const Requirements& req, std::string scene_file,
            std::string bus_name, double handshake_timeout_s, const SessionClock& clock, RunStats& st);

  // A register to write after every handshake, before the board is armed (the technique register is always
  // written). A refusal is logged; the run goes on with the board's value.
  void write_at_handshake(protocol::Register reg, std::uint32_t value) { extra_writes_.push_back({reg, value}); }

  // Encodes and sends `m`; false when the codec or the transport refused it (the rest of the transfer is not sent).
  template <typename Msg>
  bool send(const Msg& m, TransferChannel ch = TransferChannel::kOther) {
    std::uint8_t& tid = ch == TransferChannel::kDownload ? tid_download_ : tid_other_;
    const std::uint8_t tid_before = tid;
    frames_.clear();
    const auto r = protocol::send(m, profile_, tid, [&](const protocol::Frame& f) { frames_.push_back(f); });
    if (r.error != protocol::Error::kOk) {
      encode_failed(Msg::kId, r.error);
      return false;
    }
    return send_whole(tid, tid_before);
  }

  // The handshake, heartbeat and re-handshake timers at time t. Throws SessionError on a handshake timeout.
  void service(double t);
  // Waits up to `wait` for frames, then dispatches every frame waiting. Throws SessionError when the board's
  // identity lacks what the scene needs.
  void receive(std::chrono::microseconds wait, BoardListener& listener);
  // A patch was sent: the first one after a handshake arms the board.
  void patch_sent();
  // The last words of a run: heartbeat `stopping` if the board is there, and a short drain.
  void stop();

  [[nodiscard]] bool ready() const { return bus_.state() == transport::LinkState::kReady; }
  [[nodiscard]] bool identified() const { return identified_; }
  [[nodiscard]] protocol::BoardState board_state() const { return board_state_; }
  [[nodiscard]] std::uint16_t board_faults() const { return board_faults_; }
  [[nodiscard]] protocol::Profile profile() const { return profile_; }
  // The measured bus load since the first frame seen or sent: a busy fraction in [0, 1].
  [[nodiscard]] double bus_load() const;

 private:
  void sent_frame(const protocol::Frame& f);  // counts a frame the transport took
  bool send_whole(std::uint8_t& tid, std::uint8_t tid_before);
  void note_bus(std::int64_t end_ns, double duration_s);
  void encode_failed(unsigned id, protocol::Error e);
  void dispatch(const transport::CanFrame& f, BoardListener& listener);
  template <typename M>
  void handle(const M& msg, const transport::CanFrame& f, BoardListener& listener);
  enum class Cause : std::uint8_t { kFirst, kFault, kReidentified, kReconnect, kSilent };
  void start_handshake(double t, Cause cause);
  void count_handshake();
  [[nodiscard]] bool repeated_identity(const protocol::Identity& id) const;
  void send_identity_request();
  void send_heartbeat(protocol::HostState s);
  void send_command(protocol::CommandOp op);
  void on_identity(const protocol::Identity& id, BoardListener& listener);
  void on_command_reply(const protocol::CommandReply& r);
  void on_register_reply(const protocol::RegisterReply& r);
  void write_technique();
  void on_board_heartbeat(const protocol::HeartbeatBoard& h);
  void on_fault_bits(std::uint16_t faults);
  void log(const std::string& line);

  transport::Transport& bus_;
  protocol::Profile profile_;
  Requirements req_;
  std::string scene_file_, bus_name_;
  double handshake_timeout_s_;
  const SessionClock& clock_;
  RunStats& st_;
  protocol::Reassembler<4, protocol::PatchDownload::kMaxSize> rx_;
  std::uint8_t tid_download_ = 0, tid_other_ = 0;
  std::vector<protocol::Frame> frames_;  // the message being sent, encoded (reserved once)
  std::vector<transport::CanFrame> tx_;  // the same as transport frames, handed over in one send_many
  std::int64_t load_start_ns_ = 0, load_covered_ns_ = 0;  // the bus-load union: its start and how far it reaches
  std::string refusal_;  // set while decoding (the codec's visitor is noexcept), thrown by receive()

  bool identified_ = false;
  bool link_was_ready_ = false;
  double handshake_started_ = 0;
  double last_identity_request_ = -1e9;
  double last_board_frame_ = 0;
  double last_heartbeat_ = -1e9;
  double rehandshake_at_ = -1;
  Cause cause_ = Cause::kFirst;           // why the handshake under way started
  std::uint16_t rehandshake_bits_ = 0;    // the fault bits that scheduled rehandshake_at_
  protocol::Identity identity_{};         // the board identified last
  double identity_at_ = -1e9;             // when it was accepted (host clock)
  std::uint8_t technique_seq_ = 0;        // the seq of the latest technique write
  bool technique_pending_ = false;        // and its reply not yet read
  std::uint8_t hb_seq_ = 0;
  static constexpr std::uint8_t kCommandsInFlight = 16;  // replies to the last 16 commands are ours
  std::uint8_t cmd_seq_ = 0;
  std::uint8_t reg_seq_ = 0;
  int technique_retries_ = 0;
  double last_arm_ = -1e9;
  bool arm_after_patch_ = false;
  std::uint16_t board_faults_ = 0;
  protocol::BoardState board_state_ = protocol::BoardState::kBoot;
  std::string last_logged_;
  struct Write {
    protocol::Register reg;
    std::uint32_t value;
  };
  std::vector<Write> extra_writes_;
};

}  // namespace hapticsim::app
