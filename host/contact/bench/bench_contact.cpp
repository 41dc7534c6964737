// hapticsim-contact-bench [csv_path]
//  1. Global contact query (blocks 520-530) on 100k and 1M faces: broad phase against brute force.
//  2. Cost of one method 600 iteration per technique for patches of 7 to 64 free nodes, float and
//     double, against one net-force pass over the same patch (the baseline).
//  3. Force error of a bounded number of iterations against a fully converged solve, with run time
//     (also written as CSV rows for the error-vs-run-time report).
//  4. The whole mesh: the force of a press with a rigid ring, and after N ticks of method 300 through
//     host/physics (PhysicsBridge), against the converged full-mesh reference (FullMeshReference),
//     with run time. Rows 2-4 go to the CSV, which tools/hapticsim/reports joins into the
//     error-vs-run-time report.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "hapticsim/contact/contact_search.hpp"
#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/physics_bridge.hpp"
#include "hapticsim/contact/spring_mesh.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/cli.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;
using Clock = std::chrono::steady_clock;

namespace {

volatile double g_sink = 0;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

hcn::SpringMesh bumpy(int n, double h) {
  hcn::SpringMesh m = hcn::make_grid_mesh(n, n, h, 0, 100, 10, 1e-3);
  for (std::size_t i = 0; i < m.position.size(); ++i) {
    const double x = m.position[i].x / h, y = m.position[i].y / h;
    m.position[i].z = 0.3 * h * std::sin(0.37 * x) * std::cos(0.23 * y);
  }
  m.home = m.position;
  return m;
}

void global_query() {
  std::printf("\n== Global contact query (blocks 520-530): uniform grid vs brute force ==\n");
  std::printf("%10s %12s %14s %14s %12s %10s %8s\n", "faces", "build_ms", "grid_us/query", "brute_us/query", "speedup",
              "cand_faces", "agree");
  for (const int n : {224, 708}) {
    const double h = 0.001;
    const hcn::SpringMesh m = bumpy(n, h);
    const hcn::SurfaceView view = m.current();
    hcn::ContactSearch search;
    auto t0 = Clock::now();
    search.build(view);
    const double build = seconds_since(t0);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0.05, 0.95);
    const int brute_q = n > 300 ? 10 : 40, grid_q = 4000;
    std::vector<hcn::Vec3> tips;
    for (int q = 0; q < grid_q; ++q) tips.push_back({u(rng) * n * h, u(rng) * n * h, -0.4 * h});
    const hcn::Vec3 axis{0, 0, 1};
    hc::MotionBoxParams<double> bp;
    bp.base_half_extent = search.longest_edge();
    const hc::Vec3<double> vel{0.05, 0.02, 0};  // a tool moving at 5 cm/s
    std::size_t cand = 0;
    std::vector<std::int32_t> grid_face(tips.size());
    t0 = Clock::now();
    for (int q = 0; q < grid_q; ++q) {
      const auto box = hc::motion_box(tips[static_cast<std::size_t>(q)], vel, bp);
      const auto hit = search.find(view, box, tips[static_cast<std::size_t>(q)], axis, 0.01);
      grid_face[static_cast<std::size_t>(q)] = hit.face;
      cand += search.candidate_faces().size();
    }
    const double grid_t = seconds_since(t0) / grid_q;
    int agree = 0;
    t0 = Clock::now();
    for (int q = 0; q < brute_q; ++q) {
      const auto hit = hcn::find_contact_brute(view, tips[static_cast<std::size_t>(q)], axis, 0.01);
      agree += hit.face == grid_face[static_cast<std::size_t>(q)] ? 1 : 0;
    }
    const double brute_t = seconds_since(t0) / brute_q;
    std::printf("%10zu %12.1f %14.2f %14.1f %11.0fx %10.1f %5d/%d\n", m.triangles.size(), build * 1e3, grid_t * 1e6,
                brute_t * 1e6, brute_t / grid_t, static_cast<double>(cand) / grid_q, agree, brute_q);
  }
}

// A patch of `free_count` free nodes: the grid nodes nearest the centre, the nodes joined to them
// by a spring as the fixed ring, every spring touching a free node, every face among these nodes.
template <typename T>
using BenchPatch = hc::Patch<T, 160, 640, 320>;

