// A cut's face transition in the running host on 10k- and 100k-face grids: after every transition of three
// incision strokes (host/cutting's CutSession, 0.2 mm tool steps as the cut driver advances it, a few host
// propagation steps between two cut steps), the time of the host's whole per-transition path, per transition
// and per stage, median and p99:
//   sync: the physics into the mesh before the cut step; cut step: CutSession::advance (shared by both paths);
//   physics, search, meter (the force reference) and the patch built around the face under the tool.
//   baseline (measured in the same run): what the host did before, everything again from the mesh: every
//     node copied, MeshPhysics::rebuild_full (spring system + method-300 propagator), SceneContact::rebuild
//     (triangles, adjacency, grid, patch selection), the force reference's rebuild_full;
//   incremental: MeshPhysics::sync_mesh (the nodes that moved), MeshPhysics::rebuild (springs added, retired
//     and updated at the changed nodes, the propagator restarted on the same system), SceneContact::update,
//     the reference's rebuild from the same change.
// Both paths see the same mesh after each transition (the session cuts one mesh; each path has its own
// physics, search and reference). A tiny harness (no timing assertions anywhere), printed as tables; the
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

// The stages of one transition, in the order the host runs them.
enum Stage { kSync, kCut, kPhysics, kSearch, kMeter, kPatch, kStages };
constexpr const char* kStageName[kStages] = {"sync", "cut step", "physics", "search", "meter", "patch"};

struct Times {
  std::vector<double> total;
  std::vector<double> stage[kStages];
};

struct Row {
  std::size_t faces = 0, transitions = 0;
  Times base, inc;
  std::vector<double> moving, touched;  // the host propagator's active and touched nodes at each transition
  // The cut step (CutSession::advance) of each new session's first transition, and of its later ones (the baseline):
  // a first step that sized per-node arrays to the whole mesh would grow with the mesh, the later ones do not.
  std::vector<double> first_cut, later_cut;
};

// Transitions per stroke on both meshes (their faces differ in size): the same work per stroke, so the active set
// the cut's nodes leave moving is alike.
constexpr std::size_t kTransitions = 20;
constexpr int kStrokes = 3;
// Host steps between two cut steps: the patch's held node pressed, as the host propagates between them.
constexpr int kStepsBetween = 4;

