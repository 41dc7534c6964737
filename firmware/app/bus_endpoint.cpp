#include "app/bus_endpoint.hpp"

#include "app/patch_download.hpp"
#include "protocol/node_stream.hpp"

#include <span>

namespace hapticsim::fw {
namespace {

namespace p = hapticsim::protocol;

std::span<const std::uint8_t> payload(const p::Frame& f) { return {f.data.data(), f.len}; }

// A multi-frame transfer silent this long is dropped (a patch_download takes a few ms on CAN FD).
constexpr std::uint64_t kReassemblyTimeoutUs = 500'000;

// The core's technique enumeration follows the protocol's numbering (the technique register holds the protocol's
// value).
static_assert(static_cast<int>(core::Technique::kStickyNode) == static_cast<int>(p::Technique::kStickyNode) &&
                  static_cast<int>(core::Technique::kShrinkFace) == static_cast<int>(p::Technique::kShrinkFace) &&
                  static_cast<int>(core::Technique::kPushFace) == static_cast<int>(p::Technique::kPushFace),
              "core::Technique and the protocol's technique enum must agree");

}  // namespace

BusEndpoint::BusEndpoint(FirmwareApp& app, const BuildInfo& build, protocol::Profile profile,
                         PatchContactEngine* engine)
    : app_(app), build_(build), profile_(profile), engine_(engine), reasm_(profile, kReassemblyTimeoutUs) {
  apply_engine_config();
}

void BusEndpoint::apply_engine_config() {
  if (engine_ == nullptr) return;
  const RegisterFile& regs = app_.registers();
  // In range by the register's checks (0..2), and built in (unsupported_feature otherwise).
  engine_->set_technique(static_cast<core::Technique>(regs.u32<p::Register::kTechnique>()));
  engine_->set_stiffness_gain(regs.f32<p::Register::kStiffnessGain>());
}

p::RegisterStatus BusEndpoint::read(p::Register id, std::uint32_t* raw) const { return app_.read_register(id, raw); }

p::RegisterStatus BusEndpoint::write(p::Register id, std::uint32_t raw) {
  const p::RegisterStatus st = app_.write_register(id, raw);
  if (st == p::RegisterStatus::kOk) apply_engine_config();
  return st;
}

template <typename Msg>
void BusEndpoint::emit(const Msg& m, FrameSink sink, void* ctx) {
  struct Forward {
    FrameSink sink;
    void* ctx;
    std::uint32_t* count;
    void operator()(const p::Frame& f) const {
      ++*count;
      sink(ctx, f);
    }
  };
  std::uint8_t& tid = transfer_id_[(Msg::kId >> 8) & 3u];
  (void)p::send(m, profile_, tid, Forward{sink, ctx, &counters_.tx_frames});
}

void BusEndpoint::on_frame(const p::Frame& f, FrameSink sink, void* ctx) {
  // Every frame goes through the reassembler: it checks single-frame lengths against the profile and joins
  // the multi-frame transfers (patch_download; heartbeat_host and ring_update on classic CAN).
  const std::uint64_t now_us = static_cast<std::uint64_t>(app_.uptime_ticks()) * 1'000'000u /
                               (build_.tick_rate_hz == 0 ? 1u : build_.tick_rate_hz);
  const p::FeedResult fr = reasm_.feed(f.id, payload(f), now_us);
  if (fr.error == p::Error::kDuplicate) {
    ++counters_.rx_ignored;
    return;
  }
  if (fr.error != p::Error::kOk) {
    ++counters_.rx_errors;
    return;
  }
  if (!fr.complete) return;  // a transfer in progress: only the whole message counts
  dispatch(f.id, fr.payload, sink, ctx);
}

void BusEndpoint::dispatch(std::uint16_t id, std::span<const std::uint8_t> in, FrameSink sink, void* ctx) {
  p::Error e = p::Error::kOk;
  bool feeds = true;
  switch (id) {
    case p::HeartbeatHost::kId: {
      p::HeartbeatHost m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) on_heartbeat(m);
      break;
    }
    case p::TimeSyncRequest::kId: {
      p::TimeSyncRequest m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) emit(p::TimeSyncReply{m.host_time, app_.uptime_ticks()}, sink, ctx);
      break;
    }
    case p::Command::kId: {
      p::Command m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        ++counters_.rx_frames;
        app_.on_host_traffic();
        on_command(m, sink, ctx);
        return;
      }
      break;
    }
    case p::RegisterRead::kId: {
      p::RegisterRead m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        p::RegisterReply r{m.reg, m.seq, p::RegisterStatus::kOk, 0};
        r.status = read(m.reg, &r.value);
        emit(r, sink, ctx);
      }
      break;
    }
    case p::RegisterWrite::kId: {
      p::RegisterWrite m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        p::RegisterReply r{m.reg, m.seq, p::RegisterStatus::kOk, 0};
        r.status = write(m.reg, m.value);
        (void)read(m.reg, &r.value);  // the value now in effect
        emit(r, sink, ctx);
      }
      break;
    }
    case p::PatchDownload::kId: {
      e = p::decode(in, download_);
      if (e == p::Error::kOk) {
        ++counters_.rx_frames;
        app_.on_host_traffic();
        on_patch(sink, ctx);
        return;
      }
      if (e == p::Error::kNonFinite || e == p::Error::kBadCount || e == p::Error::kBadFlags ||
          e == p::Error::kOutOfRange) {
        // The transfer arrived intact (its CRC matched) but its content is invalid: that is a bad patch, not
        // line noise, and the host is told so (no element index: the decoder stops at the first bad field).
        ++counters_.rx_errors;
        if (e == p::Error::kOutOfRange) ++counters_.rx_out_of_spec;
        if (engine_ != nullptr) patch_fault(-1, sink, ctx);
        return;
      }
      break;
    }
    case p::RingUpdate::kId: {
      p::RingUpdate m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        ++counters_.rx_frames;
        app_.on_host_traffic();
        on_ring(m, sink, ctx);
        return;
      }
      break;
    }
    case p::IdentityRequest::kId: {
      p::IdentityRequest m;
      e = p::decode(in, m);
      if (e == p::Error::kOk) {
        feeds = false;  // a handshake is not host liveness of a driving session
        // A new handshake is the host's decision to resume: latched faults clear as with clear_fault (the
        // watchdog latch stays: that takes an explicit arm).
        if (app_.state() == State::kFault && app_.execute(Command::kClearFault) == CommandStatus::kOk &&
            engine_ != nullptr) {
          engine_->clear();
        }
        p::Identity idm{};
        idm.version_major = p::kProtocolVersionMajor;
        idm.version_minor = p::kProtocolVersionMinor;
        idm.features = kCapabilities;
        idm.max_nodes = static_cast<std::uint8_t>(p::kMaxPatchNodes);
        idm.max_springs = static_cast<std::uint8_t>(p::kMaxPatchSprings);
        idm.max_faces = static_cast<std::uint8_t>(p::kMaxPatchFaces);
        idm.max_ring = static_cast<std::uint8_t>(p::kMaxPatchRing);
        idm.loop_rate = static_cast<std::uint16_t>(build_.tick_rate_hz);
        idm.firmware_version = static_cast<std::uint16_t>(build_.firmware_version >> 8);  // major.minor
        // The protocol has no build-id field yet; the serial slot carries the build id until it does.
        idm.serial = build_.build_id;
        emit(idm, sink, ctx);
      }
      break;
    }
    default:
      // A valid id of a board-to-host message (another board, or an echo): not for us.
      if (p::max_payload_size(id) != 0) {
        ++counters_.rx_ignored;
      } else {
        ++counters_.rx_errors;
      }
      return;
  }
  if (e != p::Error::kOk) {
    ++counters_.rx_errors;
    if (e == p::Error::kOutOfRange) ++counters_.rx_out_of_spec;
    return;
  }
  ++counters_.rx_frames;
  if (feeds) app_.on_host_traffic();
}