template <typename T>
int make_patch(BenchPatch<T>& p, int free_count, hc::Technique, T h) {
  const int n = 13;  // 14 x 14 nodes
  const hcn::SpringMesh m = hcn::make_grid_mesh(n, n, static_cast<double>(h), 0, 100, 10, 1e-3);
  const hcn::Vec3 c{6.4 * static_cast<double>(h), 6.3 * static_cast<double>(h), 0};
  std::vector<std::pair<double, int>> d;
  for (std::size_t i = 0; i < m.position.size(); ++i) d.push_back({hc::norm(m.position[i] - c), static_cast<int>(i)});
  std::sort(d.begin(), d.end());
  std::vector<int> local(m.position.size(), -1);
  std::vector<char> is_free(m.position.size(), 0);
  for (int k = 0; k < free_count; ++k) is_free[static_cast<std::size_t>(d[static_cast<std::size_t>(k)].second)] = 1;
  p.clear();
  auto add = [&](int g, bool fixed) {
    if (local[static_cast<std::size_t>(g)] >= 0) return;
    hc::NodeInit<T> ni;
    ni.position = hc::vec_cast<T>(m.position[static_cast<std::size_t>(g)]);
    ni.home = ni.position;
    ni.mass = T(1e-3);
    ni.home_spring = {T(10), T(0), T(0)};
    ni.fixed = fixed;
    ni.id = g;
    int idx = -1;
    (void)p.add_node(ni, &idx);
    local[static_cast<std::size_t>(g)] = idx;
  };
  for (int k = 0; k < free_count; ++k) add(d[static_cast<std::size_t>(k)].second, false);
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    const int a = m.edges[e][0], b = m.edges[e][1];
    if (is_free[static_cast<std::size_t>(a)] || is_free[static_cast<std::size_t>(b)]) {
      add(a, !is_free[static_cast<std::size_t>(a)]);
      add(b, !is_free[static_cast<std::size_t>(b)]);
      const auto& pr = m.edge_params[e];
      (void)p.add_spring(local[static_cast<std::size_t>(a)], local[static_cast<std::size_t>(b)],
                         {T(pr.ks), T(pr.kd), T(pr.rest)});
    }
  }
  int centre_face = -1;
  for (std::size_t f = 0; f < m.triangles.size(); ++f) {
    const auto& t = m.triangles[f];
    if (local[static_cast<std::size_t>(t[0])] < 0 || local[static_cast<std::size_t>(t[1])] < 0 ||
        local[static_cast<std::size_t>(t[2])] < 0)
      continue;
    (void)p.add_face(local[static_cast<std::size_t>(t[0])], local[static_cast<std::size_t>(t[1])],
                     local[static_cast<std::size_t>(t[2])], T(0), static_cast<int>(f));
  }
  p.finalize();
  (void)centre_face;
  return free_count;
}

const char* name(hc::Technique t) {
  return t == hc::Technique::kStickyNode ? "sticky_node" : (t == hc::Technique::kShrinkFace ? "shrink_face" : "push_face");
}

template <typename T>
struct Press {
  BenchPatch<T> p;
  hc::ContactState<T, BenchPatch<T>::kMaxNodes> st;
  hc::TechniqueParams<T> prm;
  hc::ContactInput<T> in;
  bool ok = false;

  Press(int free_count, hc::Technique tech, T depth) {
    const T h = T(0.01);
    make_patch(p, free_count, tech, h);
    prm.technique = tech;
    in.tool_point = {T(6.4) * h, T(6.3) * h, -depth};
    const hc::Vec3<T> up{T(0), T(0), T(1)};
    const auto tr = hc::track_contact(p, -1, in.tool_point, up, tech == hc::Technique::kPushFace, T(1));
    ok = tr.in_contact;
    in.face = tr.face;
    for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
  }
};

template <typename T>
void iteration_cost(const char* scalar, std::FILE* csv) {
  for (const int nodes : {7, 16, 32, 64}) {
    for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
      Press<T> b(nodes, tech, T(0.003));
      if (!b.ok) continue;
      b.prm.max_iterations = 1;
      b.prm.propagation = hc::Propagation::kOnePassPerIteration;
      for (int w = 0; w < 50; ++w) (void)hc::method600(b.p, b.st, b.in, b.prm);  // reach the steady state
      // The machine is shared: the fastest of several batches is the cost, the rest is others' load.
      const int reps = 500, batches = 8;
      double it = 1e9, base = 1e9;
      for (int batch = 0; batch < batches; ++batch) {
        auto t0 = Clock::now();
        for (int r = 0; r < reps; ++r) g_sink = g_sink + static_cast<double>(hc::method600(b.p, b.st, b.in, b.prm).normal);
        it = std::min(it, seconds_since(t0) / reps);
        // Baseline: one net-force evaluation of every free node of the same patch.
        t0 = Clock::now();
        for (int r = 0; r < reps; ++r) {
          hc::Vec3<T> acc{};
          for (int i = 0; i < b.p.node_count; ++i)
            if (!b.p.fixed[i]) acc += hc::static_net_force(b.p, i, b.p.pos[i]);
          g_sink = g_sink + static_cast<double>(acc.z);
        }
        base = std::min(base, seconds_since(t0) / reps);
      }
      std::printf("%8s %6d %6d %8d %12s %14.3f %16.3f %8.2f\n", scalar, nodes, b.p.node_count, b.p.spring_count,
                  name(tech), it * 1e6, base * 1e6, it / base);
      std::fprintf(csv, "iteration_cost,%s,one_pass,%s,%d,1,%.6g,,,,,%.6g\n", name(tech), scalar, nodes, it, base);
    }
  }
}

