#include "hapticsim/app/board_link.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <type_traits>

#include "hapticsim/app/bus_time.hpp"
#include "hapticsim/app/session_error.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;
namespace ht = hapticsim::transport;

BoardLink::BoardLink(ht::Transport& bus, hp::Profile profile, const Requirements& req, std::string scene_file,
                     std::string bus_name, double handshake_timeout_s, const SessionClock& clock, RunStats& st)
    : bus_(bus), profile_(profile), req_(req), scene_file_(std::move(scene_file)), bus_name_(std::move(bus_name)),
      handshake_timeout_s_(handshake_timeout_s), clock_(clock), st_(st), rx_(profile, 50000) {
  // The profile's largest message (a full patch download), so a send never allocates.
  const std::size_t per = hp::frame_capacity(profile) - hp::kMultiFrameHeader;
  const std::size_t most = (hp::kMultiFrameStartExtra + hp::PatchDownload::kMaxSize + hp::kMultiFrameCrc + per - 1) / per;
  frames_.reserve(most);
  tx_.reserve(most);
}

void BoardLink::log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }

void BoardLink::sent_frame(const hp::Frame& f) {
  ++st_.frames_tx;
  st_.bytes_tx += f.len;
  st_.bus_time_s += frame_bus_time_s(f.len, f.fd);
  // A transport that echoes our frames times them on the bus; otherwise the frame is taken as sent now.
  if (!bus_.confirms_own()) note_bus(ht::wall_clock_ns(), frame_bus_time_s(f.len, f.fd));
}

bool BoardLink::send_whole(std::uint8_t& tid, std::uint8_t tid_before) {
  if (frames_.size() > bus_.tx_room()) {
    // No room for the whole message: none of it goes (a transfer with frames missing is lost at the board anyway).
    if (ready()) ++st_.tx_deferred;  // (with the link down every send fails: that is not flow control)
    tid = tid_before;
    return false;
  }
  // One write for the whole message: its frames reach the bus together (Transport::send_many).
  tx_.clear();
  for (const protocol::Frame& f : frames_) {
    ht::CanFrame c{};
    c.id = f.id;
    c.len = f.len;
    c.flags = f.fd ? static_cast<std::uint8_t>(ht::kFlagFd | ht::kFlagBrs) : std::uint8_t{0};
    for (std::size_t i = 0; i < f.len; ++i) c.data[i] = f.data[i];
    tx_.push_back(c);
  }
  const std::size_t sent = bus_.send_many(tx_);
  for (std::size_t i = 0; i < sent; ++i) sent_frame(frames_[i]);
  return sent == frames_.size();  // fewer: the link went down mid-message
}

void BoardLink::note_bus(std::int64_t end_ns, double duration_s) {
  const std::int64_t now = ht::wall_clock_ns();
  end_ns = std::min(end_ns, now);
  std::int64_t begin = end_ns - static_cast<std::int64_t>(duration_s * 1e9);
  if (load_start_ns_ == 0) load_start_ns_ = load_covered_ns_ = begin;
  begin = std::max(begin, load_covered_ns_);  // frames overlap only when the bus or a clock says so: count once
  if (end_ns > begin) st_.bus_busy_s += static_cast<double>(end_ns - begin) * 1e-9;
  load_covered_ns_ = std::max(load_covered_ns_, end_ns);
  st_.bus_span_s = static_cast<double>(now - load_start_ns_) * 1e-9;
}

double BoardLink::bus_load() const {
  if (load_start_ns_ == 0) return 0;
  const double span = static_cast<double>(ht::wall_clock_ns() - load_start_ns_) * 1e-9;
  return span > 0 ? std::clamp(st_.bus_busy_s / span, 0.0, 1.0) : 0.0;
}

void BoardLink::encode_failed(unsigned id, hp::Error e) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "encode of message 0x%03X failed: %s", id, hp::error_name(e));
  log(buf);
}

void BoardLink::send_identity_request() {
  hp::IdentityRequest q{};
  q.version_major = hp::kProtocolVersionMajor;
  q.version_minor = hp::kProtocolVersionMinor;
  send(q);
  last_identity_request_ = clock_.now();
}

void BoardLink::send_heartbeat(hp::HostState s) {
  hp::HeartbeatHost h{};
  h.state = s;
  h.seq = hb_seq_++;
  h.faults = board_faults_;
  h.uptime = static_cast<std::uint32_t>(clock_.now() * 1000.0);
  h.rx_frames = static_cast<std::uint16_t>(st_.frames_rx & 0xFFFF);
  h.tx_frames = static_cast<std::uint16_t>(st_.frames_tx & 0xFFFF);
  h.rx_errors = static_cast<std::uint16_t>(st_.decode_errors & 0xFFFF);
  send(h);
  last_heartbeat_ = clock_.now();
}

