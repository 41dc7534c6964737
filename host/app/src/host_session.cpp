#include "hapticsim/app/host_session.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <type_traits>

#include "core/line_triangle.hpp"
#include "core/spring_force.hpp"
#include "hapticsim/app/contact_finder.hpp"
#include "hapticsim/dds/state_publisher.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/spring_system.hpp"
#include "protocol/node_stream.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/transport.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;
namespace ht = hapticsim::transport;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Modelled bus time of one frame (protocol/README.md "Profiles and bus budget", worst-case stuffing):
// classic 47 + 8n + floor((34 + 8n - 1) / 4) bits at 1 Mbit/s; FD 33 us at the nominal rate plus the
// data phase (8n + CRC and stuff bits) at 5 Mbit/s.
double frame_bus_time(std::size_t len, bool fd) {
  const double n = static_cast<double>(len);
  if (!fd) return (47.0 + 8.0 * n + std::floor((34.0 + 8.0 * n - 1.0) / 4.0)) * 1e-6;
  const double data_bits = 8.0 * n * 1.2 + (n > 16 ? 26.0 : 22.0) + 12.0;
  return 33e-6 + data_bits / 5e6;
}

hapticsim_dds_Vec3f v3f(double x, double y, double z) {
  return {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
}

}  // namespace

struct ObjectPhysics {
  physics::SpringSystem sys;
  std::unique_ptr<physics::Propagator> prop;
};

struct HostSession::Impl {
  mesh::Scene scene;
  Options opt;
  ht::Transport& bus;
  dds::StatePublisher* dds;
  Requirements req;
  std::string enabled;
  hp::Profile profile;
  // unique_ptr: a Propagator keeps a reference to its SpringSystem, which must not move.
  std::vector<std::unique_ptr<ObjectPhysics>> objects;
  std::string refusal;  // set while decoding (noexcept visitor), thrown by the run loop
  PatchBuilder builder;
  hp::Reassembler<4, hp::PatchDownload::kMaxSize> rx;
  std::uint8_t tid_download = 0, tid_other = 0;
  RunStats st;
  Clock::time_point t0;

  // device state
  bool identified = false;
  hp::Identity identity{};
  double last_identity_request = -1e9;
  double last_board_frame = 0;
  double last_heartbeat = -1e9;
  std::uint8_t hb_seq = 0;
  std::uint16_t board_faults = 0;
  hp::BoardState board_state = hp::BoardState::kBoot;
  bool link_was_ready = false;
  double rehandshake_at = -1;

  // tool and patch
  mesh::Vec3d tool_point{}, tool_axis{0, 0, 1};
  bool tool_in_contact = false;
  bool have_patch = false;
  BuiltPatch patch;
  std::size_t patch_object = 0;
  std::vector<mesh::Vec3d> ring_base;      // absolute ring positions at download
  std::vector<physics::Vec3d> displaced;   // absolute positions of the board nodes from the stream
  std::vector<std::uint32_t> displaced_ids;
  std::uint8_t next_patch_id = 1;
  std::uint8_t ring_seq = 0;
  double last_ring_sent = -1e9;
  std::int64_t last_state_frame_ns = 0;
  // hand-off force step: the force before the new patch, measured at the first report after it runs
  bool handoff_pending = false;
  std::uint8_t handoff_patch = 0;
  bool handoff_running = false;
  double force_before = 0;
  double last_force[3] = {0, 0, 0};
  double last_dds_positions = -1e9, last_dds_status = -1e9, last_progress = 0, last_dds_tool = -1e9;
  std::string last_error_logged;

  Impl(mesh::Scene s, Options o, ht::Transport& b, dds::StatePublisher* d)
      : scene(std::move(s)), opt(std::move(o)), bus(b), dds(d),
        profile(opt.profile == "classic" ? hp::Profile::kClassic : hp::Profile::kFd), rx(profile, 50000) {}

  double now() const { return seconds_since(t0); }