void BusEndpoint::on_heartbeat(const p::HeartbeatHost& m) {
  // Protocol 1.0 behaviour kept by the emulator too: `running` arms a board that is idle with nothing latched
  // (a latched watchdog expiry still needs the explicit command); paused / stopping disarm.
  if (m.state == p::HostState::kRunning) {
    if (app_.state() == State::kIdle && app_.fault_flags() == 0) (void)app_.execute(Command::kArm);
  } else if (m.state == p::HostState::kPaused || m.state == p::HostState::kStopping) {
    (void)app_.execute(Command::kDisarm);
  }
}

void BusEndpoint::on_command(const p::Command& m, FrameSink sink, void* ctx) {
  p::CommandStatus st = p::CommandStatus::kOk;
  const p::CommandInfo* info = p::find_command(m.op);
  if (info != nullptr && info->lockstep) {
    // step: lock-step virtual time, run by the board's loop (steps_pending) and answered after the last tick.
    if (!lockstep_) {
      st = p::CommandStatus::kUnsupported;
    } else if (m.arg < 1u || m.arg > 0xFFFFu || step_reply_pending_) {
      st = p::CommandStatus::kBadArgument;
    } else {
      steps_remaining_ = m.arg;
      step_reply_pending_ = true;
      step_seq_ = m.seq;
      return;
    }
  } else {
    st = app_.execute(m.op);  // unknown_command for an op outside the spec
    // The host downloads again after a fault: the patch that may have caused it is gone.
    if (m.op == p::CommandOp::kClearFault && st == p::CommandStatus::kOk && engine_ != nullptr) engine_->clear();
  }
  p::CommandReply r{};
  r.op = m.op;
  r.seq = m.seq;
  r.status = st;
  r.state = app_.state();
  r.faults = app_.fault_flags();
  r.tick = app_.uptime_ticks();
  emit(r, sink, ctx);
}

