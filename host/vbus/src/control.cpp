#include "vbus/control.hpp"

#include <charconv>
#include <cstdio>
#include <map>

namespace hapticsim::vbus {

namespace sc = transport::socketcand;
using transport::CanFrame;

namespace {

// key=value arguments of one command; remembers which were used so unknown keys are reported.
class Args {
 public:
  Args(const sc::Tokens& t, std::size_t first) {
    for (std::size_t i = first; i < t.count; ++i) {
      const std::string_view tok = t[i];
      const auto eq = tok.find('=');
      if (eq == std::string_view::npos) {
        flags_.push_back(tok);
      } else {
        kv_.emplace_back(tok.substr(0, eq), tok.substr(eq + 1));
      }
    }
  }
  const std::string_view* get(std::string_view key) const {
    for (const auto& [k, v] : kv_) {
      if (k == key) return &v;
    }
    return nullptr;
  }
  bool has_flag(std::string_view f) const {
    for (const auto& x : flags_) {
      if (x == f) return true;
    }
    return false;
  }
  // First key not in `known` (comma separated), or an empty view.
  std::string_view unknown(std::string_view known) const {
    for (const auto& [k, v] : kv_) {
      bool ok = false;
      std::size_t b = 0;
      while (b <= known.size()) {
        std::size_t e = known.find(',', b);
        if (e == std::string_view::npos) e = known.size();
        if (known.substr(b, e - b) == k) ok = true;
        b = e + 1;
      }
      if (!ok) return k;
    }
    return {};
  }
  const std::vector<std::string_view>& flags() const { return flags_; }