  void log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }

  void build_physics() {
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      const auto& ob = scene.objects[i];
      const auto& mat = ob.material;
      physics::Material pm;
      pm.node_mass = mat.node_mass;
      pm.edge_ks = mat.ks;
      pm.edge_kd = mat.kd;
      pm.home_ks = mat.home_ks;
      pm.home_kd = mat.home_kd;
      pm.rest_ratio = mat.kr;
      auto op = std::make_unique<ObjectPhysics>();
      try {
        op->sys = physics::build_spring_system(ob.mesh.home, ob.mesh.face_nodes, pm, {}, scene.file + ": object " + ob.name);
        physics::PropagationConfig pc;
        pc.integrator = static_cast<physics::Integrator>(static_cast<int>(scene.solver.integrator));
        pc.dt = scene.solver.dt;
        pc.substeps = static_cast<int>(scene.solver.substeps);
        // Nodes whose step moves less than 0.1 um stop ([0060]); the wavefront then stays near the tool.
        pc.groups[0].min_displacement = 1e-7;
        op->prop = std::make_unique<physics::Propagator>(op->sys, pc);
      } catch (const std::exception& e) {
        throw SessionError(scene.file + ": object[" + std::to_string(i) + "] '" + ob.name + "': " + e.what());
      }
      objects.push_back(std::move(op));
    }
  }

  // ---- sending ----
  template <typename Msg>
  bool send(const Msg& m, std::uint8_t& tid) {
    bool ok = true;
    const auto r = hp::send(m, profile, tid, [&](const hp::Frame& f) {
      ht::CanFrame c{};
      c.id = f.id;
      c.len = f.len;
      c.flags = f.fd ? static_cast<std::uint8_t>(ht::kFlagFd | ht::kFlagBrs) : std::uint8_t{0};
      for (std::size_t i = 0; i < f.len; ++i) c.data[i] = f.data[i];
      const ht::Status s = bus.send(c);
      if (s != ht::Status::kOk) {
        ok = false;
        return;
      }
      ++st.frames_tx;
      st.bytes_tx += f.len;
      st.bus_time_s += frame_bus_time(f.len, f.fd);
    });
    if (r.error != hp::Error::kOk) {
      log(std::string("encode of message 0x") + std::to_string(Msg::kId) + " failed");
      return false;
    }
    return ok;
  }

  void send_identity_request() {
    hp::IdentityRequest q{};
    q.version_major = hp::kProtocolVersionMajor;
    q.version_minor = hp::kProtocolVersionMinor;
    send(q, tid_other);
    last_identity_request = now();
  }

  void send_heartbeat(hp::HostState s) {
    hp::HeartbeatHost h{};
    h.state = s;
    h.seq = hb_seq++;
    h.faults = board_faults;
    h.uptime = static_cast<std::uint32_t>(now() * 1000.0);
    h.rx_frames = static_cast<std::uint16_t>(st.frames_rx & 0xFFFF);
    h.tx_frames = static_cast<std::uint16_t>(st.frames_tx & 0xFFFF);
    h.rx_errors = static_cast<std::uint16_t>(st.decode_errors & 0xFFFF);
    send(h, tid_other);
    last_heartbeat = now();
  }

  // ---- patch ----
  void sync_mesh_positions(std::size_t o) {
    auto& m = scene.objects[o].mesh;
    const auto& p = objects[o]->sys.position;
    for (std::size_t i = 0; i < m.node_count(); ++i) m.position[i] = p[i];
  }

  void download(std::size_t object, mesh::Index face, bool handoff) {
    sync_mesh_positions(object);
    PatchSpec spec;
    spec.patch_id = next_patch_id;
    spec.features = req.features;
    const auto& mat = scene.objects[object].material;
    if (req.cutting && mat.cut_force_threshold > 0) spec.cut_threshold = mat.cut_force_threshold;
    else spec.features = static_cast<std::uint16_t>(spec.features & ~hp::feature_bits::kCutting);
    if (req.friction && mat.friction > 0) spec.friction = mat.friction;
    else spec.features = static_cast<std::uint16_t>(spec.features & ~hp::feature_bits::kFriction);
    BuiltPatch bp;
    try {
      bp = builder.build(scene.objects[object].mesh, face, spec);
    } catch (const PatchError& e) {
      if (last_error_logged != e.what()) log(std::string("patch not sent: ") + e.what());
      last_error_logged = e.what();
      return;
    }
    if (!send(bp.msg, tid_download)) {
      log("patch download refused by the transport (link down); retrying on the next tool sample");
      return;
    }
    if (have_patch && objects[patch_object]->prop) objects[patch_object]->prop->release();
    patch = std::move(bp);
    patch_object = object;
    ring_base.clear();
    for (const auto v : patch.ring_nodes) ring_base.push_back(scene.objects[object].mesh.position[v]);
    displaced_ids.assign(patch.board_nodes.begin(), patch.board_nodes.end());
    displaced.resize(displaced_ids.size());
    for (std::size_t k = 0; k < displaced_ids.size(); ++k) displaced[k] = objects[object]->sys.position[displaced_ids[k]];
    have_patch = true;
    ++st.downloads;
    if (handoff) {
      ++st.handoffs;
      handoff_pending = true;
      handoff_running = false;
      handoff_patch = next_patch_id;
      force_before = std::sqrt(last_force[0] * last_force[0] + last_force[1] * last_force[1] + last_force[2] * last_force[2]);
    }
    next_patch_id = static_cast<std::uint8_t>(next_patch_id == 255 ? 1 : next_patch_id + 1);
  }

  mesh::Index nearest_patch_face_node_shared(mesh::Index f) const {
    // How many nodes face f shares with the patch's contact face.
    const auto& m = scene.objects[patch_object].mesh;
    const auto& c = m.face_nodes[patch.faces.empty() ? 0 : patch.faces[0]];
    mesh::Index shared = 0;
    for (const auto v : m.face_nodes[f]) shared += (v == c[0] || v == c[1] || v == c[2]) ? 1u : 0u;
    return shared;
  }

  void on_tool(const hp::ToolState& ts, std::int64_t frame_ns) {
    ++st.tool_states;
    const double t = now();
    if (st.tool_states == 1) {
      st.first_tick = ts.tick;
      st.first_tick_wall = t;
    }
    st.last_tick = ts.tick;
    st.last_tick_wall = t;
    (void)frame_ns;
    tool_point = {ts.point[0], ts.point[1], ts.point[2]};
    tool_axis = {ts.axis[0], ts.axis[1], ts.axis[2]};
    tool_in_contact = (ts.flags & hp::tool_flags::kInContact) != 0;
    if (!req.contact || !identified || scene.objects.empty()) return;
    if (!have_patch) {
      // Method 500 while free: line test along the tool axis; download when a face is close ahead.
      const ContactHit h = find_contact(scene.objects, tool_point, tool_axis, opt.approach, 0.02);
      if (h.hit) download(h.object, h.face, false);
    } else if (tool_in_contact) {
      // Hand-off ahead of the patch edge: once the face under the tool shares no node with the patch's
      // contact face, the tool is one face away from the ring; send the patch centred there now so the
      // board switches (double-buffered, at a tick boundary) before it reaches the edge.
      const ContactHit h = find_contact(scene.objects, tool_point, tool_axis, 0.03, 0.03);
      if (h.hit && h.object == patch_object && h.face != patch.faces[0] && nearest_patch_face_node_shared(h.face) == 0) {
        download(h.object, h.face, true);
      }
    } else {
      // Free again over a patch: move it when the tool is over another face far from it.
      const ContactHit h = find_contact(scene.objects, tool_point, tool_axis, opt.approach, 0.02);
      if (h.hit && (h.object != patch_object || (h.face != patch.faces[0] && nearest_patch_face_node_shared(h.face) == 0))) {
        download(h.object, h.face, false);
      }
    }
    if (dds != nullptr && t - last_dds_tool >= 0.01) {
      last_dds_tool = t;
      hapticsim_dds_ToolState s{};
      s.tool_id = ts.tool;
      s.sim_time_ns = static_cast<std::uint64_t>(t * 1e9);
      s.point = v3f(ts.point[0], ts.point[1], ts.point[2]);
      s.axis = v3f(ts.axis[0], ts.axis[1], ts.axis[2]);
      s.jaw = ts.jaw;
      s.in_contact = tool_in_contact;
      s.contact_face = have_patch ? static_cast<std::int32_t>(patch.faces[0]) : -1;
      dds->publish_tool(s);
    }
  }

  void on_patch_state(const hp::PatchState& ps, std::int64_t frame_ns) {
    if (!have_patch || ps.patch_id != patch.msg.patch_id) return;  // stale: a patch before the hand-off
    if (handoff_pending && ps.patch_id == handoff_patch) handoff_running = true;
    const std::size_t n = patch.board_nodes.size();
    const auto& m = scene.objects[patch_object].mesh;
    for (std::size_t i = 0; i < ps.count; ++i) {
      const std::size_t k = ps.first_node + i;
      if (k >= n) {
        ++st.decode_errors;
        return;
      }
      const auto d = hp::unpack_node_delta(ps.nodes[i], ps.scale);
      const auto& home = m.home[patch.board_nodes[k]];
      displaced[k] = {home.x + static_cast<double>(d[0]), home.y + static_cast<double>(d[1]), home.z + static_cast<double>(d[2])};
    }
    // One update ends with the slice that holds the last node (slices arrive in order, <= 19 nodes each).
    if (ps.first_node + ps.count < n) return;
    ++st.patch_updates;
    const double t = now();
    if (st.patch_updates == 1) st.patch_first_wall = t;
    st.patch_last_wall = t;
    last_state_frame_ns = frame_ns;
    propagate_and_reply(t);
  }

  void propagate_and_reply(double t) {
    auto& op = *objects[patch_object];
    const auto p0 = Clock::now();
    // Block 310: the patch node positions are the originally displaced nodes X; then one host step of
    // loop 301 carries the displacement outward level by level (method 300, Fig. 6).
    op.prop->displace(displaced_ids, displaced);
    op.prop->step();
    st.prop_time_s += seconds_since(p0);
    ++st.propagation_steps;
    if (t - last_ring_sent < 1.0 / opt.ring_rate) return;
    last_ring_sent = t;
    send_ring();
  }

  void send_ring() {
    auto& op = *objects[patch_object];
    const std::size_t r = patch.ring_nodes.size();
    std::array<std::array<float, 3>, 19> d{};
    for (std::size_t first = 0; first < r; first += 19) {
      const std::size_t cnt = std::min<std::size_t>(19, r - first);
      for (std::size_t i = 0; i < cnt; ++i) {
        const auto& p = op.sys.position[patch.ring_nodes[first + i]];
        const auto& b = ring_base[first + i];
        d[i] = {static_cast<float>(p.x - b.x), static_cast<float>(p.y - b.y), static_cast<float>(p.z - b.z)};
      }
      hp::RingUpdate u{};
      u.patch_id = patch.msg.patch_id;
      u.seq = ring_seq;
      u.first_node = static_cast<std::uint8_t>(first);
      u.count = static_cast<std::uint8_t>(cnt);
      u.scale = hp::pack_node_deltas(std::span<const std::array<float, 3>>(d.data(), cnt),
                                     std::span<hp::NodeDelta>(u.nodes.data(), cnt));
      if (!send(u, tid_other)) return;
    }
    ++ring_seq;
    ++st.ring_updates;
    if (last_state_frame_ns > 0) {
      st.latency_ms.add(static_cast<double>(ht::wall_clock_ns() - last_state_frame_ns) * 1e-6);
    }
  }

  // Elastic net spring force on node n (edge springs and its home spring, eqs. (1)-(2) without the
  // damping term: the reference is the static force at this state).
  static physics::Vec3d static_force(const physics::SpringSystem& sys, std::uint32_t n) {
    const physics::Vec3d& x = sys.position[n];
    auto one = [&](const physics::Vec3d& other, const core::SpringParams<double>& p) {
      const double len = core::norm(other - x);
      return core::spring_force(x, other, p, len, 1.0);
    };
    physics::Vec3d f = one(sys.home[n], sys.home_params(n));
    for (std::uint32_t a = sys.adj_offset[n]; a < sys.adj_offset[n + 1]; ++a) {
      f += one(sys.position[sys.adj_node[a]], sys.spring_params(sys.adj_spring[a]));
    }
    return f;
  }

  void on_force(const hp::ForceReport& fr) {
    ++st.force_reports;
    for (int i = 0; i < 3; ++i) last_force[i] = fr.force[static_cast<std::size_t>(i)];
    const double mag = std::sqrt(last_force[0] * last_force[0] + last_force[1] * last_force[1] + last_force[2] * last_force[2]);
    if (handoff_pending && handoff_running) {
      st.handoff_step_n.add(std::abs(mag - force_before));
      handoff_pending = handoff_running = false;
    }
    if (have_patch && (fr.flags & hp::tool_flags::kInContact) != 0 && st.propagation_steps > 0) {
      // Reference from the whole mesh at the streamed state, weighted as the board weights its force
      // (blocks 650/655: the mean of the net spring forces on the contact face's three nodes, normal
      // component along the face's outward home normal). The ring the board holds lags by one ring
      // update, the rest of the mesh is the host's: the difference is the patch approximation's error.
      const auto& sys = objects[patch_object]->sys;
      const auto& m = scene.objects[patch_object].mesh;
      physics::Vec3d mean{};
      for (std::size_t k = 0; k < 3 && k < patch.board_nodes.size(); ++k) mean += static_force(sys, patch.board_nodes[k]);
      mean *= 1.0 / 3.0;
      const auto& fn = m.face_nodes[patch.faces[0]];
      const physics::Vec3d nrm = core::unit_face_normal(m.home[fn[0]], m.home[fn[1]], m.home[fn[2]]);
      const physics::Vec3d ref = nrm * core::dot(mean, nrm);
      const double dx = ref.x - last_force[0], dy = ref.y - last_force[1], dz = ref.z - last_force[2];
      st.force_err_n.add(std::sqrt(dx * dx + dy * dy + dz * dz));
      st.force_ref_n.add(core::norm(ref));
    }
    if (dds != nullptr) {
      hapticsim_dds_ForceState s{};
      s.tool_id = fr.tool;
      s.sim_time_ns = static_cast<std::uint64_t>(now() * 1e9);
      s.force = v3f(fr.force[0], fr.force[1], fr.force[2]);
      s.normal = fr.normal;
      s.bar = static_cast<float>(mag);
      dds->publish_force(s);
    }
  }

  void on_contact(const hp::ContactEvent& ce) {
    ++st.contact_events;
    if (ce.kind == hp::ContactKind::kLeavingPatch && have_patch) {
      const ContactHit h = find_contact(scene.objects, tool_point, tool_axis, 0.03, 0.03);
      if (h.hit) download(h.object, h.face, true);
    }
    if (ce.kind == hp::ContactKind::kContactLost && have_patch) objects[patch_object]->prop->release();
    if (dds != nullptr) {
      hapticsim_dds_ContactEvent s{};
      s.tool_id = ce.tool;
      s.sim_time_ns = static_cast<std::uint64_t>(now() * 1e9);
      switch (ce.kind) {
        case hp::ContactKind::kContactMade: s.kind = hapticsim_dds_CONTACT_START; break;
        case hp::ContactKind::kFaceChanged: s.kind = hapticsim_dds_CONTACT_FACE_CHANGED; break;
        case hp::ContactKind::kLeavingPatch: s.kind = hapticsim_dds_CONTACT_LEAVING_PATCH; break;
        case hp::ContactKind::kContactLost: s.kind = hapticsim_dds_CONTACT_LOST; break;
      }
      s.object_id = static_cast<std::uint32_t>(patch_object);
      s.face = (have_patch && ce.face < patch.faces.size()) ? static_cast<std::int32_t>(patch.faces[ce.face]) : -1;
      s.point = v3f(tool_point.x, tool_point.y, tool_point.z);
      dds->publish_contact(s);
    }
  }

  void on_cut(const hp::CutEvent& ce) {
    ++st.cut_events;
    if (!req.cutting) {
      log("cut event from the board while the scene has no cutting: ignored");
      return;
    }
    if (dds != nullptr) {
      hapticsim_dds_CutEvent s{};
      s.tool_id = ce.tool;
      s.sim_time_ns = static_cast<std::uint64_t>(now() * 1e9);
      switch (ce.kind) {
        case hp::CutKind::kThresholdCrossed: s.kind = hapticsim_dds_CUT_THRESHOLD_CROSSED; break;
        case hp::CutKind::kCutStart: s.kind = hapticsim_dds_CUT_START; break;
        case hp::CutKind::kFaceTransition: s.kind = hapticsim_dds_CUT_FACE_TRANSITION; break;
        case hp::CutKind::kCutStop: s.kind = hapticsim_dds_CUT_STOP; break;
      }
      s.object_id = static_cast<std::uint32_t>(patch_object);
      s.face = (have_patch && ce.face < patch.faces.size()) ? static_cast<std::int32_t>(patch.faces[ce.face]) : -1;
      s.point = v3f(static_cast<double>(ce.point[0]) + patch.origin.x, static_cast<double>(ce.point[1]) + patch.origin.y,
                    static_cast<double>(ce.point[2]) + patch.origin.z);
      dds->publish_cut(s);
    }
  }

  void on_identity(const hp::Identity& id) {
    identity = id;
    char buf[160];
    std::snprintf(buf, sizeof buf, "protocol %u.%u firmware 0x%04X serial %08X loop %u Hz features %s",
                  static_cast<unsigned>(id.version_major), static_cast<unsigned>(id.version_minor),
                  static_cast<unsigned>(id.firmware_version), static_cast<unsigned>(id.serial),
                  static_cast<unsigned>(id.loop_rate), feature_names(id.features).c_str());
    st.identity = buf;
    const std::string problem = capability_problem(req, id);
    if (!problem.empty()) {
      refusal = scene.file + ": refusing to run: " + problem;
      return;
    }
    if (!identified) log("device: " + st.identity);
    identified = true;
    ++st.handshakes;
    send_heartbeat(hp::HostState::kRunning);
    // After a re-handshake (fault cleared or link back) the board has no patch: send it again.
    if (have_patch) {
      const auto face = patch.faces[0];
      have_patch = false;
      download(patch_object, face, false);
    }
  }

  void on_fault_bits(std::uint16_t faults) {
    if (faults != 0 && faults != board_faults) {
      ++st.faults;
      char buf[96];
      std::snprintf(buf, sizeof buf, "board fault 0x%04X: re-handshake in 0.5 s to clear it", static_cast<unsigned>(faults));
      log(buf);
      rehandshake_at = now() + 0.5;
    }
    board_faults = faults;
  }

  void dispatch(const ht::CanFrame& f) {
    ++st.frames_rx;
    st.bytes_rx += f.len;
    st.bus_time_s += frame_bus_time(f.len, f.fd());
    last_board_frame = now();
    if (f.id >= 0x800 || f.extended()) return;
    const auto id = static_cast<std::uint16_t>(f.id);
    // Host-to-board messages from another host on the bus are not ours to decode.
    if (id == hp::HeartbeatHost::kId || id == hp::RingUpdate::kId || id == hp::PatchDownload::kId ||
        id == hp::RegisterWrite::kId || id == hp::RegisterRead::kId || id == hp::IdentityRequest::kId ||
        id == hp::TimeSyncRequest::kId) {
      return;
    }
    const auto r = rx.feed(id, std::span<const std::uint8_t>(f.data.data(), f.len),
                           static_cast<std::uint64_t>(now() * 1e6));
    if (r.error != hp::Error::kOk) {
      if (r.error != hp::Error::kDuplicate) ++st.decode_errors;
      return;
    }
    if (!r.complete) return;
    const hp::Error e = hp::decode_any(r.id, r.payload, [&](const auto& msg) {
      using M = std::decay_t<decltype(msg)>;
      if constexpr (std::is_same_v<M, hp::ToolState>) on_tool(msg, f.timestamp_ns);
      else if constexpr (std::is_same_v<M, hp::PatchState>) on_patch_state(msg, f.timestamp_ns);
      else if constexpr (std::is_same_v<M, hp::ForceReport>) on_force(msg);
      else if constexpr (std::is_same_v<M, hp::ContactEvent>) on_contact(msg);
      else if constexpr (std::is_same_v<M, hp::CutEvent>) on_cut(msg);
      else if constexpr (std::is_same_v<M, hp::Identity>) on_identity(msg);
      else if constexpr (std::is_same_v<M, hp::HeartbeatBoard>) {
        board_state = msg.state;
        on_fault_bits(msg.faults);
      } else if constexpr (std::is_same_v<M, hp::Fault>) {
        on_fault_bits(msg.faults);
      }
    });
    if (e != hp::Error::kOk) ++st.decode_errors;
  }

  void publish_periodic(double t) {
    if (dds == nullptr) return;
    if (t - last_dds_positions >= 1.0 / 60.0) {
      last_dds_positions = t;
      std::vector<float> xyz;
      for (std::size_t o = 0; o < objects.size(); ++o) {
        const auto& p = objects[o]->sys.position;
        xyz.resize(3 * p.size());
        for (std::size_t i = 0; i < p.size(); ++i) {
          xyz[3 * i] = static_cast<float>(p[i].x);
          xyz[3 * i + 1] = static_cast<float>(p[i].y);
          xyz[3 * i + 2] = static_cast<float>(p[i].z);
        }
        dds->publish_positions(static_cast<std::uint32_t>(o), 0, static_cast<std::uint64_t>(t * 1e9), xyz);
      }
    }
    if (t - last_dds_status >= 0.5) {
      last_dds_status = t;
      dds->publish_device(0, static_cast<std::uint64_t>(t * 1e9), st.identity, static_cast<std::uint8_t>(board_state),
                          board_faults, static_cast<float>(loop_rate()), static_cast<float>(stream_rate()),
                          static_cast<float>(st.bus_time_s / std::max(t, 1e-3)), bus.state() == ht::LinkState::kReady);
    }
  }

  void publish_topology() {
    if (dds == nullptr) return;
    for (std::size_t o = 0; o < scene.objects.size(); ++o) {
      const auto& m = scene.objects[o].mesh;
      std::vector<std::uint32_t> tri;
      tri.reserve(3 * m.face_count());
      for (const auto& f : m.face_nodes) tri.insert(tri.end(), f.begin(), f.end());
      dds->publish_topology(static_cast<std::uint32_t>(o), scene.objects[o].name, 0, static_cast<std::uint32_t>(m.node_count()), tri);
    }
  }

  double loop_rate() const {
    const double dt = st.last_tick_wall - st.first_tick_wall;
    return dt > 0.2 ? static_cast<double>(st.last_tick - st.first_tick) / dt : 0.0;
  }
  double stream_rate() const {
    const double dt = st.patch_last_wall - st.patch_first_wall;
    return dt > 0.2 ? static_cast<double>(st.patch_updates - 1) / dt : 0.0;
  }

  void progress(double t) {
    if (!opt.progress || t - last_progress < 1.0) return;
    last_progress = t;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "t=%5.1fs board=%s tool=(%+.4f,%+.4f,%+.4f) patches=%llu handoffs=%llu states=%llu rings=%llu cuts=%llu "
                  "F=(%+.2f,%+.2f,%+.2f)N",
                  t, hp::to_string(board_state), tool_point.x, tool_point.y, tool_point.z,
                  static_cast<unsigned long long>(st.downloads), static_cast<unsigned long long>(st.handoffs),
                  static_cast<unsigned long long>(st.patch_updates), static_cast<unsigned long long>(st.ring_updates),
                  static_cast<unsigned long long>(st.cut_events), last_force[0], last_force[1], last_force[2]);
    std::cerr << "progress: " << buf << "\n";
  }

  RunStats run(const std::atomic<bool>& stop) {
    t0 = Clock::now();
    publish_topology();
    std::array<ht::CanFrame, 256> frames{};
    const double deadline = opt.seconds > 0 ? opt.seconds : 1e18;
    double handshake_started = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      const double t = now();
      if (t >= deadline) break;
      const bool ready = bus.state() == ht::LinkState::kReady;
      if (ready && !link_was_ready) {
        if (st.handshakes > 0) {
          ++st.reconnects;
          log("bus link back: handshake again");
        }
        identified = false;
        handshake_started = t;
        send_identity_request();
      }
      if (!ready && link_was_ready) log("bus link lost: waiting for the transport to reconnect");
      link_was_ready = ready;
      if (ready) {
        if (!identified) {
          if (t - last_identity_request > 0.2) send_identity_request();
          if (t - handshake_started > opt.handshake_timeout) {
            throw SessionError("no identity reply from the board within " + std::to_string(opt.handshake_timeout) +
                               " s on " + opt.bus + " (is the device or emulator running on that channel?)");
          }
        } else {
          if (t - last_heartbeat > 0.1) send_heartbeat(hp::HostState::kRunning);
          if (rehandshake_at >= 0 && t >= rehandshake_at) {
            rehandshake_at = -1;
            identified = false;
            handshake_started = t;
            send_identity_request();
          }
          if (t - last_board_frame > 1.0 && st.frames_rx > 0) {
            log("board silent for 1 s: handshake again");
            identified = false;
            handshake_started = t;
            last_board_frame = t;
            send_identity_request();
          }
        }
      }
      bus.poll(std::chrono::microseconds(500));
      for (;;) {
        const std::size_t n = bus.receive(frames);
        for (std::size_t i = 0; i < n; ++i) dispatch(frames[i]);
        if (!refusal.empty()) {
          send_heartbeat(hp::HostState::kStopping);
          throw SessionError(refusal);
        }
        if (n < frames.size()) break;
      }
      publish_periodic(t);
      progress(t);
    }
    if (bus.state() == ht::LinkState::kReady && identified) send_heartbeat(hp::HostState::kStopping);
    bus.poll(std::chrono::milliseconds(20));
    st.wall_s = now();
    return std::move(st);
  }
};

