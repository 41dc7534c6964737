// hapticsim-physics-report: runs the deformation-engine experiments and writes their raw results as
// CSV / JSON for tools/hapticsim/reports (which writes the Markdown tables and PNG plots).
//
//   hapticsim-physics-report [--out DIR] [--only error|stability|extreme] [--sizes 10000,100000] [--quick]
//
// error_vs_runtime.csv   poke scenes (grid and disc): every configuration's run time per step and its
//                        displacement and force errors against the Newton reference
// stability_map.csv      per integrator, k/m x dt x damping ratio: stable / bounded / diverged, with
//                        the theoretical bound
// extreme_cases.json     the extreme scenes and what happened in each
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "hapticsim/physics/energy.hpp"
#include "hapticsim/physics/oscillator_rig.hpp"
#include "hapticsim/physics/grid_meshes.hpp"
#include "hapticsim/physics/poke_metrics.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "hapticsim/physics/stability.hpp"
#include "hapticsim/cli.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

// Run times are the thread's CPU time: the machine the reports are made on is shared, and wall time
// would charge other processes' time slices to whichever step they preempted.
double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

namespace {

constexpr double kEdge = 1e-3;      // m
constexpr double kDepth = 1e-3;     // m, poke depth = one edge
constexpr double kHostDt = 1e-3;    // s, the host step (1 kHz)


std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct PokeScene {
  std::string name;
  hp::SpringSystem sys;
  std::uint32_t node = 0;
  Vec3d target{};
  hp::ReferenceResult ref;
  double ref_seconds = 0.0;
};

PokeScene make_scene(const std::string& kind, std::size_t nodes) {
  PokeScene sc;
  const hp::TriangleMesh m = kind == "grid" ? hp::make_grid_with_nodes(nodes, kEdge) : hp::make_disc_with_nodes(nodes, kEdge);
  sc.name = kind + "_" + std::to_string(m.positions.size());
  sc.sys = hp::build_spring_system(m.positions, m.triangles, hp::Material{}, {}, sc.name);
  sc.node = hp::nearest_node(m, {0, 0, 0});
  sc.target = sc.sys.home[sc.node] + Vec3d{0, 0, -kDepth};
  const std::uint32_t held[] = {sc.node};
  const Vec3d pos[] = {sc.target};
  const double t0 = thread_seconds();
  sc.ref = hp::solve_static_equilibrium(sc.sys, held, pos);
  sc.ref_seconds = thread_seconds() - t0;
  std::fprintf(stderr, "[report] %s: %zu nodes, %zu springs, reference %s in %d Newton steps (%.2f s), |F| = %.6g N\n",
               sc.name.c_str(), sc.sys.node_count(), sc.sys.spring_count(), sc.ref.converged ? "converged" : "NOT converged",
               sc.ref.iterations, sc.ref_seconds, hapticsim::core::norm(sc.ref.held_force));
  return sc;
}

struct ContinueRuleView {
  const hp::ContinueRule& r;
};

struct RunResult {
  std::uint64_t steps = 0;
  double seconds = 0.0;          // stepping only (error checks excluded)
  double time_to_1pct = -1.0;    // s of stepping until the RMS error first reached 1 % of the depth
  std::uint64_t steps_to_1pct = 0;
  hp::DisplacementError err;
  double force_err = 0.0;
  bool complete = false;
  std::size_t peak_active = 0;
  std::uint64_t node_iterations = 0;
  int events = 0;
  std::string integrator_used;
};

// Runs one configuration on a fresh copy of the scene until block 380 completes or the limits hit.
// `check_every` steps the error is measured (outside the timed region) for the time-to-1 % figure.
RunResult run_config(const PokeScene& sc, const hp::PropagationConfig& cfg, std::uint64_t max_steps, double max_seconds,
                     std::uint64_t check_every, bool stop_at_1pct) {
  hp::SpringSystem s = sc.sys;
  hp::Propagator prop(s, cfg);
  const std::uint32_t held[] = {sc.node};
  const Vec3d pos[] = {sc.target};
  RunResult r;
  prop.displace(held, pos);
  bool running = true;
  while (running && r.steps < max_steps && r.seconds < max_seconds) {
    const double t0 = thread_seconds();
    running = prop.step();
    r.seconds += thread_seconds() - t0;
    ++r.steps;
    if (r.time_to_1pct < 0 && (r.steps % check_every == 0 || !running)) {
      const hp::DisplacementError e = hp::displacement_error(s.position, sc.ref.position, s.home, kDepth);
      if (e.rms <= 0.01 * kDepth) {
        r.time_to_1pct = r.seconds;
        r.steps_to_1pct = r.steps;
        if (stop_at_1pct) break;
      }
    }
  }
  r.err = hp::displacement_error(s.position, sc.ref.position, s.home, kDepth);
  r.force_err = hapticsim::core::norm(prop.held_force() - sc.ref.held_force);
  r.complete = prop.stats().complete;
  r.peak_active = prop.stats().peak_active_nodes;
  r.node_iterations = prop.stats().node_iterations;
  r.events = prop.stats().energy_growth_events + prop.stats().non_finite_events;
  r.integrator_used = prop.stats().switched_to_implicit ? "implicit_euler(switched)" : std::string(hp::to_string(cfg.integrator));
  return r;
}

void error_vs_runtime(const std::filesystem::path& out, const std::vector<std::size_t>& sizes) {
  std::ofstream csv(out / "error_vs_runtime.csv");
  csv << "scene,nodes,springs,mode,integrator,substeps,dt_s,min_displacement_m,min_force_N,level_cap,steps,ms_per_step,"
         "total_ms,time_to_1pct_ms,steps_to_1pct,rms_err_m,rms_err_pct,max_err_m,max_err_pct,force_err_N,force_err_pct,"
         "rms_nodes,peak_active,node_iterations,complete,guard_events,reference_ms\n";
  for (const std::size_t n : sizes) {
    for (const std::string kind : {"grid", "disc"}) {
      const PokeScene sc = make_scene(kind, n);
      const double fref = hapticsim::core::norm(sc.ref.held_force);
      auto emit = [&](const hp::PropagationConfig& cfg, const RunResult& r) {
        const ContinueRuleView v{cfg.groups[0]};
        csv << sc.name << ',' << sc.sys.node_count() << ',' << sc.sys.spring_count() << ','
            << (cfg.mode == hp::PropagationMode::kFullMesh ? "full" : "active") << ',' << r.integrator_used << ','
            << cfg.substeps << ',' << fmt(cfg.dt) << ',' << fmt(v.r.min_displacement) << ',' << fmt(v.r.min_force) << ','
            << (v.r.max_level == hp::kNoLevelCap ? std::string("none") : std::to_string(v.r.max_level)) << ',' << r.steps
            << ',' << fmt(1e3 * r.seconds / std::max<double>(1.0, static_cast<double>(r.steps))) << ','
            << fmt(1e3 * r.seconds) << ',' << (r.time_to_1pct < 0 ? std::string("") : fmt(1e3 * r.time_to_1pct)) << ','
            << r.steps_to_1pct << ',' << fmt(r.err.rms) << ',' << fmt(100 * r.err.rms / kDepth) << ',' << fmt(r.err.max)
            << ',' << fmt(100 * r.err.max / kDepth) << ',' << fmt(r.force_err) << ',' << fmt(100 * r.force_err / fref)
            << ',' << r.err.counted << ',' << r.peak_active << ',' << r.node_iterations << ',' << (r.complete ? 1 : 0)
            << ',' << r.events << ',' << fmt(1e3 * sc.ref_seconds) << '\n';
        csv.flush();
        std::fprintf(stderr, "[report]   %-6s %-22s sub %-2d thr %-8s cap %-4s: %5llu steps %8.3f ms/step rms %.3g %% force %.3g %%%s\n",
                     cfg.mode == hp::PropagationMode::kFullMesh ? "full" : "active", r.integrator_used.c_str(),
                     cfg.substeps, fmt(v.r.min_displacement).c_str(),
                     v.r.max_level == hp::kNoLevelCap ? "none" : std::to_string(v.r.max_level).c_str(),
                     static_cast<unsigned long long>(r.steps), 1e3 * r.seconds / std::max<double>(1.0, static_cast<double>(r.steps)),
                     100 * r.err.rms / kDepth, 100 * r.force_err / fref, r.complete ? "" : " (not complete)");
      };
      auto stable_config = [&](hp::Integrator integ, int extra_substep_factor) {
        hp::PropagationConfig cfg;
        cfg.integrator = integ;
        cfg.dt = kHostDt;
        const hp::StabilityDecision d = hp::enforce_stability(sc.sys, cfg, hp::StabilityPolicy::kSubstep, 256, sc.name);
        hp::PropagationConfig c = d.config;
        c.substeps *= extra_substep_factor;
        return c;
      };
      // Full-mesh relaxation: every node every step, until the RMS error reaches 1 % (the baseline of
      // the target), with the step cap as a budget.
      for (const hp::Integrator integ : hp::kAllIntegrators) {
        hp::PropagationConfig cfg = stable_config(integ, 1);
        cfg.mode = hp::PropagationMode::kFullMesh;
        cfg.groups[0].min_displacement = 1e-6 * kDepth;
        emit(cfg, run_config(sc, cfg, 200, 30.0, 1, true));
      }
      // Active set (method 300): thresholds x integrators, level caps, substeps, force thresholds; each
      // to completion (block 380) or the budget.
      for (const hp::Integrator integ : hp::kAllIntegrators) {
        for (const double thr : {1e-3, 1e-4, 1e-5, 1e-6}) {
          hp::PropagationConfig cfg = stable_config(integ, 1);
          cfg.groups[0].min_displacement = thr * kDepth;
          emit(cfg, run_config(sc, cfg, 400, 15.0, 1, false));
        }
      }
      for (const std::uint32_t cap : {2u, 4u, 8u}) {
        hp::PropagationConfig cfg = stable_config(hp::Integrator::kSymplecticEuler, 1);
        cfg.groups[0].min_displacement = 1e-5 * kDepth;
        cfg.groups[0].max_level = cap;
        emit(cfg, run_config(sc, cfg, 400, 15.0, 1, false));
      }
      {
        hp::PropagationConfig cfg = stable_config(hp::Integrator::kSymplecticEuler, 2);
        cfg.groups[0].min_displacement = 1e-5 * kDepth;
        emit(cfg, run_config(sc, cfg, 400, 15.0, 1, false));
      }
      for (const double fthr : {1e-2, 1e-3}) {
        hp::PropagationConfig cfg = stable_config(hp::Integrator::kImplicitEuler, 1);
        cfg.groups[0].min_displacement = -1.0;
        cfg.groups[0].min_force = fthr * fref;
        emit(cfg, run_config(sc, cfg, 400, 15.0, 1, false));
      }
    }
  }
}

// ---------------------------------------------------------------- stability map
void stability_map(const std::filesystem::path& out, bool quick) {
  std::ofstream csv(out / "stability_map.csv");
  csv << "integrator,k_over_m,dt_s,zeta,omega_dt,class,energy_ratio,steps,theory_bound_s,theory_amplification\n";
  const double m = 1e-3;
  const std::vector<double> zetas = {0.0, 0.25, 0.5, 1.0, 2.0};
  std::vector<double> kms, dts;
  for (int e = 2; e <= 10; ++e) kms.push_back(std::pow(10.0, e));
  for (double d = -5.0; d <= -2.0 + 1e-9; d += 0.5) dts.push_back(std::pow(10.0, d));
  const std::uint64_t max_steps = quick ? 2000 : 20000;
  for (const hp::Integrator integ : hp::kAllIntegrators) {
    for (const double z : zetas) {
      for (const double km : kms) {
        for (const double dt : dts) {
          const double k = km * m;
          const double w = std::sqrt(km);
          // The raw integrator (no energy guard, non-finite steps only recorded), as the tests drive it.
          const auto rig = hp::make_oscillator(integ, k, m, z, dt, 1e-3, hp::GuardAction::kRecordOnly);
          hp::SpringSystem& s = rig->sys;
          hp::Propagator& prop = *rig->prop;
          const double e0 = hp::potential_energy(s);
          const double period_steps = 2 * 3.14159265358979 / (w * dt);
          const auto steps = static_cast<std::uint64_t>(std::clamp(20.0 * period_steps, 200.0, static_cast<double>(max_steps)));
          double emax = e0;
          bool finite = true;
          std::uint64_t i = 0;
          for (; i < steps; ++i) {
            prop.iterate(dt);
            if (prop.stats().non_finite_events > 0) {
              finite = false;
              break;
            }
            const double e = hp::potential_energy(s) + hp::kinetic_energy(s);
            emax = std::max(emax, e);
            if (emax > 1e6 * e0) break;
          }
          const double ratio = emax / e0;
          const char* cls = !finite || ratio >= 100.0 ? "diverged" : (ratio <= 1.05 ? "stable" : "bounded");
          csv << hp::to_string(integ) << ',' << fmt(km) << ',' << fmt(dt) << ',' << fmt(z) << ',' << fmt(w * dt) << ','
              << cls << ',' << (finite ? fmt(ratio) : std::string("inf")) << ',' << i << ',' << fmt(hp::stable_dt_bound(integ, w, z))
              << ',' << fmt(hp::amplification(integ, w, z, dt)) << '\n';
        }
      }
    }
    std::fprintf(stderr, "[report] stability map: %s done\n", std::string(hp::to_string(integ)).c_str());
  }
}

// ---------------------------------------------------------------- extreme cases
struct ExtremeOutcome {
  std::string name, detail, integrator, policy_message;
  std::uint64_t steps = 0;
  bool finite = true;
  double e_start = 0, e_max = 0, e_end = 0;
  double max_disp = 0, held_force = 0;
  int events = 0;
  std::string last_event;
  bool ok = false;
};

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (c == '\n') {
      o += "\\n";
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string json_num(double v) { return std::isfinite(v) ? fmt(v) : std::string("null"); }

bool state_finite(const hp::SpringSystem& s) {
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    if (!hapticsim::core::is_finite(s.position[i]) || !hapticsim::core::is_finite(s.velocity[i])) return false;
  }
  return true;
}

double total_energy(const hp::SpringSystem& s) { return hp::potential_energy(s) + hp::kinetic_energy(s); }

// Input phase `drive` (steps with the tool moving), then release and `free_steps` steps with no
// input, during which the energy must not grow.
ExtremeOutcome run_extreme(const std::string& name, const std::string& detail, hp::SpringSystem s,
                           hp::PropagationConfig cfg, const std::function<void(hp::Propagator&, hp::SpringSystem&)>& drive,
                           std::uint64_t free_steps, bool release) {
  ExtremeOutcome o;
  o.name = name;
  o.detail = detail;
  const hp::StabilityDecision d = hp::enforce_stability(s, cfg, hp::StabilityPolicy::kSubstep, 64, name);
  o.policy_message = d.message;
  o.integrator = std::string(hp::to_string(d.config.integrator)) + " x" + std::to_string(d.config.substeps);
  hp::Propagator prop(s, d.config);
  drive(prop, s);
  o.finite = state_finite(s);
  if (release) prop.release();
  o.e_start = total_energy(s);
  o.e_max = o.e_start;
  for (; o.steps < free_steps; ++o.steps) {
    prop.step();
    if (o.steps % 64 == 0 || o.steps + 1 == free_steps) o.e_max = std::max(o.e_max, total_energy(s));
  }
  o.e_end = total_energy(s);
  o.finite = o.finite && state_finite(s);
  for (std::size_t i = 0; i < s.node_count(); ++i) o.max_disp = std::max(o.max_disp, hapticsim::core::norm(s.position[i] - s.home[i]));
  o.held_force = hapticsim::core::norm(prop.held_force());
  o.events = prop.stats().energy_growth_events + prop.stats().non_finite_events;
  o.last_event = prop.stats().last_event;
  o.ok = o.finite && std::isfinite(o.held_force) && o.e_max <= 1.05 * o.e_start + 1e-30;
  std::fprintf(stderr, "[report] extreme %-28s %-24s finite %d  E %.3g -> max %.3g -> %.3g  %s\n", name.c_str(),
               o.integrator.c_str(), o.finite, o.e_start, o.e_max, o.e_end, o.ok ? "ok" : "FAIL");
  return o;
}

void extreme_cases(const std::filesystem::path& out, bool quick) {
  std::vector<ExtremeOutcome> cases;
  const std::uint32_t side = 21;
  const std::uint32_t c = (side / 2) * side + side / 2;
  const hp::TriangleMesh grid = hp::make_grid(side, side, kEdge);
  auto poke_drive = [c](double depth, int steps) {
    return [c, depth, steps](hp::Propagator& p, hp::SpringSystem& s) {
      const std::uint32_t x[] = {c};
      const Vec3d pos[] = {s.home[c] + Vec3d{0, 0, -depth}};
      p.displace(x, pos);
      for (int i = 0; i < steps; ++i) p.step();
    };
  };
  hp::PropagationConfig base;
  base.integrator = hp::Integrator::kSymplecticEuler;
  base.dt = kHostDt;
  base.groups[0].min_displacement = 1e-12;
  for (const double ks : {1e-2, 1.0, 1e2, 1e4, 1e7}) {
    hp::Material mat;
    mat.edge_ks = ks;
    mat.home_ks = 0.2 * ks;
    mat.edge_kd = 2.0 * std::sqrt(6.2 * ks * mat.node_mass) / 7.0;
    mat.home_kd = mat.edge_kd;
    cases.push_back(run_extreme("ks=" + fmt(ks) + " N/m", "21x21 grid poke 1 mm, critically damped nodes, m = 1e-4 kg",
                                hp::build_spring_system(grid.positions, grid.triangles, mat), base, poke_drive(kDepth, 200),
                                2000, true));
  }
  for (const double m : {1e-6, 1e-4, 1e-2, 1.0}) {
    hp::Material mat;
    mat.node_mass = m;
    mat.edge_kd = 2.0 * std::sqrt(620.0 * m) / 7.0;
    mat.home_kd = mat.edge_kd;
    cases.push_back(run_extreme("m=" + fmt(m) + " kg", "21x21 grid poke 1 mm, k_s = 100 N/m, critically damped nodes",
                                hp::build_spring_system(grid.positions, grid.triangles, mat), base, poke_drive(kDepth, 200),
                                2000, true));
  }
  for (const hp::Integrator integ : {hp::Integrator::kSymplecticEuler, hp::Integrator::kImplicitEuler}) {
    hp::PropagationConfig cfg = base;
    cfg.integrator = integ;
    cases.push_back(run_extreme("poke 10 edges deep", "21x21 grid, the centre node pushed 10 mm = 10 edge lengths",
                                hp::build_spring_system(grid.positions, grid.triangles, {}), cfg, poke_drive(10 * kEdge, 300),
                                2000, true));
  }
  {
    auto drag = [c](hp::Propagator& p, hp::SpringSystem& s) {
      const std::uint32_t x[] = {c};
      for (int i = 0; i <= 400; ++i) {
        const Vec3d pos[] = {s.home[c] + Vec3d{3 * kEdge * i / 400.0, 0.5 * kEdge * i / 400.0, 0}};
        p.displace(x, pos);
        p.step();
      }
    };
    cases.push_back(run_extreme("node dragged through neighbours", "centre node dragged 3 edges in-plane across its ring",
                                hp::build_spring_system(grid.positions, grid.triangles, {}), base, drag, 3000, true));
  }
  {
    hp::TriangleMesh inv = grid;
    for (std::size_t t = 0; t < inv.triangles.size(); t += 7) std::swap(inv.triangles[t][1], inv.triangles[t][2]);
    hp::SpringSystem s = hp::build_spring_system(inv.positions, inv.triangles, {});
    // A node pushed through the opposite edge of its triangles: they are inverted.
    s.position[c] = s.home[c] + Vec3d{0, 1.6 * kEdge, 0};
    s.prev_position[c] = s.position[c];
    auto none = [c](hp::Propagator& p, hp::SpringSystem&) {
      const std::uint32_t a[] = {c};
      p.activate(a);
    };
    cases.push_back(run_extreme("inverted triangles", "every 7th triangle flipped, a node pushed across its ring and released",
                                s, base, none, 3000, false));
  }
  {
    hp::TriangleMesh near = grid;
    near.positions[c + 1] = near.positions[c] + Vec3d{1e-12, 0, 0};
    hp::SpringSystem s = hp::build_spring_system(near.positions, near.triangles, {});
    cases.push_back(run_extreme("nearly coincident nodes", "two neighbours 1e-12 m apart at home, then a poke",
                                s, base, poke_drive(kDepth, 200), 2000, true));
  }
  {
    const hp::TriangleMesh small = hp::make_grid(10, 10, kEdge);
    hp::PropagationConfig cfg = base;
    cfg.mode = hp::PropagationMode::kFullMesh;
    auto p = [](hp::Propagator& pr, hp::SpringSystem& s) {
      const std::uint32_t x[] = {45};
      const Vec3d pos[] = {s.home[45] + Vec3d{0, 0, kDepth}};
      pr.displace(x, pos);
      for (int i = 0; i < 50; ++i) pr.step();
    };
    const std::uint64_t n = quick ? 100000 : 1000000;
    cases.push_back(run_extreme(std::to_string(n) + " steps", "10x10 grid released after a poke, full-mesh, no input",
                                hp::build_spring_system(small.positions, small.triangles, {}), cfg, p, n, true));
  }
  std::ofstream js(out / "extreme_cases.json");
  js << "{\n  \"cases\": [\n";
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const ExtremeOutcome& o = cases[i];
    js << "    {\"name\": " << json_str(o.name) << ", \"detail\": " << json_str(o.detail)
       << ", \"integrator\": " << json_str(o.integrator) << ", \"steps_without_input\": " << o.steps
       << ", \"finite\": " << (o.finite ? "true" : "false") << ", \"energy_start_J\": " << json_num(o.e_start)
       << ", \"energy_max_J\": " << json_num(o.e_max) << ", \"energy_end_J\": " << json_num(o.e_end)
       << ", \"max_displacement_m\": " << json_num(o.max_disp) << ", \"held_force_N\": " << json_num(o.held_force)
       << ", \"guard_events\": " << o.events << ", \"last_event\": " << json_str(o.last_event)
       << ", \"policy\": " << json_str(o.policy_message) << ", \"ok\": " << (o.ok ? "true" : "false") << "}"
       << (i + 1 < cases.size() ? ",\n" : "\n");
  }
  js << "  ]\n}\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out = "build/reports";
  std::string only;
  std::vector<std::size_t> sizes = {10000, 100000};
  bool quick = false;
  if (hapticsim::cli::wants_help(argc, argv)) {
    std::cout << "usage: hapticsim-physics-report [--out DIR] [--only error|stability|extreme] [--sizes N,N] [--quick]\n"
                 "Runs the deformation-engine experiments and writes their raw results for tools/hapticsim/reports.\n"
                 "  --out DIR        output folder (default build/reports): error_vs_runtime.csv (run time per step in s,\n"
                 "                   displacement errors in m and force errors in N against the Newton reference),\n"
                 "                   stability_map.csv, extreme_cases.json\n"
                 "  --only WHICH     one experiment: error, stability or extreme (default all three)\n"
                 "  --sizes N,N      grid node counts of the error experiment, each >= 16 (default 10000,100000)\n"
                 "  --quick          coarser stability map and shorter extreme runs\n"
                 "exit status: 0 written, 1 an experiment or a write failed, 2 bad command line (one line on stderr).\n";
    return 0;
  }
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "hapticsim-physics-report: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out = value();
    } else if (a == "--only") {
      only = value();
      if (only != "error" && only != "stability" && only != "extreme") {
        std::cerr << "hapticsim-physics-report: --only " << only << ": expected error, stability or extreme\n";
        return 2;
      }
    } else if (a == "--sizes") {
      sizes.clear();
      std::stringstream ss(value());
      std::string item;
      while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const unsigned long long v = std::strtoull(item.c_str(), &end, 10);
        if (end == item.c_str() || *end != '\0' || v < 16) {
          std::cerr << "hapticsim-physics-report: --sizes element \"" << item << "\": expected a node count >= 16\n";
          return 2;
        }
        sizes.push_back(static_cast<std::size_t>(v));
      }
    } else if (a == "--quick") {
      quick = true;
    } else {
      hapticsim::cli::usage_error("hapticsim-physics-report", "unknown option '" + a + "'");
    }
  }
  try {
    std::filesystem::create_directories(out);
    if (only.empty() || only == "error") error_vs_runtime(out, sizes);
    if (only.empty() || only == "stability") stability_map(out, quick);
    if (only.empty() || only == "extreme") extreme_cases(out, quick);
  } catch (const std::exception& e) {
    std::cerr << "hapticsim-physics-report: " << e.what() << '\n';
    return 1;
  }
  std::cerr << "hapticsim-physics-report: wrote " << out.string() << '\n';
  return 0;
}