void BusEndpoint::patch_fault(int detail, FrameSink sink, void* ctx) {
  const FaultBits before = app_.fault_flags();
  app_.raise_fault(p::fault_bits::kPatchInvalid);
  p::Fault fm{};
  fm.faults = app_.fault_flags();
  fm.raised = static_cast<std::uint16_t>(app_.fault_flags() & ~before);
  if (fm.raised == 0) fm.raised = p::fault_bits::kPatchInvalid;
  fm.state = app_.state();
  fm.detail = detail < 0 || detail > 254 ? std::uint8_t{255} : static_cast<std::uint8_t>(detail);
  fm.tick = static_cast<std::uint16_t>(app_.uptime_ticks());
  emit(fm, sink, ctx);
  last_faults_ = app_.fault_flags();  // reported: on_tick must not send it again
}

void BusEndpoint::on_patch(FrameSink sink, void* ctx) {
  if (engine_ == nullptr) {
    ++counters_.rx_ignored;
    return;
  }
  const float gain = app_.registers().f32<p::Register::kDampingGain>();
  const PatchLoadResult r = load_patch_download(download_, *engine_, kCapabilities, gain);
  if (!r.ok) patch_fault(r.index, sink, ctx);
}

void BusEndpoint::on_ring(const p::RingUpdate& m, FrameSink sink, void* ctx) {
  // Stale ring of a patch the board no longer runs (it crossed a hand-off): not an error.
  if (engine_ == nullptr || !engine_->has_patch() || m.patch_id != engine_->meta().patch_id) return;
  float d[p::kMaxStreamNodes][3];
  for (std::size_t k = 0; k < m.count && k < p::kMaxStreamNodes; ++k) {
    const std::array<float, 3> v = p::unpack_node_delta(m.nodes[k], m.scale);
    for (int c = 0; c < 3; ++c) d[k][c] = v[static_cast<std::size_t>(c)];
  }
  if (!engine_->set_ring(m.first_node, m.count, d)) patch_fault(m.first_node + m.count - 1, sink, ctx);
}