HostSession::HostSession(mesh::Scene scene, Options options, transport::Transport& bus, dds::StatePublisher* dds)
    : impl_(std::make_unique<Impl>(std::move(scene), std::move(options), bus, dds)) {
  auto& im = *impl_;
  im.req = requirements_of(im.scene, im.opt.tool);
  im.build_physics();
  std::string e = "propagation (method 300, " + std::string(mesh::to_string(im.scene.solver.integrator)) + ")";
  if (im.req.contact && !im.scene.tools.empty()) {
    e += ", contact search + patches for tool '" + im.scene.tools[im.req.tool].name + "' (" + im.scene.tools[im.req.tool].technique + ")";
  } else {
    e += ", no contact search (the scene has no tools)";
  }
  e += im.req.cutting ? ", cutting" : ", no cutting";
  e += im.req.friction ? ", friction" : ", no friction";
  e += im.dds != nullptr ? ", DDS" : ", no DDS";
  im.enabled = e;
  im.st.enabled = e;
}

HostSession::~HostSession() = default;

RunStats HostSession::run(const std::atomic<bool>& stop) { return impl_->run(stop); }

const std::string& HostSession::enabled() const { return impl_->enabled; }

std::string summary_text(const RunStats& s) {
  std::ostringstream o;
  const double w = std::max(s.wall_s, 1e-9);
  const double loop = s.last_tick_wall > s.first_tick_wall ? static_cast<double>(s.last_tick - s.first_tick) / (s.last_tick_wall - s.first_tick_wall) : 0;
  const double stream = s.patch_last_wall > s.patch_first_wall ? static_cast<double>(s.patch_updates - 1) / (s.patch_last_wall - s.patch_first_wall) : 0;
  char b[2048];
  std::snprintf(b, sizeof b,
                "run: %.1f s, device: %s\n"
                "enabled: %s\n"
                "rates: board loop %.0f Hz (tool-sample ticks), state stream %.0f Hz, host propagation %.0f steps/s (%.1f us/step)\n"
                "latency tool sample -> ring update: p50 %.2f ms, p99 %.2f ms (%zu samples)\n"
                "bus load: %.1f %% (modelled CAN %s frame time of %llu rx + %llu tx frames)\n"
                "force error vs full-mesh reference: p50 %.4f N, p99 %.4f N (reference p50 %.4f N, %zu samples)\n"
                "patches: %llu downloads, %llu hand-offs (force step p50 %.4f N, max %.4f N), cuts events %llu, contact events %llu\n"
                "faults %llu, handshakes %llu, reconnects %llu, decode errors %llu\n",
                s.wall_s, s.identity.c_str(), s.enabled.c_str(), loop, stream, static_cast<double>(s.propagation_steps) / w,
                s.propagation_steps ? s.prop_time_s / static_cast<double>(s.propagation_steps) * 1e6 : 0.0,
                s.latency_ms.percentile(50), s.latency_ms.percentile(99), s.latency_ms.size(), 100.0 * s.bus_time_s / w, "FD/classic",
                static_cast<unsigned long long>(s.frames_rx), static_cast<unsigned long long>(s.frames_tx),
                s.force_err_n.percentile(50), s.force_err_n.percentile(99), s.force_ref_n.percentile(50), s.force_err_n.size(),
                static_cast<unsigned long long>(s.downloads), static_cast<unsigned long long>(s.handoffs),
                s.handoff_step_n.percentile(50), s.handoff_step_n.max(), static_cast<unsigned long long>(s.cut_events),
                static_cast<unsigned long long>(s.contact_events), static_cast<unsigned long long>(s.faults),
                static_cast<unsigned long long>(s.handshakes), static_cast<unsigned long long>(s.reconnects),
                static_cast<unsigned long long>(s.decode_errors));
  o << b;
  return o.str();
}

