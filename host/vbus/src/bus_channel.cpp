#include "vbus/bus_channel.hpp"

#include <algorithm>

namespace hapticsim::vbus {

using transport::CanFrame;

namespace {
constexpr std::uint32_t kSuspendBits = 8;           // error-passive transmitter: suspend transmission
constexpr std::uint32_t kRecoveryBits = 128 * 11;   // bus-off recovery: 128 sequences of 11 recessive bits
constexpr std::size_t kOutgoingCapacity = 1 << 16;
constexpr std::size_t kWindowCapacity = 1 << 17;
constexpr int kMaxCounter = 511;
constexpr std::int64_t kMaxBabbleLag = 20'000'000;  // ns
constexpr int kMaxStepsPerAdvance = 2048;
}  // namespace

const char* to_string(NodeState s) noexcept {
  switch (s) {
    case NodeState::kErrorActive: return "active";
    case NodeState::kErrorPassive: return "passive";
    case NodeState::kBusOff: return "busoff";
  }
  return "?";
}

BusChannel::BusChannel(std::string name, Options options)
    : name_(std::move(name)), opt_(options), rng_(options.seed), outgoing_(kOutgoingCapacity), window_(kWindowCapacity) {}

void BusChannel::set_auto_recover(bool on, std::int64_t restart_delay_ns) noexcept {
  opt_.auto_recover = on;
  opt_.restart_delay_ns = restart_delay_ns;
}

BusChannel::Node* BusChannel::find(NodeId id) noexcept {
  for (Node& n : nodes_) {
    if (n.alive && n.info.id == id) return &n;
  }
  return nullptr;
}

const BusChannel::Node* BusChannel::find(NodeId id) const noexcept {
  for (const Node& n : nodes_) {
    if (n.alive && n.info.id == id) return &n;
  }
  return nullptr;
}

void BusChannel::add_node(NodeId id, std::uint16_t port) {
  std::size_t slot = nodes_.size();
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    // Never reuse the slot of a frame still on the bus: its completion refers to the slot.
    if (!nodes_[i].alive && !(tx_.active && tx_.slot == i)) {
      slot = i;
      break;
    }
  }
  if (slot == nodes_.size()) nodes_.emplace_back();
  Node& n = nodes_[slot];
  n.info = NodeInfo{};
  n.info.id = id;
  n.info.port = port;
  if (n.queue.capacity() != opt_.queue_capacity) n.queue.reset_capacity(opt_.queue_capacity);
  n.queue.clear();
  n.ready_at = 0;
  n.busoff_until = kNever;
  n.alive = true;
}

void BusChannel::remove_node(NodeId id) {
  if (Node* n = find(id)) {
    n->alive = false;
    n->queue.clear();
  }
}

SubmitResult BusChannel::submit(NodeId id, const CanFrame& f, std::int64_t now) {
  Node* n = find(id);
  if (n == nullptr) return SubmitResult::kUnknownNode;
  if (!transport::frame_problem(f).empty()) return SubmitResult::kInvalid;
  SubmitResult r = SubmitResult::kQueued;
  if (n->info.cut) {
    r = SubmitResult::kCut;
  } else if (n->info.state == NodeState::kBusOff) {
    r = SubmitResult::kBusOff;
  } else if (!n->queue.push_back(Pending{f, now, false})) {
    r = SubmitResult::kQueueFull;
  }
  if (r != SubmitResult::kQueued) {
    ++n->info.queue_drops;
    ++stats_.queue_drops;
    return r;
  }
  start_next(now);
  return r;
}

void BusChannel::note_receive_drop(NodeId id) noexcept {
  if (Node* n = find(id)) ++n->info.rx_drops;
  ++stats_.receive_drops;
}

bool BusChannel::receives(NodeId id) const noexcept {
  const Node* n = find(id);
  return n != nullptr && !n->info.cut && n->info.state != NodeState::kBusOff;
}

void BusChannel::update_state(Node& n, std::int64_t now) {
  n.info.tec = std::min(n.info.tec, kMaxCounter);
  n.info.rec = std::min(n.info.rec, kMaxCounter);
  if (n.info.state == NodeState::kBusOff) return;
  if (n.info.tec > 255) {
    n.info.state = NodeState::kBusOff;
    ++n.info.busoff_count;
    n.queue.clear();
    n.busoff_until = opt_.auto_recover ? now + bit_ns(kRecoveryBits) + opt_.restart_delay_ns : kNever;
    return;
  }
  n.info.state = (n.info.tec >= 128 || n.info.rec >= 128) ? NodeState::kErrorPassive : NodeState::kErrorActive;
}