template <typename T>
void error_vs_iterations(const char* scalar, std::FILE* csv) {
  const T depth = T(0.003);
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    // Converged reference (double-converged: many ticks of the full loop).
    Press<T> ref(32, tech, depth);
    ref.prm.max_iterations = 500;
    ref.prm.tolerance = T(1e-9);
    ref.prm.relax.stop_displacement = std::is_same_v<T, float> ? T(1e-8) : T(1e-11);
    ref.prm.relax.max_passes = 2000;
    hc::ContactOutput<T> conv;
    for (int k = 0; k < 20; ++k) conv = hc::method600(ref.p, ref.st, ref.in, ref.prm);
    const double f_ref = static_cast<double>(conv.normal);
    for (const auto variant : {hc::Propagation::kOnePassPerIteration, hc::Propagation::kFullLoop}) {
      for (const int iters : {1, 2, 4, 8, 16, 32}) {
        const int reps = variant == hc::Propagation::kFullLoop ? 6 : 60;
        double f = 0, t = 1e9;  // fastest repetition (shared machine)
        for (int r = 0; r < reps; ++r) {
          Press<T> b(32, tech, depth);  // fresh, undeformed patch: the first tick of a contact
          b.prm.max_iterations = iters;
          b.prm.tolerance = T(0);  // run exactly `iters` iterations
          b.prm.propagation = variant;
          b.prm.relax.stop_displacement = std::is_same_v<T, float> ? T(1e-8) : T(1e-10);
          b.prm.relax.max_passes = 200;
          const auto t0 = Clock::now();
          const auto out = hc::method600(b.p, b.st, b.in, b.prm);
          t = std::min(t, seconds_since(t0));
          f = static_cast<double>(out.normal);
        }
        const double err = std::fabs(f - f_ref);
        const char* vname = variant == hc::Propagation::kFullLoop ? "full_loop" : "one_pass";
        std::printf("%8s %12s %10s %6d %12.3f %12.6f %12.6f %10.2e %9.3f\n", scalar, name(tech), vname, iters, t * 1e6, f,
                    f_ref, err, 100.0 * err / std::fabs(f_ref));
        std::fprintf(csv, "contact_technique,%s,%s,%s,32,%d,%.6g,%.9g,%.9g,%.6g,%.6g,\n", name(tech), vname, scalar, iters,
                     t, f, f_ref, err, 100.0 * err / std::fabs(f_ref));
      }
    }
  }
}

// The press of the physics-bridge tests on a 24 x 24 grid of 5 mm cells (625 nodes).
hapticsim::mesh::Mesh bench_tissue() {
  hapticsim::mesh::Material mat;
  mat.node_mass = 5e-4;
  mat.ks = 80;
  mat.kd = 0.2;
  mat.home_ks = 20;
  mat.home_kd = 0.1;
  const auto g = hapticsim::mesh::make_grid(24, 24, 0.12, 0.12);
  return hapticsim::mesh::build_mesh(g.nodes, g.faces, mat, {});
}