std::string summary_json(const RunStats& s) {
  const double w = std::max(s.wall_s, 1e-9);
  const double loop = s.last_tick_wall > s.first_tick_wall ? static_cast<double>(s.last_tick - s.first_tick) / (s.last_tick_wall - s.first_tick_wall) : 0;
  const double stream = s.patch_last_wall > s.patch_first_wall ? static_cast<double>(s.patch_updates - 1) / (s.patch_last_wall - s.patch_first_wall) : 0;
  std::ostringstream o;
  o << "{\"wall_s\": " << s.wall_s << ", \"board_loop_hz\": " << loop << ", \"state_stream_hz\": " << stream
    << ", \"propagation_hz\": " << static_cast<double>(s.propagation_steps) / w
    << ", \"latency_p50_ms\": " << s.latency_ms.percentile(50) << ", \"latency_p99_ms\": " << s.latency_ms.percentile(99)
    << ", \"latency_samples\": " << s.latency_ms.size() << ", \"bus_load\": " << s.bus_time_s / w
    << ", \"force_error_p50_n\": " << s.force_err_n.percentile(50) << ", \"force_error_p99_n\": " << s.force_err_n.percentile(99)
    << ", \"force_reference_p50_n\": " << s.force_ref_n.percentile(50) << ", \"force_samples\": " << s.force_err_n.size()
    << ", \"downloads\": " << s.downloads << ", \"handoffs\": " << s.handoffs
    << ", \"handoff_step_max_n\": " << s.handoff_step_n.max() << ", \"tool_states\": " << s.tool_states
    << ", \"patch_updates\": " << s.patch_updates << ", \"ring_updates\": " << s.ring_updates
    << ", \"propagation_steps\": " << s.propagation_steps << ", \"cut_events\": " << s.cut_events
    << ", \"contact_events\": " << s.contact_events << ", \"faults\": " << s.faults << ", \"handshakes\": " << s.handshakes
    << ", \"reconnects\": " << s.reconnects << ", \"decode_errors\": " << s.decode_errors
    << ", \"frames_rx\": " << s.frames_rx << ", \"frames_tx\": " << s.frames_tx << "}";
  return o.str();
}

}  // namespace hapticsim::app