void record(Times& t, const double (&us)[kStages]) {
  double sum = 0;
  for (int s = 0; s < kStages; ++s) {
    t.stage[s].push_back(us[s]);
    sum += us[s];
  }
  t.total.push_back(sum);
}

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
  std::vector<mesh::Vec3d> copy;  // the baseline's sync: every node copied, as the host did before
  for (int stroke = 0; stroke < kStrokes; ++stroke) {
    // The stroke: from near the centre, 3 cm along a slanted line, in 0.2 mm steps; the strokes lie 1 cm apart.
    const mesh::Vec3d start{0.0013, 0.0007 + 0.01 * stroke, 0}, dir{0.96, 0.28, 0};
    mesh::Index face = 0;
    for (mesh::Index f = 0; f < m.face_count(); ++f) {
      const auto& c = m.face_nodes[f];
      const mesh::Vec3d ctr = (m.home[c[0]] + m.home[c[1]] + m.home[c[2]]) * (1.0 / 3);
      const auto& b = m.face_nodes[face];
      const mesh::Vec3d cb = (m.home[b[0]] + m.home[b[1]] + m.home[b[2]]) * (1.0 / 3);
      if (core::norm(ctr - start) < core::norm(cb - start)) face = f;
    }
    inc.physics.sync_mesh(0);
    cutting::CutSession cut(m);
    cut.begin(face, start);
    std::size_t done = 0;
    for (int k = 1; k <= 400 && done < kTransitions; ++k) {
      const mesh::Vec3d tool = start + dir * (2e-4 * k);
      // The host's propagation between two cut steps: the node nearest the tool held 1 mm down.
      if (!cut.current_faces().empty()) {
        const auto& fc = m.face_nodes[cut.current_faces().front()];
        const std::uint32_t held = fc[0];
        const mesh::Vec3d at = m.home[held] + mesh::Vec3d{0, 0, -1e-3};
        for (int s = 0; s < kStepsBetween; ++s) inc.physics.propagate(0, std::span(&held, 1), std::span(&at, 1));
      }
      double tb[kStages] = {}, ti[kStages] = {};
      auto a = Clock::now();
      inc.physics.sync_mesh(0);  // the cut driver syncs the host physics into the mesh before each step
      ti[kSync] = since_us(a);
      a = Clock::now();
      const auto pos = inc.physics.positions(0);
      copy.assign(pos.begin(), pos.end());
      tb[kSync] = since_us(a);
      const std::size_t nodes = m.node_count(), faces = m.face_count();
      a = Clock::now();
      const std::size_t n = cut.advance(tool);
      ti[kCut] = tb[kCut] = since_us(a);
      if (n == 0 && nodes == m.node_count() && faces == m.face_count()) continue;
      ++done;
      (done == 1 ? r.first_cut : r.later_cut).push_back(ti[kCut]);
      const std::vector<std::uint32_t> displaced(cut.displaced_nodes().begin(), cut.displaced_nodes().end());
      const mesh::Index at = cut.current_faces().empty() ? 0 : cut.current_faces().front();
      a = Clock::now();
      base.physics.rebuild_full(0, displaced);
      tb[kPhysics] = since_us(a);
      a = Clock::now();
      base.search.rebuild(0, m, base.physics.positions(0));
      tb[kSearch] = since_us(a);
      a = Clock::now();
      base.meter.rebuild_full(0);
      tb[kMeter] = since_us(a);
      a = Clock::now();
      const std::size_t p1 = base.patch(scene, at);
      tb[kPatch] = since_us(a);
      r.moving.push_back(static_cast<double>(inc.physics.body(0).prop->active_nodes().size()));
      r.touched.push_back(static_cast<double>(inc.physics.body(0).prop->touched_nodes().size()));
      a = Clock::now();
      inc.physics.rebuild(0, displaced);
      ti[kPhysics] = since_us(a);
      a = Clock::now();
      inc.search.update(0, m, inc.physics.positions(0), inc.physics.last_change(0));
      ti[kSearch] = since_us(a);
      a = Clock::now();
      inc.meter.rebuild(0, inc.physics.last_change(0).nodes);
      ti[kMeter] = since_us(a);
      a = Clock::now();
      const std::size_t p2 = inc.patch(scene, at);
      ti[kPatch] = since_us(a);
      record(r.base, tb);
      record(r.inc, ti);
      ++r.transitions;
      if (p1 != p2) std::fprintf(stderr, "patch sizes differ at transition %zu: %zu vs %zu\n", r.transitions, p1, p2);
    }
    inc.physics.sync_mesh(0);
    cut.end();
    inc.physics.rebuild(0, {});
    inc.search.update(0, m, inc.physics.positions(0), inc.physics.last_change(0));
    inc.meter.rebuild(0, inc.physics.last_change(0).nodes);
    base.physics.rebuild_full(0, {});
    base.search.rebuild(0, m, base.physics.positions(0));
    base.meter.rebuild_full(0);
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::no_options(argc, argv, "hapticsim-cut-transition-bench",
                             "usage: hapticsim-cut-transition-bench\n"
                             "A cut's face transition on 10k- and 100k-face grids: the host's whole per-transition path\n"
                             "(sync, cut step, physics, search, force reference, patch) rebuilt from the mesh (baseline,\n"
                             "same run) and updated locally; median and p99 us per transition, and per stage. No options.\n"
                             "exit status: 0 done, 2 bad command line (one line on stderr).\n");
  Row rows[2];
  int i = 0;
  for (unsigned side : {71u, 224u}) rows[i++] = run(side);
  std::printf("cut face transition: sync + cut step + physics + contact search + force reference + patch, us per transition\n");
  std::printf("| faces | transitions | baseline: rebuild everything, median | p99 | incremental, median | p99 | "
              "incremental/rebuild (median) |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const double bm = quantile(r.base.total, 0.5), im = quantile(r.inc.total, 0.5);
    std::printf("| %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.4f |\n", r.faces, r.transitions, bm,
                quantile(r.base.total, 0.99), im, quantile(r.inc.total, 0.99), bm > 0 ? im / bm : 0.0);
  }
  for (const Row& r : rows)
    std::printf("%zu faces: the host propagator's nodes at a transition, median (p99): moving %.0f (%.0f), touched %.0f (%.0f)\n",
                r.faces, quantile(r.moving, 0.5), quantile(r.moving, 0.99), quantile(r.touched, 0.5), quantile(r.touched, 0.99));
  std::printf("\nper stage, median us (p99): baseline | incremental\n| faces |");
  for (const char* name : kStageName) std::printf(" %s |", name);
  std::printf("\n|---:|");
  for (int s = 0; s < kStages; ++s) std::printf("---:|");
  std::printf("\n");
  for (const Row& r : rows) {
    std::printf("| %zu |", r.faces);
    for (int s = 0; s < kStages; ++s) {
      std::printf(" %.1f (%.1f) \\| %.1f (%.1f) |", quantile(r.base.stage[s], 0.5), quantile(r.base.stage[s], 0.99),
                  quantile(r.inc.stage[s], 0.5), quantile(r.inc.stage[s], 0.99));
    }
    std::printf("\n");
  }
  // The mesh's own arrays grow by doubling when a cut first adds to them (a one-time copy per mesh, in its first
  // session); later sessions show what a new session alone costs.
  std::printf("\ncut step (CutSession::advance) of each new session's first transition against the later transitions, us\n");
  std::printf("| faces | first transition: session 1 | session 2 | session 3 | later transitions (baseline), median | p99 | "
              "sessions 2-3 / later (median) |\n|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const double lm = quantile(r.later_cut, 0.5);
    std::printf("| %zu |", r.faces);
    for (int k = 0; k < kStrokes; ++k)
      std::printf(" %.1f |", static_cast<std::size_t>(k) < r.first_cut.size() ? r.first_cut[static_cast<std::size_t>(k)] : 0.0);
    const std::vector<double> rest(r.first_cut.begin() + std::min<std::ptrdiff_t>(1, std::ssize(r.first_cut)), r.first_cut.end());
    std::printf(" %.1f | %.1f | %.2f |\n", lm, quantile(r.later_cut, 0.99), lm > 0 ? quantile(rest, 0.5) / lm : 0.0);
  }
  auto ratio = [&](const std::vector<double>& a, const std::vector<double>& b, double q) {
    const double x = quantile(a, q);
    return x > 0 ? quantile(b, q) / x : 0.0;
  };
  std::printf("\n100k/10k cost ratio: rebuild median %.2f, incremental median %.2f (p99 %.2f)\n",
              ratio(rows[0].base.total, rows[1].base.total, 0.5), ratio(rows[0].inc.total, rows[1].inc.total, 0.5),
              ratio(rows[0].inc.total, rows[1].inc.total, 0.99));
  return 0;
}
