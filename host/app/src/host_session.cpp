#include "hapticsim/app/host_session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <type_traits>

#include "core/line_triangle.hpp"
#include "core/spring_force.hpp"
#include "hapticsim/app/contact_finder.hpp"
#include "hapticsim/cutting/error.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/dds/state_publisher.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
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
  // The full-mesh reference for the force error: a second copy of the whole mesh in which only the
  // nodes the board's technique constrains are held (at the streamed positions); every other node,
  // the board's level-one nodes and ring included, is free and relaxes under method 300.
  physics::SpringSystem ref_sys;
  std::unique_ptr<physics::Propagator> ref_prop;
  // Cutting (only for a cuttable object when the driven tool cuts): host/cutting's face subdivision.
  std::unique_ptr<cutting::CutSession> cut;
};

// How the board turns the net spring forces on the constrained nodes into one haptic force (blocks
// 650/655): the technique's held nodes and their weights.
struct HeldNodes {
  std::array<mesh::Index, 3> node{};
  std::array<double, 3> weight{};
  std::size_t count = 0;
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

  // broad phase (method 500, block 520) over the physics positions
  ContactFinder finder{0.005};
  std::vector<std::span<const mesh::Vec3d>> pos_views;
  std::vector<std::size_t> finder_faces;  // face count per object the physics and broad phase were built for
  double last_refit = -1e9;
  double last_handoff = -1e9;

  // protocol 2.0 commands
  std::uint8_t cmd_seq = 0;
  double last_arm = -1e9;
  bool arm_after_patch = false;

  // force error: the board's force report waits for the patch state of the same board tick
  mesh::Index board_face = mesh::kNone;  // the board's contact face (mesh id) from its contact events
  bool pending_force = false;
  std::uint16_t pending_tick = 0;
  std::uint8_t pending_flags = 0;
  double pending_f[3] = {0, 0, 0};
  double pending_fn = 0;
  std::ofstream force_log;
  const char* force_log_event = "";

  // cutting
  mesh::Vec3d last_cut_point{};
  bool cut_changed = false;   // the running cut changed the topology since the last rebuild
  int samples_not_cutting = 0;
  std::uint32_t topology_revision = 0;

  Impl(mesh::Scene s, Options o, ht::Transport& b, dds::StatePublisher* d)
      : scene(std::move(s)), opt(std::move(o)), bus(b), dds(d),
        profile(opt.profile == "classic" ? hp::Profile::kClassic : hp::Profile::kFd), rx(profile, 50000) {}

  double now() const { return seconds_since(t0); }