void BoardLink::send_command(hp::CommandOp op) {
  hp::Command c{};
  c.op = op;
  c.seq = cmd_seq_++;
  c.arg = 0;
  if (send(c) && op == hp::CommandOp::kArm) {
    last_arm_ = clock_.now();
    ++st_.arm_commands;
  }
}

void BoardLink::start_handshake(double t, Cause cause) {
  identified_ = false;
  cause_ = cause;
  handshake_started_ = t;
  send_identity_request();
}

void BoardLink::count_handshake() {
  if (st_.handshakes++ == 0) return;  // the run's first
  switch (cause_) {
    case Cause::kFault:
      ++st_.rehandshakes_fault;
      st_.rehandshake_fault_bits = static_cast<std::uint16_t>(st_.rehandshake_fault_bits | rehandshake_bits_);
      break;
    case Cause::kReidentified: ++st_.rehandshakes_reidentified; break;
    case Cause::kReconnect: ++st_.rehandshakes_reconnect; break;
    case Cause::kSilent: ++st_.rehandshakes_silent; break;
    case Cause::kFirst: ++st_.rehandshakes_reconnect; break;  // a first handshake redone: the link came back
  }
}

// The identity of the board already driven, again, shortly after it was accepted or after this host asked for it:
// a frame the bus delivered twice, or the board's answer to an earlier identity_request of the same handshake.
bool BoardLink::repeated_identity(const hp::Identity& id) const {
  constexpr double kRepeatWindowS = 0.5;
  const double now = clock_.now();
  return identified_ && id == identity_ &&
         (now - identity_at_ <= kRepeatWindowS || now - last_identity_request_ <= kRepeatWindowS);
}

void BoardLink::service(double t) {
  const bool up = ready();
  if (up && !link_was_ready_) {
    if (st_.handshakes > 0) {
      ++st_.reconnects;
      log("bus link back: handshake again");
    }
    start_handshake(t, st_.handshakes > 0 ? Cause::kReconnect : Cause::kFirst);
  }
  if (!up && link_was_ready_) log("bus link lost: waiting for the transport to reconnect");
  link_was_ready_ = up;
  if (!up) return;
  if (!identified_) {
    if (t - last_identity_request_ > 0.2) send_identity_request();
    if (t - handshake_started_ > handshake_timeout_s_) {
      throw SessionError("no identity reply from the board within " + std::to_string(handshake_timeout_s_) + " s on " +
                         bus_name_ + " (is the device or emulator running on that channel?)");
    }
    return;
  }
  if (t - last_heartbeat_ > 0.1) send_heartbeat(hp::HostState::kRunning);
  if (rehandshake_at_ >= 0 && t >= rehandshake_at_) {
    rehandshake_at_ = -1;
    start_handshake(t, Cause::kFault);
  } else if (t - last_board_frame_ > 1.0 && st_.frames_rx > 0) {
    log("board silent for 1 s: handshake again");
    last_board_frame_ = t;
    start_handshake(t, Cause::kSilent);
  }
}

void BoardLink::receive(std::chrono::microseconds wait, BoardListener& listener) {
  bus_.poll(wait);
  std::array<ht::CanFrame, 256> frames{};
  for (;;) {
    const std::size_t n = bus_.receive(frames);
    for (std::size_t i = 0; i < n; ++i) dispatch(frames[i], listener);
    if (!refusal_.empty()) {
      send_heartbeat(hp::HostState::kStopping);
      throw SessionError(refusal_);
    }
    if (n < frames.size()) break;
  }
}

void BoardLink::patch_sent() {
  if (!arm_after_patch_) return;
  arm_after_patch_ = false;
  send_command(hp::CommandOp::kArm);
}

void BoardLink::stop() {
  if (ready() && identified_) send_heartbeat(hp::HostState::kStopping);
  bus_.poll(std::chrono::milliseconds(20));
  if (load_start_ns_ != 0) st_.bus_span_s = static_cast<double>(ht::wall_clock_ns() - load_start_ns_) * 1e-9;
  const ht::TransportStats ts = bus_.stats();
  st_.tx_refused_by_bus = ts.tx_refused;
}