 private:
  std::vector<std::pair<std::string_view, std::string_view>> kv_;
  std::vector<std::string_view> flags_;
};

struct Reply {
  std::string& out;
  bool done = false;
  void error(std::string_view what, std::string_view key, std::string_view value, std::string_view expected) {
    out += "< error ";
    out.append(what);
    if (!key.empty()) {
      out += ": key '";
      out.append(key);
      out += "' value '";
      out.append(value);
      out += "'";
    }
    out += ": expected ";
    out.append(expected);
    out += " >";
    done = true;
  }
  void ok() {
    out += "< ok >";
    done = true;
  }
};

bool to_double(std::string_view s, double& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc{} && r.ptr == s.data() + s.size();
}

bool to_int(std::string_view s, std::int64_t& v) {
  std::uint64_t u = 0;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    if (!sc::parse_hex(s, u)) return false;
  } else if (!sc::parse_dec(s, u)) {
    return false;
  }
  if (u > static_cast<std::uint64_t>(INT64_MAX)) return false;
  v = static_cast<std::int64_t>(u);
  return true;
}

// Optional argument helpers: return false after writing an error when present but bad.
bool opt_prob(Reply& r, const Args& a, std::string_view what, std::string_view key, double& out) {
  if (const auto* v = a.get(key)) {
    double d = 0;
    if (!to_double(*v, d) || !(d >= 0.0 && d <= 1.0)) {
      r.error(what, key, *v, "a probability 0..1");
      return false;
    }
    out = d;
  }
  return true;
}

bool opt_int(Reply& r, const Args& a, std::string_view what, std::string_view key, std::int64_t lo, std::int64_t hi,
             std::int64_t& out) {
  if (const auto* v = a.get(key)) {
    std::int64_t x = 0;
    if (!to_int(*v, x) || x < lo || x > hi) {
      r.error(what, key, *v, "an integer " + std::to_string(lo) + ".." + std::to_string(hi) + " (decimal or 0x hex)");
      return false;
    }
    out = x;
  }
  return true;
}

bool opt_bool(Reply& r, const Args& a, std::string_view what, std::string_view key, bool& out) {
  if (const auto* v = a.get(key)) {
    if (*v != "0" && *v != "1") {
      r.error(what, key, *v, "0 or 1");
      return false;
    }
    out = *v == "1";
  }
  return true;
}

bool check_keys(Reply& r, const Args& a, std::string_view what, std::string_view known) {
  const std::string_view k = a.unknown(known);
  if (k.empty()) return true;
  r.error(what, k, *a.get(k), std::string("one of the keys ") + std::string(known));
  return false;
}

// node=N or port=P: the node addressed by a command.
bool node_arg(Reply& r, const Args& a, const BusChannel& ch, std::string_view what, NodeId& out) {
  std::int64_t node = -1;
  std::int64_t port = -1;
  if (!opt_int(r, a, what, "node", 1, UINT32_MAX, node) || !opt_int(r, a, what, "port", 1, 65535, port)) return false;
  if (node < 0 && port < 0) {
    r.error(what, "", "", "node=N or port=P (see vbus_nodes)");
    return false;
  }
  if (port >= 0) {
    out = ch.node_by_port(static_cast<std::uint16_t>(port));
    if (out == 0) {
      r.error(what, "port", std::to_string(port), "the TCP port of a client that opened " + ch.name());
      return false;
    }
    return true;
  }
  out = static_cast<NodeId>(node);
  for (const NodeInfo& n : ch.nodes()) {
    if (n.id == out) return true;
  }
  r.error(what, "node", std::to_string(node), "a node of " + ch.name() + " (see vbus_nodes)");
  return false;
}

void append_kv(std::string& out, std::string_view key, std::uint64_t v) {
  out.push_back(' ');
  out.append(key);
  out.push_back('=');
  out += std::to_string(v);
}

void append_id(std::string& out, std::uint32_t key) {
  char buf[16];
  if ((key & 0x80000000u) != 0) {
    std::snprintf(buf, sizeof buf, "%08X", key & 0x1FFFFFFFu);
  } else {
    std::snprintf(buf, sizeof buf, "%03X", key);
  }
  out += buf;
}

void fault_command(Reply& r, BusChannel& ch, const sc::Tokens& t, std::int64_t now) {
  const std::string_view kind = t[2];
  const Args a(t, 3);
  FaultSet& f = ch.faults();
  const std::string what = "vbus_fault " + std::string(kind);
  if (kind == "drop") {
    if (check_keys(r, a, what, "p") && opt_prob(r, a, what, "p", f.drop_p)) r.ok();
  } else if (kind == "corrupt") {
    if (check_keys(r, a, what, "p,retransmit") && opt_prob(r, a, what, "p", f.corrupt_p) &&
        opt_bool(r, a, what, "retransmit", f.corrupt_retransmit)) {
      r.ok();
    }
  } else if (kind == "duplicate") {
    if (check_keys(r, a, what, "p") && opt_prob(r, a, what, "p", f.duplicate_p)) r.ok();
  } else if (kind == "delay") {
    std::int64_t us = f.delay_ns / 1000;
    std::int64_t jitter = f.jitter_ns / 1000;
    if (check_keys(r, a, what, "us,jitter_us") && opt_int(r, a, what, "us", 0, 10'000'000, us) &&
        opt_int(r, a, what, "jitter_us", 0, 10'000'000, jitter)) {
      f.delay_ns = us * 1000;
      f.jitter_ns = jitter * 1000;
      r.ok();
    }
  } else if (kind == "reorder") {
    std::int64_t hold = f.reorder_hold_ns / 1000;
    if (check_keys(r, a, what, "p,hold_us") && opt_prob(r, a, what, "p", f.reorder_p) &&
        opt_int(r, a, what, "hold_us", 1, 10'000'000, hold)) {
      f.reorder_hold_ns = hold * 1000;
      r.ok();
    }
  } else if (kind == "filter") {
    std::int64_t id = f.filter.id;
    std::int64_t mask = f.filter.mask;
    if (check_keys(r, a, what, "id,mask") && opt_int(r, a, what, "id", 0, 0x1FFFFFFF, id) &&
        opt_int(r, a, what, "mask", 0, 0x1FFFFFFF, mask)) {
      f.filter = IdFilter{static_cast<std::uint32_t>(id), static_cast<std::uint32_t>(mask)};
      r.ok();
    }
  } else if (kind == "cut" || kind == "uncut") {
    NodeId n = 0;
    if (check_keys(r, a, what, "node,port") && node_arg(r, a, ch, what, n)) {
      ch.set_cut(n, kind == "cut");
      r.ok();
    }
  } else if (kind == "babble") {
    if (a.has_flag("off")) {
      Babble b = f.babble;
      b.on = false;
      ch.set_babble(b, now);
      r.ok();
      return;
    }
    std::int64_t id = -1;
    std::int64_t len = 8;
    std::int64_t period_us = 0;
    bool ext = false;
    bool fd = false;
    bool brs = false;
    if (!check_keys(r, a, what, "id,len,ext,fd,brs,period_us,data") ||
        !opt_int(r, a, what, "id", 0, 0x1FFFFFFF, id) || !opt_int(r, a, what, "len", 0, 64, len) ||
        !opt_int(r, a, what, "period_us", 0, 10'000'000, period_us) || !opt_bool(r, a, what, "ext", ext) ||
        !opt_bool(r, a, what, "fd", fd) || !opt_bool(r, a, what, "brs", brs)) {
      return;
    }
    if (id < 0) {
      r.error(what, "", "", "id=IDENTIFIER (the babbling node's priority), or 'off'");
      return;
    }
    Babble b;
    b.on = true;
    b.period_ns = period_us * 1000;
    b.frame.id = static_cast<std::uint32_t>(id);
    b.frame.len = static_cast<std::uint8_t>(len);
    b.frame.flags = static_cast<std::uint8_t>((ext ? transport::kFlagExtended : 0) | (fd ? transport::kFlagFd : 0) |
                                              (brs ? transport::kFlagBrs : 0));
    for (std::size_t i = 0; i < b.frame.len; ++i) b.frame.data[i] = 0xA5;
    if (const auto* d = a.get("data")) {
      std::uint64_t byte = 0;
      if (d->size() != 2 * static_cast<std::size_t>(len)) {
        r.error(what, "data", *d, "exactly len bytes as contiguous hex");
        return;
      }
      for (std::size_t i = 0; i < b.frame.len; ++i) {
        if (!sc::parse_hex(d->substr(2 * i, 2), byte)) {
          r.error(what, "data", *d, "contiguous hex");
          return;
        }
        b.frame.data[i] = static_cast<std::uint8_t>(byte);
      }
    }
    if (const auto problem = transport::frame_problem(b.frame); !problem.empty()) {
      r.error(what, "id/len/flags", std::to_string(id), std::string("a valid frame (") + std::string(problem) + ")");
      return;
    }
    if (ch.timing().nominal_bps == 0 && b.period_ns == 0) {
      r.error(what, "period_us", "0", "a period > 0 on an ideal (bitrate 0) bus, where frames take no time");
      return;
    }
    ch.set_babble(b, now);
    r.ok();
  } else if (kind == "clear") {
    for (const NodeInfo& n : ch.nodes()) ch.set_cut(n.id, false);
    ch.set_babble(Babble{}, now);
    f = FaultSet{};
    r.ok();
  } else {
    r.error("vbus_fault", "kind", kind,
            "drop, corrupt, duplicate, delay, reorder, filter, cut, uncut, babble or clear");
  }
}

void node_command(Reply& r, BusChannel& ch, const sc::Tokens& t, std::int64_t now) {
  const Args a(t, 2);
  const std::string what = "vbus_node";
  NodeId id = 0;
  if (!check_keys(r, a, what, "node,port,tec,rec") || !node_arg(r, a, ch, what, id)) return;
  NodeInfo info;
  for (const NodeInfo& n : ch.nodes()) {
    if (n.id == id) info = n;
  }
  std::int64_t tec = info.tec;
  std::int64_t rec = info.rec;
  if (!opt_int(r, a, what, "tec", 0, 511, tec) || !opt_int(r, a, what, "rec", 0, 511, rec)) return;
  for (const std::string_view flag : a.flags()) {
    if (flag != "busoff" && flag != "recover") {
      r.error(what, "flag", flag, "busoff or recover");
      return;
    }
  }
  if (a.has_flag("recover")) {
    ch.recover(id);
  } else if (a.has_flag("busoff")) {
    ch.set_counters(id, 256, static_cast<int>(rec), now);
  } else {
    ch.set_counters(id, static_cast<int>(tec), static_cast<int>(rec), now);
  }
  r.ok();
}

void config_command(Reply& r, BusChannel& ch, const sc::Tokens& t) {
  const Args a(t, 2);
  const std::string what = "vbus_config";
  BusTiming timing = ch.timing();
  std::int64_t bitrate = timing.nominal_bps;
  std::int64_t data_bitrate = timing.data_bps;
  std::int64_t seed = -1;
  std::int64_t restart_us = 0;
  std::int64_t window_ms = ch.stats(0).window_ns / 1'000'000;
  bool auto_recover = true;
  if (!check_keys(r, a, what, "bitrate,data_bitrate,stuffing,seed,auto_recover,restart_us,window_ms") ||
      !opt_int(r, a, what, "window_ms", 1, 3'600'000, window_ms) ||
      !opt_int(r, a, what, "bitrate", 0, 1'000'000, bitrate) ||
      !opt_int(r, a, what, "data_bitrate", 1, 20'000'000, data_bitrate) || !opt_int(r, a, what, "seed", 0, INT64_MAX, seed) ||
      !opt_int(r, a, what, "restart_us", 0, 100'000'000, restart_us) || !opt_bool(r, a, what, "auto_recover", auto_recover)) {
    return;
  }
  if (const auto* v = a.get("stuffing")) {
    if (!parse_stuffing(*v, timing.stuffing)) {
      r.error(what, "stuffing", *v, "exact, worst or none");
      return;
    }
  }
  timing.nominal_bps = static_cast<std::uint32_t>(bitrate);
  timing.data_bps = static_cast<std::uint32_t>(data_bitrate);
  ch.set_timing(timing);
  ch.set_window(window_ms * 1'000'000);
  if (seed >= 0) ch.seed(static_cast<std::uint64_t>(seed));
  if (a.get("auto_recover") != nullptr || a.get("restart_us") != nullptr) ch.set_auto_recover(auto_recover, restart_us * 1000);
  r.ok();
}

}  // namespace