bool BusEndpoint::due(std::uint32_t rate, std::uint32_t phase) const {
  if (rate == 0) return false;
  std::uint32_t period = (build_.tick_rate_hz + rate / 2u) / rate;
  if (period == 0) period = 1;
  // Each stream has its own phase in the period, so the 1 kHz streams do not all land on one tick (a CAN
  // controller's Tx FIFO holds three frames).
  return app_.uptime_ticks() % period == phase % period;
}

void BusEndpoint::patch_state(FrameSink sink, void* ctx) {
  const int n = engine_->meta().board_nodes;
  std::uint32_t per = app_.registers().u32<p::Register::kNodesPerUpdate>();
  if (per == 0 || per > static_cast<std::uint32_t>(n)) per = static_cast<std::uint32_t>(n);
  // Round-robin when the profile streams fewer nodes per update than the patch has.
  const std::uint32_t start = per < static_cast<std::uint32_t>(n) ? (patch_updates_ * per) % static_cast<std::uint32_t>(n) : 0u;
  std::uint32_t done = 0;
  while (done < per) {
    const std::uint32_t first = (start + done) % static_cast<std::uint32_t>(n);
    std::uint32_t count = per - done;
    if (count > p::kMaxStreamNodes) count = p::kMaxStreamNodes;
    if (first + count > static_cast<std::uint32_t>(n)) count = static_cast<std::uint32_t>(n) - first;  // slices are consecutive
    std::array<float, 3> d[p::kMaxStreamNodes];
    for (std::uint32_t k = 0; k < count; ++k) {
      const core::Vec3<float> v = engine_->displacement(static_cast<int>(first + k));
      d[k] = {v.x, v.y, v.z};
    }
    p::PatchState ps{};
    ps.patch_id = engine_->meta().patch_id;
    ps.seq = patch_seq_;
    ps.tick = static_cast<std::uint16_t>(app_.uptime_ticks());
    ps.first_node = static_cast<std::uint8_t>(first);
    ps.count = static_cast<std::uint8_t>(count);
    ps.scale = p::pack_node_deltas(std::span<const std::array<float, 3>>(d, count),
                                   std::span<p::NodeDelta>(ps.nodes.data(), count));
    emit(ps, sink, ctx);
    done += count;
  }
  patch_seq_ = static_cast<std::uint8_t>(patch_seq_ + 1u);
  ++patch_updates_;
}

