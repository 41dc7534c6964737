// A cut's face transition in the running host on 10k- and 100k-face grids: after every transition of one
// incision stroke (host/cutting's CutSession, 0.2 mm tool steps as the cut driver advances it), the time to
// bring the host's parts to the new topology, per transition, median and p99:
//   baseline (measured in the same run): what the host did before, everything again from the mesh:
//     MeshPhysics::rebuild_full (spring system + method-300 propagator), SceneContact::rebuild (triangles,
//     adjacency, grid, patch selection), the force reference's rebuild_full, and the patch built again;
//   incremental: MeshPhysics::rebuild (springs added, retired and updated at the changed nodes, the propagator
//     restarted on the same system), SceneContact::update, the reference's rebuild from the same change, and
//     the same patch build.
// Both paths see the same mesh after each transition (the session cuts one mesh; each path has its own
// physics, search and reference). A tiny harness (no timing assertions anywhere), printed as a table; the
// ratios are the result, absolute times depend on the machine's load.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "hapticsim/app/force_error_meter.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/patch_builder.hpp"
#include "hapticsim/app/scene_contact.hpp"
#include "hapticsim/cli.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"

using namespace hapticsim;
using Clock = std::chrono::steady_clock;

namespace {

double since_us(Clock::time_point a) { return std::chrono::duration<double, std::micro>(Clock::now() - a).count(); }

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

// One path's parts: the host physics, its search and its force reference, on the shared scene.
struct Host {
  app::MeshPhysics physics;
  app::SceneContact search;
  app::RunStats st;
  app::ForceErrorMeter meter;
  app::PatchBuilder builder;
  contact::PatchRegion region;
  Host(mesh::Scene& scene, const app::Requirements& req)
      : physics(scene), meter(scene, req, physics.config(), "", st) {
    std::vector<std::span<const mesh::Vec3d>> views{physics.positions(0)};
    search.build(scene, views);
  }
  std::size_t patch(const mesh::Scene& scene, mesh::Index face) {
    search.region(0, face, region);
    const auto bp = builder.build(scene.objects[0].mesh, region, app::PatchSpec{.patch_id = 1, .features = protocol::feature_bits::kPushFace});
    return bp.board_nodes.size();
  }
};

struct Row {
  std::size_t faces = 0, transitions = 0;
  double base_med = 0, base_p99 = 0, inc_med = 0, inc_p99 = 0;
};

// Transitions per stroke on both meshes (their faces differ in size): the same work per stroke, so the active set
// the cut's nodes leave moving (no propagation runs in between) is alike.
constexpr std::size_t kTransitions = 20;

Row run(unsigned side) {
  mesh::Scene scene;
  scene.file = "bench";
  mesh::SceneObject ob;
  ob.name = "grid";
  ob.material.ks = 50;
  ob.material.kd = 0.1;
  ob.material.home_ks = 10;
  ob.material.kr = 0.9;
  const auto surf = mesh::make_grid(side, side, 0.2, 0.2);
  ob.mesh = mesh::build_mesh(surf.nodes, surf.faces, ob.material);
  scene.objects.push_back(ob);
  scene.solver.min_displacement = 1e-7;
  app::Requirements req;
  req.contact = true;
  req.technique = core::Technique::kPushFace;
  Host base(scene, req), inc(scene, req);
  mesh::Mesh& m = scene.objects[0].mesh;
  Row r;
  r.faces = m.face_count();
  // The stroke: from near the centre, 3 cm along a slanted line, in 0.2 mm steps.
  const mesh::Vec3d start{0.0013, 0.0007, 0}, dir{0.96, 0.28, 0};
  mesh::Index face = 0;
  for (mesh::Index f = 0; f < m.face_count(); ++f) {
    const auto& c = m.face_nodes[f];
    const mesh::Vec3d ctr = (m.home[c[0]] + m.home[c[1]] + m.home[c[2]]) * (1.0 / 3);
    const auto& b = m.face_nodes[face];
    const mesh::Vec3d cb = (m.home[b[0]] + m.home[b[1]] + m.home[b[2]]) * (1.0 / 3);
    if (core::norm(ctr - start) < core::norm(cb - start)) face = f;
  }
  cutting::CutSession cut(m);
  cut.begin(face, start);
  std::vector<double> tb, ti;
  for (int k = 1; k <= 400 && r.transitions < kTransitions; ++k) {
    inc.physics.sync_mesh(0);  // the cut driver syncs the host physics into the mesh before each step
    const std::size_t nodes = m.node_count(), faces = m.face_count();
    const std::size_t n = cut.advance(start + dir * (2e-4 * k));
    if (n == 0 && nodes == m.node_count() && faces == m.face_count()) continue;
    ++r.transitions;
    const std::vector<std::uint32_t> displaced(cut.displaced_nodes().begin(), cut.displaced_nodes().end());
    const mesh::Index at = cut.current_faces().empty() ? 0 : cut.current_faces().front();
    auto a = Clock::now();
    base.physics.rebuild_full(0, displaced);
    base.search.rebuild(0, m, base.physics.positions(0));
    base.meter.rebuild_full(0);
    std::size_t p1 = base.patch(scene, at);
    tb.push_back(since_us(a));
    a = Clock::now();
    inc.physics.rebuild(0, displaced);
    inc.search.update(0, m, inc.physics.positions(0), inc.physics.last_change(0));
    inc.meter.rebuild(0, inc.physics.last_change(0).nodes);
    std::size_t p2 = inc.patch(scene, at);
    ti.push_back(since_us(a));
    if (p1 != p2) std::fprintf(stderr, "patch sizes differ at transition %zu: %zu vs %zu\n", r.transitions, p1, p2);
  }
  cut.end();
  r.base_med = quantile(tb, 0.5);
  r.base_p99 = quantile(tb, 0.99);
  r.inc_med = quantile(ti, 0.5);
  r.inc_p99 = quantile(ti, 0.99);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::no_options(argc, argv, "hapticsim-cut-transition-bench",
                             "usage: hapticsim-cut-transition-bench\n"
                             "A cut's face transition on 10k- and 100k-face grids: the host's parts brought to the new\n"
                             "topology after every transition of one stroke, rebuilt from the mesh (baseline, same run)\n"
                             "and updated locally; median and p99 us per transition. No options.\n"
                             "exit status: 0 done, 2 bad command line (one line on stderr).\n");
  std::printf("cut face transition: physics + contact search + force reference + patch, us per transition\n");
  std::printf("| faces | transitions | baseline: rebuild everything, median | p99 | incremental, median | p99 | "
              "incremental/rebuild (median) |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|\n");
  Row rows[2];
  int i = 0;
  for (unsigned side : {71u, 224u}) {
    const Row r = run(side);
    rows[i++] = r;
    std::printf("| %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.4f |\n", r.faces, r.transitions, r.base_med, r.base_p99,
                r.inc_med, r.inc_p99, r.base_med > 0 ? r.inc_med / r.base_med : 0.0);
  }
  std::printf("\n100k/10k cost ratio: rebuild median %.2f, incremental median %.2f (p99 %.2f)\n",
              rows[0].base_med > 0 ? rows[1].base_med / rows[0].base_med : 0.0,
              rows[0].inc_med > 0 ? rows[1].inc_med / rows[0].inc_med : 0.0,
              rows[0].inc_p99 > 0 ? rows[1].inc_p99 / rows[0].inc_p99 : 0.0);
  return 0;
}