const char* to_string(Stuffing s) noexcept {
  switch (s) {
    case Stuffing::kExact: return "exact";
    case Stuffing::kWorstCase: return "worst";
    case Stuffing::kNone: return "none";
  }
  return "?";
}

bool parse_stuffing(std::string_view s, Stuffing& out) noexcept {
  if (s == "exact") {
    out = Stuffing::kExact;
  } else if (s == "worst") {
    out = Stuffing::kWorstCase;
  } else if (s == "none") {
    out = Stuffing::kNone;
  } else {
    return false;
  }
  return true;
}

void execute_control(ControlContext& ctx, const sc::Tokens& t, std::string& out) {
  Reply r{out};
  const std::string_view cmd = t[0];
  if (cmd == "vbus_channels") {
    out += "< vbus_channels";
    for (const BusChannel& c : ctx.channels) {
      out.push_back(' ');
      out += c.name();
    }
    out += " >";
    return;
  }
  static constexpr std::string_view kCommands =
      "vbus_channels, vbus_stats, vbus_ids, vbus_nodes, vbus_fault, vbus_node, vbus_config, vbus_pause, vbus_resume, "
      "vbus_reset or vbus_echo";
  BusChannel* ch = nullptr;
  for (BusChannel& c : ctx.channels) {
    if (c.name() == t[1]) ch = &c;
  }
  const bool known = cmd == "vbus_stats" || cmd == "vbus_ids" || cmd == "vbus_nodes" || cmd == "vbus_fault" ||
                     cmd == "vbus_node" || cmd == "vbus_config" || cmd == "vbus_pause" || cmd == "vbus_resume" ||
                     cmd == "vbus_reset";
  if (!known) {
    r.error("control", "command", cmd, kCommands);
    return;
  }
  if (ch == nullptr) {
    std::string names;
    for (const BusChannel& c : ctx.channels) names += (names.empty() ? "" : ",") + c.name();
    r.error(std::string(cmd), "channel", t[1], "one of " + names);
    return;
  }
  if (cmd == "vbus_stats") {
    const ChannelStats s = ch->stats(ctx.now);
    out += "< vbus_stats " + ch->name();
    append_kv(out, "frames", s.frames);
    append_kv(out, "delivered", s.delivered);
    append_kv(out, "bits", s.bits);
    append_kv(out, "busy_ns", static_cast<std::uint64_t>(s.busy_ns));
    char load[48];
    std::snprintf(load, sizeof load, " load=%.9g", s.load_window);
    out += load;
    append_kv(out, "window_ns", static_cast<std::uint64_t>(s.window_ns));
    append_kv(out, "errors", s.errors);
    append_kv(out, "dropped", s.dropped);
    append_kv(out, "lost_corrupt", s.lost_corrupt);
    append_kv(out, "duplicated", s.duplicated);
    append_kv(out, "reordered", s.reordered);
    append_kv(out, "babbled", s.babbled);
    append_kv(out, "queue_drops", s.queue_drops);
    append_kv(out, "receive_drops", s.receive_drops);
    append_kv(out, "pending", s.pending);
    append_kv(out, "bitrate", ch->timing().nominal_bps);
    append_kv(out, "data_bitrate", ch->timing().data_bps);
    out += " stuffing=";
    out += to_string(ch->timing().stuffing);
    append_kv(out, "paused", ch->paused() ? 1 : 0);
    append_kv(out, "nodes", ch->nodes().size());
    out += " >";
  } else if (cmd == "vbus_ids") {
    std::map<std::uint32_t, IdStats> window;
    ch->window_by_id(ctx.now, window);
    out += "< vbus_ids " + ch->name();
    for (const auto& [key, s] : ch->id_stats()) {
      out += " id=";
      append_id(out, key);
      const auto w = window.find(key);
      const IdStats ws = w == window.end() ? IdStats{} : w->second;
      char buf[200];
      std::snprintf(buf, sizeof buf, ",frames=%llu,bits=%llu,busy_ns=%lld,errors=%llu,dropped=%llu,window_frames=%llu,load=%.9g",
                    static_cast<unsigned long long>(s.frames), static_cast<unsigned long long>(s.bits),
                    static_cast<long long>(s.busy_ns), static_cast<unsigned long long>(s.errors),
                    static_cast<unsigned long long>(s.dropped), static_cast<unsigned long long>(ws.frames),
                    static_cast<double>(ws.busy_ns) / 1e9);
      out += buf;
    }
    out += " >";
  } else if (cmd == "vbus_nodes") {
    out += "< vbus_nodes " + ch->name();
    for (const NodeInfo& n : ch->nodes()) {
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    " node=%u,port=%u,state=%s,tec=%d,rec=%d,cut=%d,pending=%zu,sent=%llu,tx_errors=%llu,"
                    "queue_drops=%llu,busoff_count=%llu,rx_drops=%llu",
                    n.id, static_cast<unsigned>(n.port), to_string(n.state), n.tec, n.rec, n.cut ? 1 : 0, n.pending,
                    static_cast<unsigned long long>(n.sent), static_cast<unsigned long long>(n.tx_errors),
                    static_cast<unsigned long long>(n.queue_drops), static_cast<unsigned long long>(n.busoff_count),
                    static_cast<unsigned long long>(n.rx_drops));
      out += buf;
    }
    out += " >";
  } else if (cmd == "vbus_fault") {
    fault_command(r, *ch, t, ctx.now);
  } else if (cmd == "vbus_node") {
    node_command(r, *ch, t, ctx.now);
  } else if (cmd == "vbus_config") {
    config_command(r, *ch, t);
  } else if (cmd == "vbus_pause") {
    ch->pause();
    r.ok();
  } else if (cmd == "vbus_resume") {
    ch->resume(ctx.now);
    r.ok();
  } else if (cmd == "vbus_reset") {
    ch->reset_stats();
    r.ok();
  }
}

}  // namespace hapticsim::vbus