  void log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }

  physics::PropagationConfig propagation_config() const {
    physics::PropagationConfig pc;
    pc.integrator = static_cast<physics::Integrator>(static_cast<int>(scene.solver.integrator));
    pc.dt = scene.solver.dt;
    pc.substeps = static_cast<int>(scene.solver.substeps);
    // Nodes whose step moves less than 0.1 um stop ([0060]); the wavefront then stays near the tool.
    pc.groups[0].min_displacement = 1e-7;
    return pc;
  }

  // The physics of object i from its mesh as it is now (positions, velocities, homes, per-edge and
  // per-node constants): at start and after every cut, so the cut's new nodes and springs take part.
  std::unique_ptr<ObjectPhysics> make_physics(std::size_t i) {
    const auto& ob = scene.objects[i];
    auto op = std::make_unique<ObjectPhysics>();
    try {
      op->sys = physics::from_mesh(ob.mesh, physics::ForceLaw::kHooke, 2.0, {}, scene.file + ": object " + ob.name);
      op->prop = std::make_unique<physics::Propagator>(op->sys, propagation_config());
      if (req.contact) {
        op->ref_sys = op->sys;
        // The reference must be converged, not cheap: nodes keep moving down to 0.1 nm per step, where
        // the host's own propagation stops at 0.1 um ([0060]) and leaves the far field a little stiff.
        physics::PropagationConfig rc = propagation_config();
        rc.groups[0].min_displacement = 1e-10;
        op->ref_prop = std::make_unique<physics::Propagator>(op->ref_sys, rc);
      }
    } catch (const std::exception& e) {
      throw SessionError(scene.file + ": object[" + std::to_string(i) + "] '" + ob.name + "': " + e.what());
    }
    return op;
  }

  void build_physics() {
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      objects.push_back(make_physics(i));
      const auto& ob = scene.objects[i];
      // [0112]: only a cuttable material under a cutting tool gets the cutting subsystem.
      if (req.cutting && ob.material.cut_force_threshold > 0) {
        objects.back()->cut = std::make_unique<cutting::CutSession>(scene.objects[i].mesh);
      }
    }
    refresh_views();
    finder.build(scene.objects, pos_views);
    for (const auto& ob : scene.objects) finder_faces.push_back(ob.mesh.face_count());
    st.faces_start = st.faces_now = total_faces();
    st.nodes_start = st.nodes_now = total_nodes();
  }

  std::size_t total_faces() const {
    std::size_t n = 0;
    for (const auto& ob : scene.objects) n += ob.mesh.face_count();
    return n;
  }
  std::size_t total_nodes() const {
    std::size_t n = 0;
    for (const auto& ob : scene.objects) n += ob.mesh.node_count();
    return n;
  }

  // Contact search runs on the physics positions (the mesh's own copy is synced only for patches).
  void refresh_views() {
    pos_views.clear();
    for (const auto& op : objects) pos_views.emplace_back(op->sys.position);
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

  // Protocol 2.0: the board drives its motors only once armed by an explicit command (after the
  // handshake, after a patch, and again after a watchdog expiry or a reconnect left it idle/timeout).
  void send_command(hp::CommandOp op) {
    hp::Command c{};
    c.op = op;
    c.seq = cmd_seq++;
    c.arg = 0;
    if (send(c, tid_other) && op == hp::CommandOp::kArm) {
      last_arm = now();
      ++st.arm_commands;
    }
  }

  void on_command_reply(const hp::CommandReply& r) {
    if (r.status == hp::CommandStatus::kOk) return;
    ++st.command_refusals;
    char buf[160];
    std::snprintf(buf, sizeof buf, "board refused command op %u seq %u: status %s in state %s, faults 0x%04X",
                  static_cast<unsigned>(r.op), static_cast<unsigned>(r.seq), hp::to_string(r.status),
                  hp::to_string(r.state), static_cast<unsigned>(r.faults));
    if (last_error_logged != buf) log(buf);
    last_error_logged = buf;
  }

  // ---- patch ----
  void sync_mesh_positions(std::size_t o) {
    auto& m = scene.objects[o].mesh;
    const auto& sys = objects[o]->sys;
    for (std::size_t i = 0; i < m.node_count(); ++i) m.position[i] = sys.position[i];
    if (m.velocity.size() == m.node_count()) {
      for (std::size_t i = 0; i < m.node_count(); ++i) m.velocity[i] = sys.velocity[i];
    }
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
    board_face = patch.faces.empty() ? mesh::kNone : patch.faces[0];
    pending_force = false;
    ++st.downloads;
    force_log_event = handoff ? "handoff" : "download";
    // The first patch after a handshake: arm now that the board has something to render.
    if (arm_after_patch) {
      arm_after_patch = false;
      send_command(hp::CommandOp::kArm);
    }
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
    if (ts.tool != 0) {
      // A second tool (feature second_tool) is seen and published, but not driven: patch_download,
      // patch_state and ring_update carry no tool index, so the board holds one patch (README).
      ++st.other_tool_states;
      publish_tool(ts, t, false);
      return;
    }
    tool_point = {ts.point[0], ts.point[1], ts.point[2]};
    tool_axis = {ts.axis[0], ts.axis[1], ts.axis[2]};
    tool_in_contact = (ts.flags & hp::tool_flags::kInContact) != 0;
    if (!req.contact || !identified || scene.objects.empty()) {
      publish_tool(ts, t, true);
      return;
    }
    // The broad phase's snapshot follows the deformation at 10 Hz: nodes move with the tool, a few
    // cm/s at most, so they stay within the finder's 5 mm drift bound between refits.
    if (t - last_refit >= 0.1) {
      last_refit = t;
      for (std::size_t o = 0; o < objects.size(); ++o) finder.refit(o, pos_views[o]);
    }
    advance_cut(ts);
    if (!have_patch) {
      // Method 500 while free: line test along the tool axis; download when a face is close ahead.
      const ContactHit h = finder.find(scene.objects, pos_views, tool_point, tool_axis, opt.approach, 0.02);
      if (h.hit) download(h.object, h.face, false);
    } else if (tool_in_contact) {
      // Hand-off ahead of the patch edge: once the face under the tool shares no node with the patch's
      // contact face, the tool is one face away from the ring; send the patch centred there now so the
      // board switches (double-buffered, at a tick boundary) before it reaches the edge.
      // At most one hand-off per 100 ms: along a cut the tool sits on the slit, whose two sides share no
      // node (the split copies), and the line test alternates between them; without this hysteresis the
      // patch would ping-pong across the cut at the tool-state rate.
      const ContactHit h = finder.find(scene.objects, pos_views, tool_point, tool_axis, 0.03, 0.03);
      if (h.hit && h.object == patch_object && h.face != patch.faces[0] && nearest_patch_face_node_shared(h.face) == 0 &&
          t - last_handoff >= 0.1) {
        last_handoff = t;
        download(h.object, h.face, true);
      }
    } else {
      // Free again over a patch: move it when the tool is over another face far from it.
      const ContactHit h = finder.find(scene.objects, pos_views, tool_point, tool_axis, opt.approach, 0.02);
      if (h.hit && (h.object != patch_object || (h.face != patch.faces[0] && nearest_patch_face_node_shared(h.face) == 0))) {
        download(h.object, h.face, false);
      }
    }
    publish_tool(ts, t, true);
  }

  void publish_tool(const hp::ToolState& ts, double t, bool driven) {
    if (dds == nullptr || (driven && t - last_dds_tool < 0.01)) return;
    if (driven) last_dds_tool = t;
    hapticsim_dds_ToolState s{};
    s.tool_id = ts.tool;
    s.sim_time_ns = static_cast<std::uint64_t>(t * 1e9);
    s.point = v3f(ts.point[0], ts.point[1], ts.point[2]);
    s.axis = v3f(ts.axis[0], ts.axis[1], ts.axis[2]);
    s.jaw = ts.jaw;
    s.in_contact = (ts.flags & hp::tool_flags::kInContact) != 0;
    s.contact_face = driven && have_patch ? static_cast<std::int32_t>(board_face) : -1;
    dds->publish_tool(s);
  }

  // ---- cutting ([0112]-[0127]) ----
  // The cut follows the board's tool point while the board reports cutting; every face transition is a
  // topology change: the physics, the broad phase and the patch are rebuilt and the topology published.
  void advance_cut(const hp::ToolState& ts) {
    if (!have_patch) return;
    auto* cs = objects[patch_object]->cut.get();
    if (cs == nullptr || !cs->active()) return;
    // A freshly downloaded patch restarts the board's cut decision, so a few samples without the cutting
    // flag are normal right after a re-download; 50 in a row (50 ms at 1 kHz) mean the board stopped.
    if ((ts.flags & hp::tool_flags::kCutting) != 0) {
      samples_not_cutting = 0;
    } else if (++samples_not_cutting >= 50) {
      end_cut();
      return;
    }
    // Steps shorter than 0.2 mm are merged with the next one: fewer syncs, same cut path.
    if (core::norm(tool_point - last_cut_point) < 2e-4) return;
    last_cut_point = tool_point;
    sync_mesh_positions(patch_object);
    std::size_t n = 0;
    try {
      n = cs->advance(tool_point);
    } catch (const std::exception& e) {
      log(std::string("cut advance failed, cut ended: ") + e.what());
      end_cut();
      return;
    }
    st.cut_transitions += n;
    if (n > 0 || mesh_changed(patch_object)) topology_changed(patch_object);
  }

  // The mesh no longer matches the physics built from it (a cut call created or removed elements).
  bool mesh_changed(std::size_t o) const {
    const auto& m = scene.objects[o].mesh;
    return m.node_count() != objects[o]->sys.node_count() || m.face_count() != finder_faces[o];
  }

  void begin_cut(const hp::CutEvent& ce) {
    if (!have_patch) return;
    auto* cs = objects[patch_object]->cut.get();
    if (cs == nullptr) return;
    if (cs->active()) return;  // a re-downloaded patch restarts the board's cut decision: same cut
    sync_mesh_positions(patch_object);
    // The face under the tool now (the patch face index of the event belongs to the patch that was
    // running when the board sent it, which may be an older one after a re-download).
    mesh::Index face = mesh::kNone;
    if (ce.patch_id == patch.msg.patch_id && ce.face < patch.faces.size()) face = patch.faces[ce.face];
    const ContactHit h = finder.find(scene.objects, pos_views, tool_point, tool_axis, 0.03, 0.03);
    if (h.hit && h.object == patch_object) face = h.face;
    if (face == mesh::kNone) return;
    try {
      cs->begin(face, tool_point);
    } catch (const std::exception& e) {
      log(std::string("cut not started: ") + e.what());
      return;
    }
    // begin() near an open boundary enters the face from outside at once (Figs. 18C/18D): a change.
    if (mesh_changed(patch_object)) topology_changed(patch_object);
    last_cut_point = tool_point;
    samples_not_cutting = 0;
    ++st.cuts_started;
    char buf[160];
    std::snprintf(buf, sizeof buf, "cut started on face %u at (%+.4f, %+.4f, %+.4f) m", static_cast<unsigned>(face),
                  tool_point.x, tool_point.y, tool_point.z);
    log(buf);
  }

  void end_cut() {
    if (!have_patch) return;
    auto* cs = objects[patch_object]->cut.get();
    if (cs == nullptr || !cs->active()) return;
    sync_mesh_positions(patch_object);
    const std::size_t before = scene.objects[patch_object].mesh.face_count();
    try {
      cs->end();
    } catch (const std::exception& e) {
      log(std::string("cut end failed: ") + e.what());
    }
    if (cut_changed || scene.objects[patch_object].mesh.face_count() != before || mesh_changed(patch_object)) {
      topology_changed(patch_object);
    }
    cut_changed = false;
    char buf[200];
    std::snprintf(buf, sizeof buf, "cut ended: %llu face transitions so far, faces %zu -> %zu, nodes %zu -> %zu",
                  static_cast<unsigned long long>(st.cut_transitions), st.faces_start, total_faces(), st.nodes_start,
                  total_nodes());
    log(buf);
  }

  // After a cut step: the whole-mesh physics (new nodes and springs), the broad phase, DDS topology and
  // the patch again ("the patch sent again", issue 10). The cut's new nodes are the originally displaced
  // nodes of method 300 ([0115]) so the cut opens.
  void topology_changed(std::size_t o) {
    cut_changed = true;
    const auto p0 = Clock::now();
    auto& mesh_o = scene.objects[o].mesh;
    auto fresh = make_physics(o);
    fresh->cut = std::move(objects[o]->cut);
    objects[o] = std::move(fresh);
    auto* cs = objects[o]->cut.get();
    if (cs != nullptr && !cs->displaced_nodes().empty()) {
      std::vector<std::uint32_t> x(cs->displaced_nodes().begin(), cs->displaced_nodes().end());
      objects[o]->prop->activate(x);
    }
    refresh_views();
    finder.rebuild(o, mesh_o, pos_views[o]);
    finder_faces[o] = mesh_o.face_count();
    st.faces_now = total_faces();
    st.nodes_now = total_nodes();
    ++topology_revision;
    publish_topology();
    st.cut_rebuild_s += seconds_since(p0);
    // The patch around the face under the tool, built on the cut mesh.
    const ContactHit h = finder.find(scene.objects, pos_views, tool_point, tool_axis, 0.03, 0.03);
    const bool had = have_patch;
    have_patch = false;  // the old patch's ids name nodes of the old topology: nothing more from it
    if (h.hit) {
      download(h.object, h.face, false);
    } else if (had && cs != nullptr && !cs->current_faces().empty()) {
      download(o, cs->current_faces().front(), false);
    }
    if (have_patch) {
      ++st.cut_downloads;
      force_log_event = "cut";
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
    reference_step(ps.tick, t);
  }

  // The technique's held nodes on the board's contact face and the weights of blocks 650/655, as the
  // device computes them: the tool line meets the face on its HOME positions ([0108]); sticky node
  // holds the corner nearest that point ([0104]), shrink face the three corners weighted 1/3 ([0099],
  // [0101]), push face the three corners weighted b_i / sum b_j^2 (the emulator's default for push
  // face: the tool force that best explains the node forces). Ring corners are never held.
  HeldNodes held_nodes() const {
    HeldNodes h;
    const auto& m = scene.objects[patch_object].mesh;
    if (board_face == mesh::kNone || board_face >= m.face_count()) return h;
    const auto& fn = m.face_nodes[board_face];
    const double len = core::norm(tool_axis);
    if (!(len > 0)) return h;
    const mesh::Vec3d dir = tool_axis * (-1.0 / len);
    const auto hit = core::intersect_line_triangle(tool_point, dir, m.home[fn[0]], m.home[fn[1]], m.home[fn[2]], -1.0, 1.0,
                                                   core::FaceSide::kEither);
    std::array<double, 3> b{1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0};  // leaving the patch: the board renders the centre
    if (hit.hit) b = {hit.bary[0], hit.bary[1], hit.bary[2]};
    const mesh::Vec3d at = hit.hit ? hit.point : (m.home[fn[0]] + m.home[fn[1]] + m.home[fn[2]]) * (1.0 / 3.0);
    auto on_board = [&](mesh::Index v) {
      return std::find(patch.board_nodes.begin(), patch.board_nodes.end(), v) != patch.board_nodes.end();
    };
    const std::string& tech = scene.tools[req.tool].technique;
    if (tech == "sticky_node") {
      double best = 1e300;
      for (std::size_t k = 0; k < 3; ++k) {
        if (!on_board(fn[k])) continue;
        const double d = core::norm(m.home[fn[k]] - at);
        if (d < best) {
          best = d;
          h.node[0] = fn[k];
        }
      }
      if (best < 1e300) {
        h.weight[0] = 1.0;
        h.count = 1;
      }
      return h;
    }
    double bb = 0;
    for (auto& x : b) {
      x = std::max(x, 0.0);
      bb += x * x;
    }
    for (std::size_t k = 0; k < 3; ++k) {
      if (!on_board(fn[k])) continue;
      h.node[h.count] = fn[k];
      h.weight[h.count] = tech == "push_face" ? (bb > 0 ? b[k] / bb : 0.0) : 1.0 / 3.0;
      ++h.count;
    }
    return h;
  }

  // One step of the full-mesh reference at the board tick of the patch state just propagated, and the
  // force error when the board's force report of that same tick is waiting (issue 10 item 4).
  static constexpr int kReferenceSettleSteps = 64;
  std::array<std::uint32_t, 3> ref_held_ids{};
  std::size_t ref_held_count = 0;

  void reference_step(std::uint16_t tick, double t) {
    auto& op = *objects[patch_object];
    if (!op.ref_prop) return;
    if (!tool_in_contact) {
      if (!op.ref_prop->held_nodes().empty()) op.ref_prop->release();
      (void)op.ref_prop->step();
      ref_held_count = 0;
      pending_force = false;
      return;
    }
    const HeldNodes h = held_nodes();
    std::array<std::uint32_t, 3> ids{};
    std::array<physics::Vec3d, 3> at{};
    for (std::size_t k = 0; k < h.count; ++k) {
      ids[k] = h.node[k];
      at[k] = op.sys.position[h.node[k]];  // the streamed position of the board node
    }
    op.ref_prop->displace(std::span<const std::uint32_t>(ids.data(), h.count),
                          std::span<const physics::Vec3d>(at.data(), h.count));
    // When the held set changes (a face change or a sticky-node re-selection) the board's patch has already
    // settled around the new nodes, while one reference step per tick would leave the reference in transient
    // and show up as a spike of the "error". Settle it first, bounded so a measurement never stalls the host.
    const bool held_changed = h.count != ref_held_count ||
                              !std::equal(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(h.count),
                                          ref_held_ids.begin());
    ref_held_ids = ids;
    ref_held_count = h.count;
    int settle = held_changed ? kReferenceSettleSteps : 1;
    while (settle-- > 0 && op.ref_prop->step()) {
    }
    if (!pending_force) return;
    const auto lag = static_cast<std::uint16_t>(tick - pending_tick);
    if (lag != 0) {
      if (lag < 0x8000) {  // that tick's patch state never completed: no aligned reference
        pending_force = false;
        ++st.force_unaligned;
      }
      return;
    }
    pending_force = false;
    if ((pending_flags & (hp::tool_flags::kCutting | hp::tool_flags::kSaturated)) != 0 || h.count == 0) {
      ++st.force_skipped;  // the cut's give ([0112]) or the force limit changed the board's force on purpose
      return;
    }
    physics::Vec3d net{};
    for (std::size_t k = 0; k < h.count; ++k) net += static_force(op.ref_sys, h.node[k]) * h.weight[k];
    const auto& m = scene.objects[patch_object].mesh;
    const auto& fn = m.face_nodes[board_face];
    physics::Vec3d nrm = core::unit_face_normal(m.home[fn[0]], m.home[fn[1]], m.home[fn[2]]);
    if (core::dot(nrm, tool_axis) < 0) nrm = nrm * -1.0;  // outward, towards the handle, as the board takes it
    const double ref_n = core::dot(net, nrm);
    // Rendered the way the board renders: a board whose force is its normal component times the normal
    // (blocks 650/655 feedback along the face normal) is compared with the reference's normal component
    // times the same normal; a board that sends the whole net force, with the whole reference force.
    const physics::Vec3d board{pending_f[0], pending_f[1], pending_f[2]};
    const bool normal_only = core::norm(board - nrm * pending_fn) < 2e-3;  // 2 LSB of the force fields
    const physics::Vec3d ref = normal_only ? nrm * ref_n : net;
    const double dx = ref.x - pending_f[0], dy = ref.y - pending_f[1], dz = ref.z - pending_f[2];
    st.force_err_n.add(std::sqrt(dx * dx + dy * dy + dz * dz));
    st.force_ref_n.add(core::norm(ref));
    st.force_board_n.add(std::sqrt(pending_f[0] * pending_f[0] + pending_f[1] * pending_f[1] + pending_f[2] * pending_f[2]));
    st.force_normal_err_n.add(std::abs(ref_n - pending_fn));
    if (force_log.is_open()) {
      char buf[320];
      std::snprintf(buf, sizeof buf, "%.6f,%u,%u,%u,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s\n", t,
                    static_cast<unsigned>(tick), static_cast<unsigned>(patch.msg.patch_id),
                    static_cast<unsigned>(board_face), pending_f[0], pending_f[1], pending_f[2], pending_fn, ref.x,
                    ref.y, ref.z, ref_n, force_log_event);
      force_log << buf;
      force_log_event = "";
    }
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
    if (have_patch && (fr.flags & hp::tool_flags::kInContact) != 0) {
      // Compared in reference_step() with the full-mesh reference at the patch state of the same board
      // tick (the board sends both on that tick, the force first), not with whatever state is newest.
      if (pending_force) ++st.force_unaligned;
      pending_force = true;
      pending_tick = fr.tick;
      pending_flags = fr.flags;
      pending_fn = fr.normal;
      for (int i = 0; i < 3; ++i) pending_f[i] = last_force[i];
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
    if ((ce.kind == hp::ContactKind::kContactMade || ce.kind == hp::ContactKind::kFaceChanged) && have_patch &&
        ce.patch_id == patch.msg.patch_id && ce.face < patch.faces.size()) {
      board_face = patch.faces[ce.face];  // block 540 on the board: the face it renders now
      if (ce.kind == hp::ContactKind::kFaceChanged && force_log_event[0] == '\0') force_log_event = "face";
    }
    if (ce.kind == hp::ContactKind::kLeavingPatch && have_patch) {
      const ContactHit h = find_contact(scene.objects, tool_point, tool_axis, 0.03, 0.03);
      if (h.hit) download(h.object, h.face, true);
    }
    if (ce.kind == hp::ContactKind::kContactLost && have_patch) {
      objects[patch_object]->prop->release();
      end_cut();
    }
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
    if (ce.tool == 0) {
      if (ce.kind == hp::CutKind::kCutStart || ce.kind == hp::CutKind::kFaceTransition) begin_cut(ce);
      if (ce.kind == hp::CutKind::kCutStop) end_cut();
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
    // Protocol 2.0: arm explicitly (also clears a latched watchdog expiry), and again once a patch is on
    // the board.
    send_command(hp::CommandOp::kArm);
    arm_after_patch = true;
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
        id == hp::TimeSyncRequest::kId || id == hp::Command::kId) {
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
      // The decoder's visitor is noexcept: a handler that throws (a physics or cutting error on input
      // the checks missed) is logged and the message dropped, never a terminate.
      try {
        handle(msg, f);
      } catch (const std::exception& ex) {
        ++st.handler_errors;
        log(std::string("message ") + std::string(std::decay_t<decltype(msg)>::kName) + " dropped: " + ex.what());
      }
    });
    if (e != hp::Error::kOk) ++st.decode_errors;
  }

  template <typename M>
  void handle(const M& msg, const ht::CanFrame& f) {
    {
      if constexpr (std::is_same_v<M, hp::ToolState>) on_tool(msg, f.timestamp_ns);
      else if constexpr (std::is_same_v<M, hp::PatchState>) on_patch_state(msg, f.timestamp_ns);
      else if constexpr (std::is_same_v<M, hp::ForceReport>) on_force(msg);
      else if constexpr (std::is_same_v<M, hp::ContactEvent>) on_contact(msg);
      else if constexpr (std::is_same_v<M, hp::CutEvent>) on_cut(msg);
      else if constexpr (std::is_same_v<M, hp::Identity>) on_identity(msg);
      else if constexpr (std::is_same_v<M, hp::CommandReply>) on_command_reply(msg);
      else if constexpr (std::is_same_v<M, hp::HeartbeatBoard>) {
        board_state = msg.state;
        on_fault_bits(msg.faults);
        // Re-arm a board left idle or timed out (watchdog) while the host still runs it.
        if (identified && rehandshake_at < 0 && (msg.state == hp::BoardState::kIdle || msg.state == hp::BoardState::kTimeout) &&
            now() - last_arm > 0.5) {
          send_command(hp::CommandOp::kArm);
        }
      } else if constexpr (std::is_same_v<M, hp::Fault>) {
        on_fault_bits(msg.faults);
      }
    }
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
        dds->publish_positions(static_cast<std::uint32_t>(o), topology_revision, static_cast<std::uint64_t>(t * 1e9), xyz);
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
      dds->publish_topology(static_cast<std::uint32_t>(o), scene.objects[o].name, topology_revision,
                            static_cast<std::uint32_t>(m.node_count()), tri);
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
    if (!opt.force_log.empty()) {
      force_log.open(opt.force_log);
      if (!force_log) throw SessionError("--force-log " + opt.force_log + ": cannot write the file");
      force_log << "t_s,tick,patch_id,face,board_fx,board_fy,board_fz,board_fn,ref_fx,ref_fy,ref_fz,ref_fn,event\n";
    }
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
  e += im.req.cutting ? ", cutting (face subdivision, Figs. 18A-19H)" : ", no cutting";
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
  char b[4096];
  std::snprintf(b, sizeof b,
                "run: %.1f s, device: %s\n"
                "enabled: %s\n"
                "rates: board loop %.0f Hz (tool-sample ticks), state stream %.0f Hz, host propagation %.0f steps/s (%.1f us/step)\n"
                "latency tool sample -> ring update: p50 %.2f ms, p99 %.2f ms (%zu samples)\n"
                "bus load: %.1f %% (modelled CAN %s frame time of %llu rx + %llu tx frames)\n"
                "force error |F_board - F_ref|: p50 %.4f N, p99 %.4f N; normal component p50 %.4f N, p99 %.4f N "
                "(|F_ref| p50 %.4f N, |F_board| p50 %.4f N; %zu samples, %llu while cutting/saturated and %llu unaligned left out)\n"
                "  F_ref: the whole mesh with only the board technique's held nodes at their streamed positions (same\n"
                "  nodes, weights and tool point, same board tick, workspace frame, elastic spring force, no safety stage)\n"
                "patches: %llu downloads, %llu hand-offs (force step p50 %.4f N, max %.4f N), contact events %llu\n"
                "cuts: %llu cut events, %llu cuts, %llu face transitions applied, faces %zu -> %zu, nodes %zu -> %zu, "
                "%llu patch re-downloads after cuts (%.1f ms rebuilding)\n"
                "faults %llu, handshakes %llu, arm commands %llu (%llu refused), reconnects %llu, decode errors %llu, "
                "handler errors %llu, "
                "second-tool samples %llu (not driven)\n",
                s.wall_s, s.identity.c_str(), s.enabled.c_str(), loop, stream, static_cast<double>(s.propagation_steps) / w,
                s.propagation_steps ? s.prop_time_s / static_cast<double>(s.propagation_steps) * 1e6 : 0.0,
                s.latency_ms.percentile(50), s.latency_ms.percentile(99), s.latency_ms.size(), 100.0 * s.bus_time_s / w, "FD/classic",
                static_cast<unsigned long long>(s.frames_rx), static_cast<unsigned long long>(s.frames_tx),
                s.force_err_n.percentile(50), s.force_err_n.percentile(99), s.force_normal_err_n.percentile(50),
                s.force_normal_err_n.percentile(99), s.force_ref_n.percentile(50), s.force_board_n.percentile(50),
                s.force_err_n.size(), static_cast<unsigned long long>(s.force_skipped),
                static_cast<unsigned long long>(s.force_unaligned), static_cast<unsigned long long>(s.downloads),
                static_cast<unsigned long long>(s.handoffs), s.handoff_step_n.percentile(50), s.handoff_step_n.max(),
                static_cast<unsigned long long>(s.contact_events), static_cast<unsigned long long>(s.cut_events),
                static_cast<unsigned long long>(s.cuts_started), static_cast<unsigned long long>(s.cut_transitions),
                s.faces_start, s.faces_now, s.nodes_start, s.nodes_now, static_cast<unsigned long long>(s.cut_downloads),
                s.cut_rebuild_s * 1e3, static_cast<unsigned long long>(s.faults),
                static_cast<unsigned long long>(s.handshakes), static_cast<unsigned long long>(s.arm_commands),
                static_cast<unsigned long long>(s.command_refusals), static_cast<unsigned long long>(s.reconnects),
                static_cast<unsigned long long>(s.decode_errors), static_cast<unsigned long long>(s.handler_errors),
                static_cast<unsigned long long>(s.other_tool_states));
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
    << ", \"force_board_p50_n\": " << s.force_board_n.percentile(50)
    << ", \"force_normal_error_p50_n\": " << s.force_normal_err_n.percentile(50)
    << ", \"force_normal_error_p99_n\": " << s.force_normal_err_n.percentile(99)
    << ", \"force_skipped\": " << s.force_skipped << ", \"force_unaligned\": " << s.force_unaligned
    << ", \"cuts_started\": " << s.cuts_started << ", \"cut_transitions\": " << s.cut_transitions
    << ", \"cut_downloads\": " << s.cut_downloads << ", \"faces_start\": " << s.faces_start
    << ", \"faces_end\": " << s.faces_now << ", \"nodes_start\": " << s.nodes_start << ", \"nodes_end\": " << s.nodes_now
    << ", \"handler_errors\": " << s.handler_errors << ", \"arm_commands\": " << s.arm_commands << ", \"command_refusals\": " << s.command_refusals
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
