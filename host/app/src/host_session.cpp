#include "hapticsim/app/host_session.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>
#include <limits>
#include <string>

#include "hapticsim/app/board_link.hpp"
#include "hapticsim/app/cut_driver.hpp"
#include "hapticsim/app/force_error_meter.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/patch_manager.hpp"
#include "hapticsim/app/scene_contact.hpp"
#include "hapticsim/app/session_clock.hpp"
#include "hapticsim/app/state_feed.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;
namespace ht = hapticsim::transport;

namespace {

std::size_t total_faces(const mesh::Scene& s) {
  std::size_t n = 0;
  for (const auto& ob : s.objects) n += ob.mesh.face_count();
  return n;
}
std::size_t total_nodes(const mesh::Scene& s) {
  std::size_t n = 0;
  for (const auto& ob : s.objects) n += ob.mesh.node_count();
  return n;
}
double rate(std::uint64_t count, double first, double last) {
  return last - first > 0.2 ? static_cast<double>(count) / (last - first) : 0.0;
}

}  // namespace

// The parts of a run, each with one job (board link, physics, contact search, patches, cuts, force error,
// DDS), wired by the board's messages; the loop itself is run() below.
struct HostSession::Impl final : BoardListener {
  mesh::Scene scene;
  Options opt;
  Requirements req;
  RunStats st;
  SessionClock clock;
  MeshPhysics physics;
  SceneContact search;
  BoardLink link;
  PatchManager patches;
  CutDriver cuts;
  ForceErrorMeter meter;
  StateFeed feed;
  std::string enabled;

  mesh::Vec3d tool_point{}, tool_axis{0, 0, 1};
  bool tool_in_contact = false;
  double last_refit = -1e9, last_progress = 0;
  std::int64_t last_state_frame_ns = 0;

  Impl(mesh::Scene s, Options o, ht::Transport& bus, dds::StatePublisher* dds)
      : scene(std::move(s)), opt(std::move(o)), req(requirements_of(scene, opt.tool)), physics(scene),
        link(bus, opt.profile == "classic" ? hp::Profile::kClassic : hp::Profile::kFd, req, scene.file, opt.bus,
             opt.handshake_timeout, clock, st),
        patches(scene, physics, search, link, req, PatchManagerConfig{opt.approach, 0.02, opt.ring_rate, 0.03, 0.1}, st),
        cuts(scene, physics, req, st), meter(scene, req, physics.config(), opt.force_log, st), feed(dds, scene) {
    std::vector<std::span<const mesh::Vec3d>> views;
    for (std::size_t i = 0; i < physics.object_count(); ++i) views.push_back(physics.positions(i));
    search.build(scene, views);
    patches.on_download([this](DownloadKind k, std::uint8_t id) {
      meter.on_download(k, id);
      cuts.note_download(clock.now());
      feed.patch(patches.patch(), patches.object(), clock.now());
    });
    if (opt.force_report_rate > 0) {
      link.write_at_handshake(hp::Register::kForceReportRate, static_cast<std::uint32_t>(opt.force_report_rate));
    }
    st.faces_start = st.faces_now = total_faces(scene);
    st.nodes_start = st.nodes_now = total_nodes(scene);
  }