void whole_mesh(std::FILE* csv) {
  namespace hp = hapticsim::physics;
  const hapticsim::mesh::Mesh m = bench_tissue();
  const hcn::Vec3 tip{0.0012, 0.0009, -0.003}, up{0, 0, 1};
  const double dt = 5e-4;
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    hcn::SessionParams sp;
    sp.technique.technique = tech;
    sp.technique.max_iterations = 200;
    sp.technique.tolerance = 1e-11;
    sp.technique.relax.stop_displacement = 1e-12;
    sp.technique.relax.max_passes = 2000;
    // Reference: the converged whole mesh.
    hcn::SpringMesh ref_mesh = hcn::spring_mesh_from(m);
    hcn::ContactWorld ref_world(ref_mesh, m);
    hcn::FullMeshReference ref(ref_mesh, ref_world, hp::from_mesh(m));
    hcn::ToolPointSession rs(sp);
    auto t0 = Clock::now();
    const hcn::ReferenceSample q = ref.sample(rs, tip, up, dt);
    const double t_ref = seconds_since(t0);
    const double f_ref = q.point.out.normal;
    int free_nodes = 0;
    for (int i = 0; i < rs.patch().node_count; ++i) free_nodes += rs.patch().fixed[i] ? 0 : 1;
    auto row = [&](const char* variant, int ticks, double t, double f) {
      const double err = std::fabs(f - f_ref);
      std::printf("%12s %14s %6d %12.1f %12.6f %12.6f %10.2e %9.3f\n", name(tech), variant, ticks, t * 1e6, f, f_ref, err,
                  100.0 * err / f_ref);
      std::fprintf(csv, "whole_mesh,%s,%s,double,%d,%d,%.6g,%.9g,%.9g,%.6g,%.6g,%.6g\n", name(tech), variant,
                   free_nodes, ticks, t, f, f_ref, err, 100.0 * err / f_ref, t_ref);
    };
    row("reference", q.rounds, t_ref, f_ref);
    // Rigid ring: the technique converged on the region patch, nothing beyond it moves.
    {
      hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
      hcn::ContactWorld world(mesh, m);
      hcn::ToolPointSession s(sp);
      t0 = Clock::now();
      const auto r = world.tick(s, tip, up, dt);
      row("rigid_ring", 1, seconds_since(t0), r.out.normal);
    }
    // Method 300 through host/physics: N ticks of (technique on the patch + one host step of propagation).
    for (const int ticks : {1, 4, 16, 64, 256}) {
      hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
      hcn::ContactWorld world(mesh, m);
      hp::PropagationConfig cfg;
      cfg.dt = dt;
      cfg.groups[0].min_displacement = 1e-9;
      hcn::PhysicsBridge bridge(mesh, hp::from_mesh(m), cfg);
      bridge.attach(world);
      hcn::ToolPointSession s(sp);
      hcn::PointResult r;
      t0 = Clock::now();
      for (int k = 0; k < ticks; ++k) r = world.tick(s, tip, up, dt);
      row("method300", ticks, seconds_since(t0), r.out.normal);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // rows appear as they are measured
  constexpr const char* kProg = "hapticsim-contact-bench";
  hapticsim::cli::help_on_request(argc, argv,
                                  "usage: hapticsim-contact-bench [CSV_PATH]\n"
                                  "Global contact query (grid against brute force), method 600 iteration cost per technique, force\n"
                                  "error (N, %) against a converged solve with run time (s), and the whole mesh under method 300.\n"
                                  "  CSV_PATH   the error-vs-run-time rows (default contact_error_vs_runtime.csv)\n"
                                  "exit status: 0 done, 1 the CSV cannot be written, 2 bad command line (one line on stderr).\n");
  if (argc > 2) hapticsim::cli::usage_error(kProg, std::string("unexpected argument '") + argv[2] + "'");
  if (argc > 1 && argv[1][0] == '-') hapticsim::cli::usage_error(kProg, std::string("unknown option '") + argv[1] + "'");
  const std::string csv_path = argc > 1 ? argv[1] : "contact_error_vs_runtime.csv";
  std::FILE* csv = std::fopen(csv_path.c_str(), "w");
  if (csv == nullptr) {
    std::fprintf(stderr, "%s: cannot write %s\n", kProg, csv_path.c_str());
    return 1;
  }
  std::fprintf(csv,
               "study,technique,variant,scalar,free_nodes,iterations,run_time_s,force_N,reference_N,error_N,error_pct,"
               "baseline_s\n");
  global_query();

  std::printf("\n== One method 600 iteration (one-pass propagation) vs one net-force pass over the patch ==\n");
  std::printf("%8s %6s %6s %8s %12s %14s %16s %8s\n", "scalar", "free", "nodes", "springs", "technique", "iteration_us",
              "force_pass_us", "ratio");
  iteration_cost<float>("float", csv);
  iteration_cost<double>("double", csv);

  std::printf("\n== Normal force after a bounded number of iterations (first tick of a 3 mm press, 32 free nodes) ==\n");
  std::printf("%8s %12s %10s %6s %12s %12s %12s %10s %9s\n", "scalar", "technique", "variant", "iters", "time_us",
              "force_N", "converged_N", "error_N", "error_%");
  error_vs_iterations<float>("float", csv);
  error_vs_iterations<double>("double", csv);

  std::printf("\n== Whole mesh (625 nodes), 3 mm press: rigid ring and N ticks of method 300 vs the converged full mesh ==\n");
  std::printf("%12s %14s %6s %12s %12s %12s %10s %9s\n", "technique", "variant", "ticks", "time_us", "normal_N",
              "reference_N", "error_N", "error_%");
  whole_mesh(csv);
  std::fclose(csv);
  std::printf("\nCSV rows written to %s\n", csv_path.c_str());
  return static_cast<int>(g_sink * 0.0);
}
