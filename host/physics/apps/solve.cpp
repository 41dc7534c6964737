// hapticsim-solve: a scene run offline, with no device. Pinned nodes stay where they are, prescribed nodes
// are held displaced from t = 0 (block 310, [0050]), the rest moves under the engine (method 300 or the
// whole mesh) with the scene's solver settings and its stability policy applied (stability.hpp: the decision
// scene-info prints and the host applies, one line on stderr). The converged static equilibrium with the same
// held nodes (Newton, reference_solver.hpp) is the reference; the error is the user's metric: the RMS over
// every free node of |x - x_ref|, against wall time of the stepping alone.
//
//   hapticsim-solve SCENE.toml [--pin boundary|FILE.csv] [--displace FILE.csv] [--poke NODE,DX,DY,DZ]
//                   [--seconds S] [--error E] [--every N] [--mode active|full] [--out FILE.csv]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "hapticsim/cli.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hp = hapticsim::physics;
namespace hm = hapticsim::mesh;
using hp::Vec3d;

namespace {

constexpr const char* kProg = "hapticsim-solve";

struct Held {
  std::vector<std::uint32_t> nodes;
  std::vector<Vec3d> at;
};

// Adds (or moves) node n to `at`.
void hold(Held& h, std::uint32_t n, const Vec3d& at) {
  const auto it = std::find(h.nodes.begin(), h.nodes.end(), n);
  if (it != h.nodes.end()) {
    h.at[static_cast<std::size_t>(it - h.nodes.begin())] = at;
    return;
  }
  h.nodes.push_back(n);
  h.at.push_back(at);
}

[[noreturn]] void input_error(const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", kProg, what.c_str());
  std::exit(2);
}

std::vector<double> numbers(const std::string& line, const std::string& where) {
  std::vector<double> v;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double x = std::strtod(cell.c_str(), &end);
    while (end != nullptr && (*end == ' ' || *end == '\t' || *end == '\r')) ++end;
    if (cell.empty() || end == nullptr || *end != '\0' || !std::isfinite(x)) {
      input_error(where + ": '" + cell + "': expected a finite number");
    }
    v.push_back(x);
  }
  return v;
}

std::uint32_t node_index(double x, std::size_t n, const std::string& where) {
  if (!(x >= 0.0) || x != std::floor(x) || x >= static_cast<double>(n)) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", x);
    input_error(where + ": node " + buf + ": expected an integer node index in 0 .. " + std::to_string(n - 1));
  }
  return static_cast<std::uint32_t>(x);
}

// CSV rows of `width` numbers (lines starting with '#' or a letter are a header or comments).
std::vector<std::vector<double>> csv_rows(const std::string& path, std::size_t width, const char* what) {
  std::ifstream f(path);
  if (!f) input_error(path + ": cannot read the file (" + what + ")");
  std::vector<std::vector<double>> rows;
  std::string line;
  for (int ln = 1; std::getline(f, line); ++ln) {
    if (line.empty() || line[0] == '#' || std::isalpha(static_cast<unsigned char>(line[0])) != 0) continue;
    const std::string where = path + ":" + std::to_string(ln);
    std::vector<double> v = numbers(line, where);
    if (v.size() != width) {
      input_error(where + ": " + std::to_string(v.size()) + " values: expected " + std::to_string(width) + " (" + what + ")");
    }
    rows.push_back(std::move(v));
  }
  return rows;
}

// Every node on an open boundary of any object, as scene-wide indices (objects in scene order).
std::vector<std::uint32_t> boundary_nodes(const hm::Scene& sc) {
  std::vector<std::uint32_t> out;
  std::uint32_t base = 0;
  for (const hm::SceneObject& o : sc.objects) {
    std::vector<std::uint8_t> on(o.mesh.node_count(), 0);
    for (std::size_t h = 0; h < o.mesh.half_spring_count(); ++h)
      if (o.mesh.hs_face[h] == hm::kNone) on[o.mesh.hs_origin[h]] = 1;
    for (std::uint32_t v = 0; v < on.size(); ++v)
      if (on[v] != 0) out.push_back(base + v);
    base += static_cast<std::uint32_t>(o.mesh.node_count());
  }
  return out;
}

struct ErrorNow {
  double rms = 0.0, max = 0.0;
};