bool BusChannel::recover(NodeId id) {
  Node* n = find(id);
  if (n == nullptr) return false;
  n->info.state = NodeState::kErrorActive;
  n->info.tec = 0;
  n->info.rec = 0;
  n->busoff_until = kNever;
  n->ready_at = 0;
  return true;
}

bool BusChannel::set_counters(NodeId id, int tec, int rec, std::int64_t now) {
  Node* n = find(id);
  if (n == nullptr) return false;
  if (n->info.state == NodeState::kBusOff && tec <= 255) n->info.state = NodeState::kErrorActive;
  n->info.tec = std::max(tec, 0);
  n->info.rec = std::max(rec, 0);
  update_state(*n, now);
  return true;
}

bool BusChannel::set_cut(NodeId id, bool cut) {
  Node* n = find(id);
  if (n == nullptr) return false;
  n->info.cut = cut;
  if (cut) n->queue.clear();  // an unplugged controller's queue never drains onto this bus
  return true;
}

void BusChannel::resume(std::int64_t now) noexcept {
  paused_ = false;
  // Everything queued while paused is ready at this instant: it all arbitrates together.
  bus_free_at_ = std::max(bus_free_at_, now);
}

void BusChannel::reset_stats() noexcept {
  const std::int64_t window = stats_.window_ns;
  stats_ = ChannelStats{};
  stats_.window_ns = window;
  id_stats_.clear();
  window_.clear();
  for (Node& n : nodes_) {
    n.info.sent = n.info.tx_errors = n.info.queue_drops = n.info.busoff_count = n.info.rx_drops = 0;
  }
}

void BusChannel::record_window(std::int64_t end, std::int64_t busy, std::uint32_t key) {
  while (!window_.empty() && window_.front().end <= end - stats_.window_ns) window_.pop_front();
  if (window_.full()) window_.pop_front();
  window_.push_back(WindowEntry{end, busy, key});
}

bool BusChannel::start_next(std::int64_t now) {
  if (paused_ || tx_.active) return false;
  // The earliest instant any node may start; all nodes ready at that instant arbitrate.
  std::int64_t best_e = kNever;
  std::uint32_t best_key = UINT32_MAX;
  std::size_t best_slot = 0;
  bool found = false;
  const auto consider = [&](std::int64_t e, std::uint32_t key, std::size_t slot) {
    if (e < best_e || (e == best_e && key < best_key)) {
      best_e = e;
      best_key = key;
      best_slot = slot;
      found = true;
    }
  };
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_[i];
    if (!n.alive || n.info.cut || n.info.state == NodeState::kBusOff || n.queue.empty()) continue;
    const Pending& head = n.queue.front();
    consider(std::max({bus_free_at_, n.ready_at, head.submitted_ns}), arbitration_key(head.frame), i);
  }
  if (faults_.babble.on) consider(std::max(bus_free_at_, babble_next_), arbitration_key(faults_.babble.frame), kBabblerSlot);
  if (!found || best_e > now) return false;

  if (best_slot == kBabblerSlot && best_e < now - kMaxBabbleLag) {
    // The server fell behind real time (a starved CPU) while a babbler keeps the bus busy: do not simulate the
    // missed stretch frame by frame, which would only fall further behind; the babbler resumes from now.
    best_e = now;
  }
  Transmission t;
  t.active = true;
  t.slot = best_slot;
  if (best_slot == kBabblerSlot) {
    t.p = Pending{faults_.babble.frame, best_e, true};
    if (faults_.babble.period_ns > 0) babble_next_ = best_e + faults_.babble.period_ns;
  } else {
    Node& n = nodes_[best_slot];
    t.p = n.queue.front();
    if (n.info.state == NodeState::kErrorPassive && t.p.frame.fd()) t.p.frame.flags |= transport::kFlagEsi;
  }
  const std::uint32_t key = stats_key(t.p.frame);
  t.corrupt = faults_.corrupt_p > 0.0 && faults_.filter.matches(key & 0x1FFFFFFFu) && uniform() < faults_.corrupt_p;
  t.duration = t.corrupt ? corrupted_frame_duration_ns(t.p.frame, opt_.timing) : frame_duration_ns(t.p.frame, opt_.timing);
  t.end = best_e + t.duration;
  tx_ = t;
  return true;
}