void BoardLink::dispatch(const ht::CanFrame& f, BoardListener& listener) {
  note_bus(f.timestamp_ns > 0 ? f.timestamp_ns : ht::wall_clock_ns(), frame_bus_time_s(f.len, f.fd()));
  if ((f.flags & ht::kFlagOwn) != 0) return;  // our own frame, echoed when it left the bus: counted when sent
  ++st_.frames_rx;
  st_.bytes_rx += f.len;
  st_.bus_time_s += frame_bus_time_s(f.len, f.fd());
  last_board_frame_ = clock_.now();
  if (f.id >= 0x800 || f.extended()) return;
  const auto id = static_cast<std::uint16_t>(f.id);
  // Host-to-board messages from another host on the bus are not ours to decode.
  if (id == hp::HeartbeatHost::kId || id == hp::RingUpdate::kId || id == hp::PatchDownload::kId ||
      id == hp::RegisterWrite::kId || id == hp::RegisterRead::kId || id == hp::IdentityRequest::kId ||
      id == hp::TimeSyncRequest::kId || id == hp::Command::kId) {
    return;
  }
  // A transfer's timeout runs in the frames' bus time: frames that arrived in time and were read late, after a
  // long host step, are not a timed-out transfer.
  const std::int64_t at_ns = f.timestamp_ns > 0 ? f.timestamp_ns : ht::wall_clock_ns();
  const auto r = rx_.feed(id, std::span<const std::uint8_t>(f.data.data(), f.len),
                          static_cast<std::uint64_t>(at_ns / 1000));
  if (r.error != hp::Error::kOk) {
    if (r.error != hp::Error::kDuplicate) ++st_.decode_errors;
    return;
  }
  if (!r.complete) return;
  const hp::Error e = hp::decode_any(r.id, r.payload, [&](const auto& msg) {
    // The decoder's visitor is noexcept: a handler that throws (a physics or cutting error on input the
    // checks missed) is logged and the message dropped, never a terminate.
    try {
      handle(msg, f, listener);
    } catch (const std::exception& ex) {
      ++st_.handler_errors;
      log(std::string("message ") + std::string(std::decay_t<decltype(msg)>::kName) + " dropped: " + ex.what());
    }
  });
  if (e != hp::Error::kOk) ++st_.decode_errors;
}

template <typename M>
void BoardLink::handle(const M& msg, const ht::CanFrame& f, BoardListener& listener) {
  if constexpr (std::is_same_v<M, hp::ToolState>) listener.on_tool_state(msg, f.timestamp_ns);
  else if constexpr (std::is_same_v<M, hp::PatchState>) listener.on_patch_state(msg, f.timestamp_ns);
  else if constexpr (std::is_same_v<M, hp::ForceReport>) listener.on_force_report(msg);
  else if constexpr (std::is_same_v<M, hp::ContactEvent>) listener.on_contact_event(msg);
  else if constexpr (std::is_same_v<M, hp::CutEvent>) listener.on_cut_event(msg);
  else if constexpr (std::is_same_v<M, hp::Identity>) on_identity(msg, listener);
  else if constexpr (std::is_same_v<M, hp::CommandReply>) on_command_reply(msg);
  else if constexpr (std::is_same_v<M, hp::RegisterReply>) on_register_reply(msg);
  else if constexpr (std::is_same_v<M, hp::HeartbeatBoard>) on_board_heartbeat(msg);
  else if constexpr (std::is_same_v<M, hp::Fault>) on_fault_bits(msg.faults);
}

void BoardLink::on_identity(const hp::Identity& id, BoardListener& listener) {
  if (repeated_identity(id)) {
    ++st_.identity_repeats;
    return;
  }
  char buf[160];
  std::snprintf(buf, sizeof buf, "protocol %u.%u firmware 0x%04X serial %08X loop %u Hz features %s",
                static_cast<unsigned>(id.version_major), static_cast<unsigned>(id.version_minor),
                static_cast<unsigned>(id.firmware_version), static_cast<unsigned>(id.serial),
                static_cast<unsigned>(id.loop_rate), feature_names(id.features).c_str());
  st_.identity = buf;
  const std::string problem = capability_problem(req_, id);
  if (!problem.empty()) {
    if (st_.handshakes == 0) {
      // The first board of the run cannot run the scene: say so and end the run (its summary is still written).
      refusal_ = scene_file_ + ": refusing to run: " + problem;
      return;
    }
    // A board that re-identified mid-run (a reboot, another node) without what the scene needs: it drives
    // nothing (disarm), the simulation state is kept, and the handshake goes on until a board that can run
    // the scene answers or the run ends.
    if (identified_ || last_logged_ != problem) log("board re-identified without what the scene needs: " + problem + "; disarmed, waiting for a board that can run it");
    last_logged_ = problem;
    ++st_.reidentifications;
    if (identified_) {
      send_command(hp::CommandOp::kDisarm);
      // The handshake starts again now: its timeout counts from here, not from the run's first handshake.
      handshake_started_ = clock_.now();
      cause_ = Cause::kReidentified;
    }
    identified_ = false;
    return;
  }
  if (identified_) {
    // An identity while identified: the board rebooted or re-identified. It holds no patch and must be set up again.
    ++st_.reidentifications;
    log("board re-identified mid-run: handshake again");
    cause_ = Cause::kReidentified;
  }
  if (!identified_ || st_.handshakes == 0) log("device: " + st_.identity);
  identified_ = true;
  identity_ = id;
  identity_at_ = clock_.now();
  count_handshake();
  // The board runs the driven tool's technique ([0087]-[0101]): its register, written before the host's
  // heartbeat and the arm command (a board that drives its motors refuses it: see on_register_reply).
  technique_retries_ = 0;
  write_technique();
  for (const Write& w : extra_writes_) {
    hp::RegisterWrite m{};
    m.reg = w.reg;
    m.seq = reg_seq_++;
    m.value = w.value;
    send(m);
  }
  send_heartbeat(hp::HostState::kRunning);
  // Arm explicitly (this also clears a latched watchdog expiry), and again once a patch is on the board.
  send_command(hp::CommandOp::kArm);
  arm_after_patch_ = true;
  listener.on_identified();
}