void BusEndpoint::streams(const TickOutput& o, const ToolState& tool, FrameSink sink, void* ctx) {
  const std::uint8_t patch_id = engine_ != nullptr ? engine_->meta().patch_id : std::uint8_t{0};
  const std::uint32_t tick = app_.uptime_ticks();
  std::uint8_t flags = 0;
  if (o.state == State::kInContact || o.face >= 0) flags = static_cast<std::uint8_t>(flags | p::tool_flags::kInContact);
  if (o.cutting) flags = static_cast<std::uint8_t>(flags | p::tool_flags::kCutting);

  // Contact events in the order they happened inside the tick.
  constexpr std::uint8_t kBits[4] = {kEventContactMade, kEventFaceChanged, kEventLeavingPatch, kEventContactLost};
  constexpr p::ContactKind kKinds[4] = {p::ContactKind::kContactMade, p::ContactKind::kFaceChanged,
                                        p::ContactKind::kLeavingPatch, p::ContactKind::kContactLost};
  for (int k = 0; k < 4; ++k) {
    if ((o.contact_events & kBits[k]) == 0) continue;
    const bool no_face = kBits[k] == kEventLeavingPatch || kBits[k] == kEventContactLost;
    emit(p::ContactEvent{kKinds[k], 0, patch_id,
                         no_face || o.face < 0 ? std::uint8_t{255} : static_cast<std::uint8_t>(o.face), tick},
         sink, ctx);
  }
  if constexpr (kFeatureCutting) {
    auto cut = [&](p::CutKind kind) {
      p::CutEvent c{};
      c.kind = kind;
      c.patch_id = patch_id;
      c.face = o.face < 0 ? std::uint8_t{255} : static_cast<std::uint8_t>(o.face);
      c.flags = flags;
      c.tick = static_cast<std::uint16_t>(tick);
      c.point = {o.contact_point.x, o.contact_point.y, o.contact_point.z};
      // The force the threshold was compared with (as the emulator reports it), not the scaled feedback.
      c.force = o.cut_force_n;
      emit(c, sink, ctx);
    };
    // [0112]: the threshold crossing and the start of the cut happen on the same tick.
    if (o.cut_event) {
      cut(p::CutKind::kThresholdCrossed);
      cut(p::CutKind::kCutStart);
    }
    if (o.cutting && !o.cut_event && (o.contact_events & kEventFaceChanged) != 0) cut(p::CutKind::kFaceTransition);
    if (o.cut_stop) cut(p::CutKind::kCutStop);
  }
  const RegisterFile& regs = app_.registers();
  if (due(regs.u32<p::Register::kToolStateRate>(), 0)) {
    p::ToolState ts{};
    ts.flags = flags;
    ts.tick = tick;
    ts.point = {tool.point.x, tool.point.y, tool.point.z};
    ts.axis = {tool.axis.x, tool.axis.y, tool.axis.z};
    emit(ts, sink, ctx);
  }
  if (due(regs.u32<p::Register::kForceReportRate>(), 3)) {
    p::ForceReport fr{};
    fr.flags = flags;
    fr.tick = static_cast<std::uint16_t>(tick);
    // What the motors are commanded (the hand feels) and, beside it, what the technique asked for.
    fr.force = {o.force.x, o.force.y, o.force.z};
    fr.normal = commanded_normal(o.force, o.requested, o.normal_n);
    fr.requested = {o.requested.x, o.requested.y, o.requested.z};
    fr.requested_normal = o.normal_n;
    emit(fr, sink, ctx);
  }
  if (engine_ != nullptr && engine_->has_patch() && due(regs.u32<p::Register::kPatchStateRate>(), 5)) {
    patch_state(sink, ctx);
  }
}

void BusEndpoint::on_tick(const TickOutput& o, const ToolState& tool, FrameSink sink, void* ctx) {
  streams(o, tool, sink, ctx);
  const FaultBits faults = app_.fault_flags();
  const bool raised = (faults & ~last_faults_) != 0;
  if (o.heartbeat_due) {
    p::HeartbeatBoard hb{};
    hb.state = o.heartbeat.state;
    hb.seq = o.heartbeat.sequence;
    hb.faults = faults;
    hb.uptime = app_.uptime_ms();
    hb.rx_frames = static_cast<std::uint16_t>(counters_.rx_frames);
    hb.tx_frames = static_cast<std::uint16_t>(counters_.tx_frames);
    hb.rx_errors = static_cast<std::uint16_t>(counters_.rx_errors);
    hb.tx_dropped = static_cast<std::uint16_t>(counters_.tx_dropped);
    emit(hb, sink, ctx);
  }
  // At once when raised (a watchdog expiry too), and with each heartbeat while the board sits in `fault`.
  if (raised || (o.heartbeat_due && o.state == State::kFault && faults != 0)) {
    p::Fault fm{};
    fm.faults = faults;
    fm.raised = static_cast<std::uint16_t>(faults & ~last_faults_);
    fm.state = o.state;
    fm.detail = 255;
    fm.tick = static_cast<std::uint16_t>(app_.uptime_ticks());
    emit(fm, sink, ctx);
  }
  last_faults_ = faults;
  if (steps_remaining_ > 0) {
    --steps_remaining_;
    if (steps_remaining_ == 0 && step_reply_pending_) {
      step_reply_pending_ = false;
      p::CommandReply r{};
      r.op = p::CommandOp::kStep;
      r.seq = step_seq_;
      r.status = p::CommandStatus::kOk;
      r.state = app_.state();
      r.faults = faults;
      r.tick = app_.uptime_ticks();
      emit(r, sink, ctx);
    }
  }
}

}  // namespace hapticsim::fw