void BusChannel::finish() {
  const Transmission t = tx_;
  tx_.active = false;
  bus_free_at_ = t.end;
  Node* sender = (t.slot != kBabblerSlot && nodes_[t.slot].alive) ? &nodes_[t.slot] : nullptr;
  const std::uint32_t key = stats_key(t.p.frame);
  const std::uint32_t bits = frame_bits(t.p.frame, opt_.timing.stuffing).total();
  IdStats& ids = id_stats_[key];
  stats_.busy_ns += t.duration;
  ids.busy_ns += t.duration;
  record_window(t.end, t.duration, key);

  const auto for_each_receiver = [&](auto&& fn) {
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      Node& r = nodes_[i];
      if (i == t.slot || !r.alive || r.info.cut || r.info.state == NodeState::kBusOff) continue;
      fn(r);
    }
  };

  if (t.corrupt) {
    ++stats_.errors;
    ++ids.errors;
    for_each_receiver([&](Node& r) {
      r.info.rec += 1;
      update_state(r, t.end);
    });
    if (sender != nullptr) {
      sender->info.tec += 8;
      ++sender->info.tx_errors;
      update_state(*sender, t.end);
      const bool still_queued = sender->info.state != NodeState::kBusOff && !sender->queue.empty();
      if (still_queued && !faults_.corrupt_retransmit) {
        sender->queue.pop_front();
        ++stats_.lost_corrupt;
      }
      if (sender->info.state == NodeState::kErrorPassive) sender->ready_at = t.end + bit_ns(kSuspendBits);
    } else if (t.slot == kBabblerSlot) {
      ++stats_.lost_corrupt;
    }
    return;
  }

  ++stats_.frames;
  stats_.bits += bits;
  ++ids.frames;
  ids.bits += bits;
  if (t.slot == kBabblerSlot) ++stats_.babbled;
  bool requeue_duplicate = false;
  if (sender != nullptr) {
    sender->queue.pop_front();
    sender->info.tec = std::max(sender->info.tec - 1, 0);
    ++sender->info.sent;
    update_state(*sender, t.end);
    if (sender->info.state == NodeState::kErrorPassive) sender->ready_at = t.end + bit_ns(kSuspendBits);
  }
  for_each_receiver([&](Node& r) {
    if (r.info.rec > 127) {
      r.info.rec = 119;  // ISO 11898-1: a successful reception from error passive sets REC to 119..127
    } else if (r.info.rec > 0) {
      --r.info.rec;
    }
    update_state(r, t.end);
  });

  const bool filtered = faults_.filter.matches(key & 0x1FFFFFFFu);
  const NodeId sender_id = t.slot == kBabblerSlot ? kBabblerNode : nodes_[t.slot].info.id;
  if (filtered && faults_.drop_p > 0.0 && uniform() < faults_.drop_p) {
    ++stats_.dropped;
    ++ids.dropped;
  } else {
    deliver(t.p, sender_id, t.end);
    requeue_duplicate = sender != nullptr && !t.p.duplicate && filtered && faults_.duplicate_p > 0.0 &&
                        uniform() < faults_.duplicate_p;
  }
  if (requeue_duplicate) {
    Pending copy = t.p;
    copy.duplicate = true;
    copy.submitted_ns = t.end;
    if (sender->queue.push_front(copy)) ++stats_.duplicated;
  }
}

void BusChannel::deliver(const Pending& p, NodeId sender, std::int64_t end) {
  std::int64_t due = end + faults_.delay_ns;
  if (faults_.jitter_ns > 0) due += static_cast<std::int64_t>(uniform() * static_cast<double>(faults_.jitter_ns));
  due = std::max(due, last_due_);  // delay keeps the order
  last_due_ = due;
  Scheduled s{due, Delivery{sender, p.frame}};
  s.d.frame.timestamp_ns = due;
  const std::uint32_t key = stats_key(p.frame) & 0x1FFFFFFFu;
  if (!held_valid_ && faults_.reorder_p > 0.0 && faults_.filter.matches(key) && uniform() < faults_.reorder_p) {
    held_ = s;
    held_valid_ = true;
    ++stats_.reordered;
    return;
  }
  outgoing_.push_back(s);
  if (held_valid_) {
    // The gateway forwards the held frame after the one that overtook it.
    held_.due = due;
    held_.d.frame.timestamp_ns = due;
    outgoing_.push_back(held_);
    held_valid_ = false;
  }
}

