// The host step's time broken down at 1 kHz on 10k- and 100k-node grids: contact search
// (the free-tool search: SceneContact, the running host's broad phase, with the brute-force line test over
// every face as its baseline in the same run, and the broad phase's refit, which the host runs at 10 Hz), propagation (block 310 displace of a 12-node patch + one step
// of loop 301 on the active set), bus I/O (a patch_state update decoded from a loopback transport and a
// ring update encoded and sent), DDS (one positions sample; the host sends it at 60 Hz, so its per-step
// share is 60/1000 of that). Baseline measured in the same run: one propagation step in full-mesh mode
// (every node every iteration), which is what a host without method 300's active set would pay.
// A tiny harness (no timing assertions anywhere): median of repeated runs, printed as a table.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "hapticsim/app/scene_contact.hpp"
#include "hapticsim/app/patch_builder.hpp"
#include "hapticsim/dds/state_publisher.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "protocol/node_stream.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/transport.hpp"
#include "transport/loopback.hpp"
#include "hapticsim/cli.hpp"

using namespace hapticsim;
using Clock = std::chrono::steady_clock;

namespace {

template <typename Fn>
double median_us(int reps, Fn&& fn) {
  std::vector<double> t;
  t.reserve(static_cast<std::size_t>(reps));
  for (int i = 0; i < reps; ++i) {
    const auto a = Clock::now();
    fn(i);
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
  }
  std::nth_element(t.begin(), t.begin() + reps / 2, t.end());
  return t[static_cast<std::size_t>(reps / 2)];
}

struct Row {
  std::size_t nodes;
  double contact, brute, refit, prop, bus, dds, full;
  std::size_t candidates;
};

Row run(unsigned side, dds::StatePublisher* pub) {
  const auto surf = mesh::make_grid(side, side, 0.2, 0.2);
  mesh::SceneObject ob;
  ob.name = "grid";
  ob.material.ks = 50;
  ob.material.kd = 0.1;
  ob.material.home_ks = 10;
  ob.mesh = mesh::build_mesh(surf.nodes, surf.faces, ob.material);
  std::vector<mesh::SceneObject> objects;
  objects.push_back(ob);
  const mesh::Mesh& m = objects[0].mesh;
  physics::Material pm;
  pm.node_mass = 1e-3;
  pm.edge_ks = 50;
  pm.edge_kd = 0.1;
  pm.home_ks = 10;
  pm.home_kd = 0.05;
  auto sys = physics::build_spring_system(m.home, m.face_nodes, pm);
  auto sys_full = sys;
  physics::PropagationConfig pc;
  pc.groups[0].min_displacement = 1e-7;
  physics::Propagator prop(sys, pc);
  physics::PropagationConfig pf = pc;
  pf.mode = physics::PropagationMode::kFullMesh;
  physics::Propagator full(sys_full, pf);

  const mesh::Vec3d tool{0.001, 0.0013, 0.004};
  const mesh::Vec3d up{0, 0, 1};
  std::vector<std::span<const mesh::Vec3d>> views{std::span<const mesh::Vec3d>(sys.position)};
  mesh::Scene scene;
  scene.objects = objects;
  app::SceneContact search;
  search.build(scene, views);
  const auto hit = search.find(tool, up, 0.02, 0.006);
  app::PatchBuilder builder;
  const auto patch = builder.build(m, hit.hit ? hit.face : 0, app::PatchSpec{.patch_id = 1, .features = protocol::feature_bits::kPushFace});
  std::vector<std::uint32_t> ids(patch.board_nodes.begin(), patch.board_nodes.end());
  std::vector<physics::Vec3d> pos(ids.size());

  Row r{m.node_count(), 0, 0, 0, 0, 0, 0, 0, 0};
  // The free tool wanders over the grid: a different query point each call.
  auto wander = [&](int i) { return tool + mesh::Vec3d{0.0007 * (i % 37), 0.0005 * (i % 53), 0}; };
  r.contact = median_us(401, [&](int i) { (void)search.find(wander(i), up, 0.02, 0.006); });
  (void)search.find(tool, up, 0.02, 0.006);
  r.candidates = search.last_candidates();
  std::vector<contact::Triangle> tris;
  for (const auto& f : m.face_nodes) {
    tris.push_back({static_cast<std::int32_t>(f[0]), static_cast<std::int32_t>(f[1]), static_cast<std::int32_t>(f[2])});
  }
  const contact::SurfaceView view{sys.position, tris};
  r.brute = median_us(21, [&](int i) { (void)contact::find_contact_brute(view, wander(i), up, 0.02, nullptr, 0.006); });
  r.refit = median_us(21, [&](int) { search.refit(); });
  auto press = [&](int i) {
    const double depth = 0.002 * std::min(1.0, (i + 1) / 200.0);  // a press ramp over 200 ms
    for (std::size_t k = 0; k < ids.size(); ++k) pos[k] = m.home[ids[k]] - physics::Vec3d{0, 0, k < 3 ? depth : depth * 0.5};
  };
  r.prop = median_us(400, [&](int i) {
    press(i);
    prop.displace(ids, pos);
    prop.step();
  });
  r.full = median_us(21, [&](int i) {
    press(i);
    full.displace(ids, pos);
    full.step();
  });

  transport::LoopbackBus lb;
  auto board = lb.connect(4096);
  auto host = lb.connect(4096);
  protocol::Reassembler<2, protocol::PatchDownload::kMaxSize> rx(protocol::Profile::kFd, 50000);
  std::array<transport::CanFrame, 64> frames{};
  std::uint8_t tid = 0;
  auto to_can = [](const protocol::Frame& f) {
    transport::CanFrame c{};
    c.id = f.id;
    c.len = f.len;
    c.flags = transport::kFlagFd | transport::kFlagBrs;
    std::copy(f.data.begin(), f.data.begin() + f.len, c.data.begin());
    return c;
  };
  r.bus = median_us(400, [&](int) {
    protocol::PatchState ps{};
    ps.patch_id = 1;
    ps.count = static_cast<std::uint8_t>(std::min<std::size_t>(19, ids.size()));
    (void)protocol::send(ps, protocol::Profile::kFd, tid, [&](const protocol::Frame& f) { (void)board->send(to_can(f)); });
    host->poll(std::chrono::microseconds(0));
    const std::size_t n = host->receive(frames);
    for (std::size_t i = 0; i < n; ++i) {
      const auto fr = rx.feed(static_cast<std::uint16_t>(frames[i].id), std::span<const std::uint8_t>(frames[i].data.data(), frames[i].len), 0);
      if (fr.complete) (void)protocol::decode_any(fr.id, fr.payload, [](const auto&) {});
    }
    protocol::RingUpdate u{};
    std::array<std::array<float, 3>, 19> d{};
    u.count = static_cast<std::uint8_t>(std::min<std::size_t>(19, patch.ring_nodes.size()));
    u.scale = protocol::pack_node_deltas(std::span<const std::array<float, 3>>(d.data(), u.count), std::span<protocol::NodeDelta>(u.nodes.data(), u.count));
    (void)protocol::send(u, protocol::Profile::kFd, tid, [&](const protocol::Frame& f) { (void)host->send(to_can(f)); });
    board->poll(std::chrono::microseconds(0));
    (void)board->receive(frames);
  });
  if (pub != nullptr) {
    std::vector<float> xyz(3 * sys.node_count());
    r.dds = median_us(21, [&](int i) {
      for (std::size_t k = 0; k < sys.node_count(); ++k) {
        xyz[3 * k] = static_cast<float>(sys.position[k].x);
        xyz[3 * k + 1] = static_cast<float>(sys.position[k].y);
        xyz[3 * k + 2] = static_cast<float>(sys.position[k].z);
      }
      (void)pub->publish_positions(0, 0, static_cast<std::uint64_t>(i), xyz);
    });
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::no_options(argc, argv, "hapticsim-app-bench",
                             "usage: hapticsim-app-bench\n"
                             "The host step's time at 1 kHz on 10k- and 100k-node grids (contact search, propagation,\n"
                             "bus I/O, DDS positions), median us per call, with a full-mesh propagation baseline\n"
                             "measured in the same run. Publishes on DDS domain 201 (loopback). No options.\n"
                             "exit status: 0 done, 1 DDS could not start, 2 bad command line (one line on stderr).\n");
  dds::PublisherOptions po;
  po.domain_id = 231 - 30;  // a domain no test uses
  std::string err;
  auto pub = dds::StatePublisher::create(po, &err);
  if (!pub) std::fprintf(stderr, "DDS unavailable (%s): DDS column is 0\n", err.c_str());
  std::printf("host step at 1 kHz, median us per call (DDS positions once per 60 Hz frame; share per 1 ms step = /16.7;\n"
              "broad-phase refit at 10 Hz: share per step = /100)\n");
  std::printf("| nodes | contact search, broad phase (faces tested) | baseline: brute force | grid/brute | refit | "
              "propagation (active set) | bus I/O | DDS positions | step total in contact | step total free | "
              "baseline: full-mesh propagation | active/full |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (unsigned side : {100u, 317u}) {
    const Row r = run(side, pub.get());
    const double total = r.prop + r.bus + r.dds * 60.0 / 1000.0;
    const double free_total = r.contact + r.refit / 100.0 + r.bus + r.dds * 60.0 / 1000.0;
    std::printf("| %zu | %.1f (%zu) | %.1f | %.4f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.3f |\n", r.nodes,
                r.contact, r.candidates, r.brute, r.brute > 0 ? r.contact / r.brute : 0.0, r.refit, r.prop, r.bus, r.dds,
                total, free_total, r.full, r.full > 0 ? r.prop / r.full : 0.0);
  }
  return 0;
}