  static void log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }

  // ---- the run-time stability guard ----
  // The propagator checks every step (physics propagation.hpp, "Run-time guards") and rolls a blown-up one
  // back to the last good state before it returns, so what the patch, the ring and the mesh read is never
  // non-finite nor outside the scene's bounds; the host counts and logs what the guard caught.
  struct GuardCount {
    int non_finite = 0, energy = 0, bounds = 0;
  };
  static constexpr std::uint64_t kGuardLogLines = 10;  // then only counted (the summary has them all)
  GuardCount guard_count(std::size_t o) {
    const physics::PropagationStats& ps = physics.body(o).prop->stats();
    return {ps.non_finite_events, ps.energy_growth_events, ps.out_of_bounds_events};
  }
  void note_guard(std::size_t o, const GuardCount& before) {
    const GuardCount now = guard_count(o);
    const auto grew = [](int a, int b) { return static_cast<std::uint64_t>(std::max(0, a - b)); };
    const std::uint64_t nf = grew(now.non_finite, before.non_finite), eg = grew(now.energy, before.energy),
                        ob = grew(now.bounds, before.bounds);
    if (nf + eg + ob == 0) return;
    const std::uint64_t seen = st.guard_non_finite + st.guard_energy_growth + st.guard_out_of_bounds;
    st.guard_non_finite += nf;
    st.guard_energy_growth += eg;
    st.guard_out_of_bounds += ob;
    const physics::PropagationStats& ps = physics.body(o).prop->stats();
    st.guard_switched_to_implicit = st.guard_switched_to_implicit || ps.switched_to_implicit;
    st.guard_last_event = ps.last_event;
    if (seen < kGuardLogLines) {
      log("unstable: stability guard in object '" + scene.objects[o].name + "' at propagation step " +
          std::to_string(st.propagation_steps + 1) + ": " + ps.last_event +
          (seen + 1 == kGuardLogLines ? " (further guard events only counted)" : ""));
    }
  }

  // ---- the board's messages ----
  void on_identified() override { patches.resend(); }

  void on_tool_state(const hp::ToolState& ts, std::int64_t) override {
    ++st.tool_states;
    const double t = clock.now();
    if (st.tool_states == 1) {
      st.first_tick = ts.tick;
      st.first_tick_wall = t;
    }
    st.last_tick = ts.tick;
    st.last_tick_wall = t;
    if (ts.tool != 0) {
      // A second tool (feature second_tool) is seen and published, but not driven: patch_download,
      // patch_state and ring_update carry no tool index, so the board holds one patch.
      ++st.other_tool_states;
      feed.tool(ts, t, false, -1);
      return;
    }
    tool_point = {ts.point[0], ts.point[1], ts.point[2]};
    tool_axis = {ts.axis[0], ts.axis[1], ts.axis[2]};
    tool_in_contact = (ts.flags & hp::tool_flags::kInContact) != 0;
    search.track_motion(tool_point, t);
    if (req.contact && link.identified() && !scene.objects.empty()) {
      // The grids follow the deformation at 10 Hz: nodes move with the tool, a few cm/s at most, so they stay
      // within the search's drift bound between refits.
      if (t - last_refit >= 0.1) {
        last_refit = t;
        search.refit();
      }
      if (patches.has_patch() &&
          cuts.advance(patches.object(), (ts.flags & hp::tool_flags::kCutting) != 0, tool_point, t)) {
        topology_changed(patches.object());
      }
      patches.on_tool_sample(t, tool_point, tool_axis, tool_in_contact);
    }
    feed.tool(ts, t, true, patches.has_patch() ? static_cast<std::int32_t>(patches.board_face()) : -1);
  }

  void on_patch_state(const hp::PatchState& ps, std::int64_t frame_ns) override {
    if (!patches.has_patch() || ps.patch_id != patches.patch_id()) return;  // a patch before the hand-off
    meter.on_patch_state_of(ps.patch_id);
    if (!patches.on_patch_state(ps)) return;
    ++st.patch_updates;
    const double t = clock.now();
    if (st.patch_updates == 1) st.patch_first_wall = t;
    st.patch_last_wall = t;
    last_state_frame_ns = frame_ns;
    // Block 310: the patch node positions are the originally displaced nodes X; one host step of loop 301
    // carries the displacement outward level by level (method 300, Fig. 6).
    const auto p0 = SessionClock::Clock::now();
    const GuardCount before = guard_count(patches.object());
    physics.propagate(patches.object(), patches.displaced_ids(), patches.displaced());
    note_guard(patches.object(), before);
    st.prop_time_s += SessionClock::seconds_since(p0);
    ++st.propagation_steps;
    st.propagation_peak_nodes = physics.peak_active_nodes();
    st.propagation_peak_level = physics.peak_level();
    if (patches.maybe_send_ring(t) && last_state_frame_ns > 0) {
      const double ms = static_cast<double>(ht::wall_clock_ns() - last_state_frame_ns) * 1e-6;
      st.latency_ms.add(ms);
      if (cuts.active(patches.object())) st.latency_cutting_ms.add(ms);
    }
    meter.step(ps.tick, t, patches, physics.positions(patches.object()), tool_point, tool_axis, tool_in_contact);
  }

  void on_force_report(const hp::ForceReport& fr) override {
    meter.on_force(fr, patches.has_patch(), tool_point);
    feed.force(fr, clock.now());
  }

  void on_contact_event(const hp::ContactEvent& ce) override {
    ++st.contact_events;
    const std::size_t o = patches.object();
    const mesh::Index face = patches.mesh_face(ce.patch_id, ce.face);
    if (ce.kind == hp::ContactKind::kContactMade || ce.kind == hp::ContactKind::kFaceChanged) {
      patches.on_board_face(ce.patch_id, ce.face);  // block 540 on the board: the face it renders now
      if (ce.kind == hp::ContactKind::kFaceChanged) meter.on_face_changed();
    }
    if (ce.kind == hp::ContactKind::kLeavingPatch) patches.on_leaving_patch(clock.now(), tool_point, tool_axis);
    if (ce.kind == hp::ContactKind::kContactLost && patches.has_patch()) {
      physics.release(o);
      if (cuts.end(o, "contact lost")) topology_changed(o);
    }
    feed.contact(ce, clock.now(), static_cast<std::uint32_t>(o),
                 face == mesh::kNone ? -1 : static_cast<std::int32_t>(face), tool_point);
  }

  void on_cut_event(const hp::CutEvent& ce) override {
    ++st.cut_events;
    if (!req.cutting) {
      log("cut event from the board while the scene has no cutting: ignored");
      return;
    }
    const std::size_t o = patches.object();
    const mesh::Index event_face = patches.mesh_face(ce.patch_id, ce.face);
    const mesh::Vec3d origin = patches.has_patch() ? patches.patch().origin : mesh::Vec3d{};
    if (ce.tool == 0 && patches.has_patch()) {
      if ((ce.kind == hp::CutKind::kCutStart || ce.kind == hp::CutKind::kFaceTransition) && !cuts.active(o)) {
        // The face under the tool now: the event's patch face belongs to the patch that ran when the board
        // sent it, which may be an older one after a re-download.
        mesh::Index face = event_face;
        const SceneHit h = search.find(tool_point, tool_axis, 0.03, 0.03);
        if (h.hit && h.object == o) face = h.face;
        if (face != mesh::kNone && cuts.begin(o, face, tool_point, clock.now())) topology_changed(o);
      }
      if (ce.kind == hp::CutKind::kCutStop && cuts.stop(o, clock.now())) topology_changed(o);
    }
    feed.cut(ce, clock.now(), static_cast<std::uint32_t>(o),
             event_face == mesh::kNone ? -1 : static_cast<std::int32_t>(event_face),
             origin + mesh::Vec3d{ce.point[0], ce.point[1], ce.point[2]});
  }

  // After a cut step: object o's physics (with the cut's new nodes as method 300's displaced set, [0115], so
  // the cut opens), its search and reference, the DDS topology, and the patch around the face under the tool.
  void topology_changed(std::size_t o) {
    const auto p0 = SessionClock::Clock::now();
    const auto nodes = cuts.displaced_nodes(o);
    const std::vector<std::uint32_t> displaced(nodes.begin(), nodes.end());
    for (const std::size_t q : physics.body_objects(o))
      if (q != o) physics.sync_mesh(q);
    physics.rebuild(o, displaced);
    // A rebuilt body moves the position views of all its objects.
    for (const std::size_t q : physics.body_objects(o))
      search.update(q, scene.objects[q].mesh, physics.positions(q), physics.last_change(q));
    meter.rebuild(o, physics.last_change(o).nodes);
    st.faces_now = total_faces(scene);
    st.nodes_now = total_nodes(scene);
    feed.topology();
    st.cut_rebuild_s += SessionClock::seconds_since(p0);
    const SceneHit h = search.find(tool_point, tool_axis, 0.03, 0.03);
    const bool had = patches.has_patch();
    patches.forget();  // the old patch's ids name nodes of the old topology
    if (h.hit) {
      (void)patches.download(h.object, h.face, DownloadKind::kCut);
    } else if (had && !cuts.current_faces(o).empty()) {
      (void)patches.download(o, cuts.current_faces(o).front(), DownloadKind::kCut);
    }
  }

  // ---- the loop ----
  void progress(double t) {
    if (!opt.progress || t - last_progress < 1.0) return;
    last_progress = t;
    const auto& f = meter.last_force();
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "t=%5.1fs board=%s tool=(%+.4f,%+.4f,%+.4f) patches=%llu handoffs=%llu states=%llu rings=%llu cuts=%llu "
                  "F=(%+.2f,%+.2f,%+.2f)N",
                  t, hp::to_string(link.board_state()), tool_point.x, tool_point.y, tool_point.z,
                  static_cast<unsigned long long>(st.downloads), static_cast<unsigned long long>(st.handoffs),
                  static_cast<unsigned long long>(st.patch_updates), static_cast<unsigned long long>(st.ring_updates),
                  static_cast<unsigned long long>(st.cut_events), f[0], f[1], f[2]);
    std::cerr << "progress: " << buf << "\n";
  }

  DeviceStatus device() const {
    return {st.identity,
            static_cast<std::uint8_t>(link.board_state()),
            link.board_faults(),
            rate(st.last_tick - st.first_tick, st.first_tick_wall, st.last_tick_wall),
            rate(st.patch_updates - 1, st.patch_first_wall, st.patch_last_wall),
            link.bus_load(),
            link.ready()};
  }

  RunStats run(const std::atomic<bool>& stop) {
    clock.start();
    feed.topology();
    const double deadline = opt.seconds > 0 ? opt.seconds : 1e18;
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        const double t = clock.now();
        if (t >= deadline) break;
        link.service(t);
        link.receive(std::chrono::microseconds(500), *this);
        feed.periodic(t, physics, device());
        progress(t);
      }
    } catch (const SessionError& e) {
      st.error = e.what();  // the run ends here; its measurements so far are still the summary's
    } catch (const std::exception& e) {
      // Any other failure of the loop ends the run the same way: the summary and recordings are still written.
      st.error = std::string("internal error: ") + e.what();
    }
    link.stop();
    cuts.measure_incision();
    st.wall_s = clock.now();
    return std::move(st);
  }
};