void BusChannel::release_due(std::int64_t now, std::vector<Delivery>& out) {
  if (held_valid_ && held_.due + faults_.reorder_hold_ns <= now) {
    held_.due = std::max(held_.due + faults_.reorder_hold_ns, last_due_);
    last_due_ = held_.due;
    held_.d.frame.timestamp_ns = held_.due;
    outgoing_.push_back(held_);
    held_valid_ = false;
  }
  while (!outgoing_.empty() && outgoing_.front().due <= now) {
    out.push_back(outgoing_.front().d);
    outgoing_.pop_front();
    ++stats_.delivered;
  }
}

void BusChannel::advance(std::int64_t now, std::vector<Delivery>& out) {
  // A bounded loop: even a pathological setting (e.g. babbling on an ideal bus) cannot hang the server; what is
  // left is done on the next call (the server's timer fires again at once), with socket work in between.
  for (int guard = 0; guard < kMaxStepsPerAdvance; ++guard) {
    for (Node& n : nodes_) {
      if (n.alive && n.info.state == NodeState::kBusOff && n.busoff_until <= now) {
        const std::int64_t at = n.busoff_until;
        recover(n.info.id);
        n.ready_at = at;
      }
    }
    bool progress = false;
    if (tx_.active && tx_.end <= now) {
      finish();
      progress = true;
    }
    if (!tx_.active && start_next(now)) progress = true;
    if (!progress) break;
  }
  release_due(now, out);
}

std::int64_t BusChannel::next_event_ns() const noexcept {
  std::int64_t t = kNever;
  if (tx_.active) {
    t = tx_.end;
  } else if (!paused_) {
    for (const Node& n : nodes_) {
      if (!n.alive || n.info.cut || n.info.state == NodeState::kBusOff || n.queue.empty()) continue;
      t = std::min(t, std::max({bus_free_at_, n.ready_at, n.queue.front().submitted_ns}));
    }
    if (faults_.babble.on) t = std::min(t, std::max(bus_free_at_, babble_next_));
  }
  if (!outgoing_.empty()) t = std::min(t, outgoing_.front().due);
  if (held_valid_) t = std::min(t, held_.due + faults_.reorder_hold_ns);
  for (const Node& n : nodes_) {
    if (n.alive && n.info.state == NodeState::kBusOff) t = std::min(t, n.busoff_until);
  }
  return t;
}

ChannelStats BusChannel::stats(std::int64_t now) const {
  ChannelStats s = stats_;
  s.pending = 0;
  for (const Node& n : nodes_) {
    if (n.alive) s.pending += n.queue.size();
  }
  std::int64_t busy = 0;
  for (std::size_t i = 0; i < window_.size(); ++i) {
    if (window_[i].end > now - s.window_ns && window_[i].end <= now) busy += window_[i].busy;
  }
  s.load_window = static_cast<double>(busy) / static_cast<double>(s.window_ns);
  return s;
}

void BusChannel::window_by_id(std::int64_t now, std::map<std::uint32_t, IdStats>& out) const {
  out.clear();
  for (std::size_t i = 0; i < window_.size(); ++i) {
    const WindowEntry& e = window_[i];
    if (e.end <= now - stats_.window_ns || e.end > now) continue;
    IdStats& s = out[e.key];
    ++s.frames;
    s.busy_ns += e.busy;
  }
}

std::vector<NodeInfo> BusChannel::nodes() const {
  std::vector<NodeInfo> v;
  for (const Node& n : nodes_) {
    if (!n.alive) continue;
    NodeInfo i = n.info;
    i.pending = n.queue.size();
    v.push_back(i);
  }
  return v;
}

NodeId BusChannel::node_by_port(std::uint16_t port) const noexcept {
  for (const Node& n : nodes_) {
    if (n.alive && n.info.port == port) return n.info.id;
  }
  return 0;
}

}  // namespace hapticsim::vbus