void BoardLink::on_command_reply(const hp::CommandReply& r) {
  // A reply to a command this host never sent (another host, a replayed frame): counted, not a refusal.
  const auto age = static_cast<std::uint8_t>(cmd_seq_ - 1u - r.seq);
  if (cmd_seq_ == 0 || age >= kCommandsInFlight) {
    ++st_.unsolicited_replies;
    return;
  }
  if (r.status == hp::CommandStatus::kOk) return;
  ++st_.command_refusals;
  char buf[160];
  std::snprintf(buf, sizeof buf, "board refused command op %u seq %u: status %s in state %s, faults 0x%04X",
                static_cast<unsigned>(r.op), static_cast<unsigned>(r.seq), hp::to_string(r.status),
                hp::to_string(r.state), static_cast<unsigned>(r.faults));
  if (last_logged_ != buf) log(buf);
  last_logged_ = buf;
}

void BoardLink::write_technique() {
  hp::RegisterWrite w{};
  w.reg = hp::Register::kTechnique;
  w.seq = reg_seq_++;
  technique_seq_ = w.seq;
  technique_pending_ = true;
  w.value = static_cast<std::uint32_t>(req_.technique);
  send(w);
}

void BoardLink::on_register_reply(const hp::RegisterReply& r) {
  if (r.reg != hp::Register::kTechnique) {
    if (r.status != hp::RegisterStatus::kOk) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "board refused register %u: status %s (its value stays %u)",
                    static_cast<unsigned>(r.reg), hp::to_string(r.status), static_cast<unsigned>(r.value));
      log(buf);
    }
    return;
  }
  // Only the first reply to the latest write counts: one to an earlier write, or repeated by the bus, is stale.
  if (!technique_pending_ || r.seq != technique_seq_) return;
  technique_pending_ = false;
  if (r.value == static_cast<std::uint32_t>(req_.technique)) {
    // The value in effect is the technique asked for: the board renders it (an armed board that already ran it
    // answers wrong_state with that value; nothing needs to change).
    ++st_.register_writes_ok;
    return;
  }
  if (r.status == hp::RegisterStatus::kWrongState && technique_retries_ < 3) {
    // Still armed from before a re-handshake: disarm (the board ramps its force to zero), write, arm again.
    ++technique_retries_;
    send_command(hp::CommandOp::kDisarm);
    write_technique();
    send_command(hp::CommandOp::kArm);
    return;
  }
  // A board that will not run the scene's technique would render another one's force.
  char buf[200];
  std::snprintf(buf, sizeof buf, "refusing to run: the board refused technique %u (register technique: status %s, value %u)",
                static_cast<unsigned>(req_.technique), hp::to_string(r.status), static_cast<unsigned>(r.value));
  refusal_ = scene_file_ + ": " + buf;
}

void BoardLink::on_board_heartbeat(const hp::HeartbeatBoard& h) {
  board_state_ = h.state;
  on_fault_bits(h.faults);
  // Re-arm a board left idle or timed out (watchdog) while the host still runs it.
  if (identified_ && rehandshake_at_ < 0 &&
      (h.state == hp::BoardState::kIdle || h.state == hp::BoardState::kTimeout) && clock_.now() - last_arm_ > 0.5) {
    send_command(hp::CommandOp::kArm);
  }
}

void BoardLink::on_fault_bits(std::uint16_t faults) {
  if (faults != 0 && faults != board_faults_) {
    ++st_.faults;
    char buf[96];
    std::snprintf(buf, sizeof buf, "board fault 0x%04X: re-handshake in 0.5 s to clear it", static_cast<unsigned>(faults));
    log(buf);
    rehandshake_at_ = clock_.now() + 0.5;
    rehandshake_bits_ = faults;
  }
  board_faults_ = faults;
}

}  // namespace hapticsim::app