HostSession::HostSession(mesh::Scene scene, Options options, transport::Transport& bus, dds::StatePublisher* dds)
    : impl_(std::make_unique<Impl>(std::move(scene), std::move(options), bus, dds)) {
  auto& im = *impl_;
  const auto& sv = im.scene.solver;
  char num[32];
  std::snprintf(num, sizeof num, "%g", sv.min_displacement);
  std::string rule = std::string(", continue while a step moves > ") + num + " m";
  if (sv.min_force >= 0) {
    std::snprintf(num, sizeof num, "%g", sv.min_force);
    rule += std::string(" or the net force > ") + num + " N";
  }
  rule += sv.max_level > 0 ? ", up to level " + std::to_string(sv.max_level) : std::string(", no level cap");
  std::string e = "propagation (method 300, " + std::string(mesh::to_string(im.scene.solver.integrator)) + rule + ")";
  if (im.req.contact && !im.scene.tools.empty()) {
    e += ", contact search + patches for tool '" + im.scene.tools[im.req.tool].name + "' (" +
         im.scene.tools[im.req.tool].technique + ")";
  } else {
    e += ", no contact search (the scene has no tools)";
  }
  if (!im.scene.connector_springs.empty()) {
    e += ", layers (" + std::to_string(im.scene.connector_springs.size()) + " mesh-connecting springs, " +
         std::to_string(im.scene.objects.size()) + " objects propagating as " + std::to_string(im.physics.body_count()) +
         (im.physics.body_count() == 1 ? " body" : " bodies") + ", folded into the patch's home springs)";
  }
  e += im.req.cutting ? ", cutting (face subdivision, Figs. 18A-19H)" : ", no cutting";
  e += im.req.friction ? ", friction" : ", no friction";
  // The spring mechanisms a material switches on (each said once; what no material uses is not mentioned).
  double power = 0, ret = 0;
  bool half = false;
  for (const auto& o : im.scene.objects) {
    power = std::max(power, o.material.spring_power);
    ret = std::max(ret, o.material.return_scale);
    half = half || o.material.half_edge_springs;
  }
  if (power > 0) {
    std::snprintf(num, sizeof num, "%g", power);
    e += std::string(", power-law springs (p = ") + num + ", [0130])";
  }
  if (ret > 0) {
    std::snprintf(num, sizeof num, "%g", ret);
    e += std::string(", return half-spring feedback (x") + num + ", claims 10-12, 40-44)";
  }
  if (half) e += ", half-edge springs (k_s/2 each, [0067])";
  e += im.feed.on() ? ", DDS" : ", no DDS";
  im.enabled = e;
  im.st.enabled = e;
  if (im.req.cutting) {
    for (const auto& o : im.scene.objects) {
      const double t = o.material.cut_force_threshold;
      if (t > 0 && (im.st.cut_threshold_n == 0 || t < im.st.cut_threshold_n)) im.st.cut_threshold_n = t;
    }
  }
  if (!im.scene.tools.empty()) im.st.technique = im.scene.tools[im.req.tool].technique;
  im.st.integrator = std::string(physics::to_string(im.physics.config().integrator));
  im.st.substeps = im.physics.config().substeps;
  im.st.step_bound_s = im.physics.body_count() > 0 ? im.physics.body(0).prop->step_bound()
                                                   : std::numeric_limits<double>::infinity();
}

HostSession::~HostSession() = default;

RunStats HostSession::run(const std::atomic<bool>& stop) { return impl_->run(stop); }

const std::string& HostSession::enabled() const { return impl_->enabled; }

}  // namespace hapticsim::app