ErrorNow error_against(const hp::SpringSystem& s, const std::vector<Vec3d>& ref, const std::vector<std::uint8_t>& held) {
  ErrorNow e;
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.node_count(); ++i) {
    if (held[i] != 0) continue;
    const double d = hapticsim::core::norm(s.position[i] - ref[i]);
    e.rms += d * d;
    e.max = std::max(e.max, d);
    ++n;
  }
  e.rms = n > 0 ? std::sqrt(e.rms / static_cast<double>(n)) : 0.0;
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::help_on_request(
      argc, argv,
      "usage: hapticsim-solve SCENE.toml [options]\n"
      "Runs the scene's deformation offline (no device): pinned nodes stay put, prescribed nodes are held displaced\n"
      "from t = 0, every other node moves under the scene's [solver] (dt, integrator, substeps, thresholds) with its\n"
      "stability policy applied (the decision line of hapticsim-scene-info, on stderr). The reference is the converged\n"
      "static equilibrium with the same held nodes (Newton); the error is the RMS over every free node of |x - x_ref| (m),\n"
      "timed in wall seconds of the stepping alone.\n"
      "  --pin boundary|FILE.csv   pinned nodes: every node on an open mesh boundary, or a CSV of node indices (one a line)\n"
      "  --displace FILE.csv       prescribed nodes: rows node,dx,dy,dz (m), held at their position plus (dx,dy,dz)\n"
      "  --poke NODE,DX,DY,DZ      one prescribed node (m); may be repeated\n"
      "  --seconds S               simulated time (s, default 1)\n"
      "  --error E                 the target: RMS error below E times the largest prescribed displacement (default 0.01)\n"
      "  --every N                 host steps between error samples and output rows (default 10)\n"
      "  --mode active|full        method 300's active set (default) or every node every step\n"
      "  --out FILE.csv            the state over time: t_s, wall_s, rms_error_m, max_error_m, moving_nodes\n"
      "Node indices run over the scene's objects in order (object 0's nodes first). Loads (external forces) are not\n"
      "supported: the engine has none; prescribe a displacement instead.\n"
      "exit status: 0 done (summary on stdout, with the time to the target or that it was not reached), 2 bad command line,\n"
      "scene or input file (one line on stderr), 3 the scene's policy refuses its step.\n");
  if (argc < 2 || argv[1][0] == '-') hapticsim::cli::usage_error(kProg, "expected the scene file SCENE.toml first");
  std::string pin, displace, out_path, mode = "active";
  std::vector<std::string> pokes;
  double seconds = 1.0, target = 0.01;
  int every = 10;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) hapticsim::cli::usage_error(kProg, a + ": expected a value");
      return argv[++i];
    };
    if (a == "--pin") {
      pin = value();
    } else if (a == "--displace") {
      displace = value();
    } else if (a == "--poke") {
      pokes.push_back(value());
    } else if (a == "--seconds") {
      seconds = hapticsim::cli::number(kProg, a, value(), 1e-9, 1e6);
    } else if (a == "--error") {
      target = hapticsim::cli::number(kProg, a, value(), 1e-12, 1.0);
    } else if (a == "--every") {
      every = static_cast<int>(hapticsim::cli::number(kProg, a, value(), 1, 1e9));
    } else if (a == "--mode") {
      mode = value();
      if (mode != "active" && mode != "full") hapticsim::cli::usage_error(kProg, "--mode '" + mode + "': expected active or full");
    } else if (a == "--out") {
      out_path = value();
    } else {
      hapticsim::cli::usage_error(kProg, "unknown option '" + a + "'");
    }
  }

  hm::Scene sc;
  hp::SpringSystem sys;
  hp::StabilityDecision d;
  try {
    sc = hm::load_scene(argv[1]);
    sys = hp::scene_spring_system(sc);
    d = hp::scene_stability(sc, hp::scene_propagation_config(sc));
  } catch (const std::exception& e) {
    input_error(std::string(argv[1]) + ": " + e.what());
  }
  const std::size_t n = sys.node_count();

  Held held;
  if (pin == "boundary") {
    for (const std::uint32_t v : boundary_nodes(sc)) hold(held, v, sys.position[v]);
  } else if (!pin.empty()) {
    for (const auto& r : csv_rows(pin, 1, "a node index")) {
      const std::uint32_t v = node_index(r[0], n, pin);
      hold(held, v, sys.position[v]);
    }
  }
  double scale = 0.0;
  std::vector<std::uint8_t> prescribed(n, 0);  // a prescribed node that is also pinned is prescribed
  auto prescribe = [&](const std::vector<double>& r, const std::string& where) {
    const std::uint32_t v = node_index(r[0], n, where);
    const Vec3d dv{r[1], r[2], r[3]};
    hold(held, v, sys.position[v] + dv);
    prescribed[v] = 1;
    scale = std::max(scale, hapticsim::core::norm(dv));
  };
  if (!displace.empty())
    for (const auto& r : csv_rows(displace, 4, "node,dx,dy,dz")) prescribe(r, displace);
  for (const std::string& p : pokes) {
    const std::vector<double> r = numbers(p, "--poke");
    if (r.size() != 4) hapticsim::cli::usage_error(kProg, "--poke '" + p + "': expected NODE,DX,DY,DZ");
    prescribe(r, "--poke");
  }
  if (!(scale > 0.0)) hapticsim::cli::usage_error(kProg, "nothing prescribed: give --poke or --displace with a non-zero displacement");
  std::fprintf(stderr, "%s: stability: %s\n", kProg, d.message.c_str());
  if (d.action == hp::StabilityAction::kRefused) return 3;
  const auto n_prescribed = static_cast<std::size_t>(std::count(prescribed.begin(), prescribed.end(), 1));
  const std::size_t pinned = held.nodes.size() - n_prescribed;

  // The reference: the static equilibrium with the same held nodes, from the state at load.
  const auto r0 = std::chrono::steady_clock::now();
  const hp::ReferenceResult ref = hp::solve_static_equilibrium_from(sys, held.nodes, held.at, sys.position);
  const double ref_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
  if (!ref.converged) {
    std::fprintf(stderr, "%s: the reference did not converge (residual %.3g N after %d Newton iterations)\n", kProg, ref.residual,
                 ref.iterations);
    return 1;
  }
  std::vector<std::uint8_t> is_held(n, 0);
  for (const std::uint32_t v : held.nodes) is_held[v] = 1;

  hp::PropagationConfig cfg = d.config;
  if (mode == "full") cfg.mode = hp::PropagationMode::kFullMesh;
  std::ofstream out;
  if (!out_path.empty()) {
    out.open(out_path);
    if (!out) input_error("--out " + out_path + ": cannot write the file");
    out << "t_s,wall_s,rms_error_m,max_error_m,moving_nodes\n";
  }
  hp::Propagator prop(sys, cfg);
  prop.displace(held.nodes, held.at);
  const ErrorNow e0 = error_against(sys, ref.position, is_held);
  if (out) out << 0 << ',' << 0 << ',' << e0.rms << ',' << e0.max << ',' << prop.active_nodes().size() << '\n';
  const auto steps = static_cast<long long>(std::ceil(seconds / cfg.dt));
  double wall = 0.0, t_hit = -1.0, wall_hit = -1.0;
  ErrorNow e = e0;
  long long k = 0;
  while (k < steps) {
    const auto w0 = std::chrono::steady_clock::now();
    for (int j = 0; j < every && k < steps; ++j, ++k) (void)prop.step();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    e = error_against(sys, ref.position, is_held);
    const double t = static_cast<double>(k) * cfg.dt;
    if (t_hit < 0.0 && e.rms < target * scale) {
      t_hit = t;
      wall_hit = wall;
    }
    if (out) out << t << ',' << wall << ',' << e.rms << ',' << e.max << ',' << prop.active_nodes().size() << '\n';
  }
  const hp::PropagationStats& st = prop.stats();
  std::printf("scene %s: %zu nodes, %zu pinned, %zu prescribed (largest %.4g m); %s, %s x %d substeps of %.4g s\n", sc.file.c_str(), n,
              pinned, n_prescribed, scale, mode == "full" ? "whole mesh" : "method 300 (active set)",
              std::string(hp::to_string(cfg.integrator)).c_str(), cfg.substeps, cfg.dt / cfg.substeps);
  std::printf("reference: static equilibrium in %d Newton iterations (residual %.3g N, %.3f s)\n", ref.iterations, ref.residual, ref_s);
  std::printf("ran %.4g s simulated in %lld steps, %.4f s wall; RMS error over free nodes %.4g m at the start, %.4g m at the end (max %.4g m)\n",
              static_cast<double>(k) * cfg.dt, k, wall, e0.rms, e.rms, e.max);
  if (t_hit >= 0.0) {
    std::printf("time to %.3g %% of the largest prescribed displacement (RMS %.4g m): %.4g s simulated, %.4f s wall\n", 100.0 * target,
                target * scale, t_hit, wall_hit);
  } else {
    std::printf("time to %.3g %% of the largest prescribed displacement (RMS %.4g m): not reached in %.4g s simulated\n", 100.0 * target,
                target * scale, static_cast<double>(k) * cfg.dt);
  }
  if (st.non_finite_events + st.energy_growth_events + st.out_of_bounds_events > 0) {
    std::printf("UNSTABLE: run-time guard events %d non-finite, %d energy growth, %d outside the scene's bounds; last: %s\n",
                st.non_finite_events, st.energy_growth_events, st.out_of_bounds_events, st.last_event.c_str());
  }
  return 0;
}
