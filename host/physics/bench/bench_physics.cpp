// Benchmarks of the deformation engine (a tiny self-timed harness; every table carries a baseline
// measured in the same run and reports ratios):
//   1. memory bandwidth: a STREAM-like triad a = b + s c
//   2. full sweep of a ~1M-spring mesh (all_forces) against the bandwidth bound of its minimum traffic
//   3. ns per spring evaluation (sweep, gather) and per active node-iteration of method 300
//   4. a local poke on 10k, 100k and 1M-node meshes: per-step cost and its ratio to the 10k mesh
//   5. the implicit step's linear solver: conjugate gradient against LDLT (the kAuto choice)
// Usage: hapticsim_physics_bench [--quick]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "hapticsim/physics/forces.hpp"
#include "hapticsim/physics/grid_meshes.hpp"
#include "hapticsim/physics/implicit_euler.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hp = hapticsim::physics;
using hp::Vec3d;

namespace {

// The thread's CPU time: the machine is shared, and wall time would include other processes' slices.
double now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

template <typename F>
double best_seconds(int reps, F&& fn) {
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const double t0 = now();
    fn();
    best = std::min(best, now() - t0);
  }
  return best;
}

volatile double g_sink = 0.0;

hp::SpringSystem grid_system(std::size_t nodes) {
  const hp::TriangleMesh m = hp::make_grid_with_nodes(nodes, 1e-3);
  return hp::build_spring_system(m.positions, m.triangles, hp::Material{});
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int reps = quick ? 3 : 7;

  // ---- 1. triad
  const std::size_t tn = quick ? (std::size_t{1} << 22) : (std::size_t{1} << 24);
  std::vector<double> a(tn, 0.0), b(tn, 1.0), c(tn, 2.0);
  const double s = 3.0;
  const double t_triad = best_seconds(reps, [&] {
    for (std::size_t i = 0; i < tn; ++i) a[i] = b[i] + s * c[i];
    g_sink = g_sink + a[tn / 2];
  });
  const double triad_bw = 24.0 * static_cast<double>(tn) / t_triad;  // STREAM counts 3 x 8 bytes
  std::printf("\n== memory bandwidth (baseline) ==\n");
  std::printf("%-40s %10.2f GB/s  (%zu doubles, %.2f ms)\n", "triad a = b + s*c", triad_bw / 1e9, tn, 1e3 * t_triad);

  // ---- 2/3. full sweep of a ~1M-spring mesh
  hp::SpringSystem big = grid_system(quick ? 110000 : 334000);
  std::vector<Vec3d> force(big.node_count());
  for (std::size_t i = 0; i < big.node_count(); ++i) big.velocity[i] = {1e-4, -2e-4, 3e-4};
  const double t_sweep = best_seconds(reps, [&] {
    hp::all_forces(big, 1e-4, hp::DampingModel::kVelocity, force);
    g_sink = g_sink + force[big.node_count() / 2].z;
  });
  const double t_gather = best_seconds(reps, [&] {
    for (std::uint32_t n = 0; n < big.node_count(); ++n) force[n] = hp::node_force(big, n, 1e-4, hp::DampingModel::kVelocity);
    g_sink = g_sink + force[big.node_count() / 2].z;
  });
  // Minimum traffic of one sweep: per spring i, j (2 x 4 B) + k_s, k_d, L_R (3 x 8 B); per node
  // position, velocity, home (3 x 24 B), home k_s, k_d (2 x 8 B) read and the force (24 B) written.
  const double nsp = static_cast<double>(big.spring_count());
  const double nno = static_cast<double>(big.node_count());
  const double bytes = nsp * 32.0 + nno * (72.0 + 16.0 + 24.0);
  const double t_bound = bytes / triad_bw;
  std::printf("\n== full sweep: %zu springs, %zu nodes (%.1f MB minimum traffic) ==\n", big.spring_count(),
              big.node_count(), bytes / 1e6);
  std::printf("%-40s %10s %14s %12s\n", "kernel", "ms", "ns/spring", "x bound");
  std::printf("%-40s %10.3f %14s %12.2f\n", "bandwidth bound (triad rate)", 1e3 * t_bound, "-", 1.0);
  std::printf("%-40s %10.3f %14.2f %12.2f\n", "all_forces (each spring once)", 1e3 * t_sweep, 1e9 * t_sweep / (nsp + nno),
              t_sweep / t_bound);
  std::printf("%-40s %10.3f %14.2f %12.2f\n", "node_force gather (each spring twice)", 1e3 * t_gather,
              1e9 * t_gather / (2 * nsp + nno), t_gather / t_bound);

  // ---- 4. local poke on growing meshes
  std::printf("\n== local poke, method 300 active set (symplectic Euler, |dp| > 1e-8 m, 1 ms host step) ==\n");
  std::printf("%-10s %10s %12s %14s %16s %12s %12s\n", "nodes", "steps", "ms/step", "ns/node-iter", "node-iters/step",
              "x 10k", "full ms/step");
  double base_step = 0.0;
  const std::vector<std::size_t> sizes = quick ? std::vector<std::size_t>{10000, 100000}
                                               : std::vector<std::size_t>{10000, 100000, 1000000};
  for (const std::size_t n : sizes) {
    hp::SpringSystem sys = grid_system(n);
    hp::PropagationConfig cfg;
    cfg.integrator = hp::Integrator::kSymplecticEuler;
    cfg.dt = 1e-3;
    cfg.groups[0].min_displacement = 1e-8;
    cfg = hp::enforce_stability(sys, cfg, hp::StabilityPolicy::kSubstep).config;
    const std::uint32_t centre = hp::nearest_node({sys.home, {}}, {0, 0, 0});
    const std::uint32_t x[] = {centre};
    const Vec3d p[] = {sys.home[centre] + Vec3d{0, 0, -1e-3}};
    const int steps = 60;
    double best = 1e300;
    std::uint64_t node_iters = 0;
    for (int r = 0; r < (quick ? 2 : 3); ++r) {
      hp::SpringSystem t = sys;
      hp::Propagator prop(t, cfg);
      prop.displace(x, p);
      const double t0 = now();
      for (int i = 0; i < steps; ++i) prop.step();
      best = std::min(best, now() - t0);
      node_iters = prop.stats().node_iterations;
    }
    // Full-mesh stepping of the same scene, a few steps, for comparison.
    hp::PropagationConfig full = cfg;
    full.mode = hp::PropagationMode::kFullMesh;
    hp::SpringSystem t = sys;
    hp::Propagator fp(t, full);
    fp.displace(x, p);
    const int fsteps = n >= 1000000 ? 2 : 5;
    const double f0 = now();
    for (int i = 0; i < fsteps; ++i) fp.step();
    const double full_step = (now() - f0) / fsteps;
    const double per_step = best / steps;
    if (base_step == 0.0) base_step = per_step;
    std::printf("%-10zu %10d %12.4f %14.1f %16.0f %12.2f %12.3f\n", sys.node_count(), steps, 1e3 * per_step,
                1e9 * best / static_cast<double>(node_iters), static_cast<double>(node_iters) / steps,
                per_step / base_step, 1e3 * full_step);
  }

  // ---- 5. implicit solver choice
  std::printf("\n== implicit Euler step, full free set: linear solver (baseline CG) ==\n");
  std::printf("%-10s %-22s %12s %10s %10s\n", "nodes", "solver", "ms/step", "CG iters", "x CG");
  for (const std::size_t n : quick ? std::vector<std::size_t>{2000} : std::vector<std::size_t>{10000}) {
    hp::SpringSystem sys = grid_system(n);
    const std::uint32_t centre = hp::nearest_node({sys.home, {}}, {0, 0, 0});
    sys.position[centre].z -= 1e-3;
    std::vector<std::uint32_t> free_nodes;
    for (std::uint32_t i = 0; i < sys.node_count(); ++i) {
      if (i != centre) free_nodes.push_back(i);
    }
    double t_cg = 0.0;
    for (const hp::LinearSolver ls : {hp::LinearSolver::kConjugateGradient, hp::LinearSolver::kLdlt}) {
      hp::ImplicitEuler ie(ls);
      int iters = 0;
      const double t_solve = best_seconds(quick ? 2 : 3, [&] {
        ie.solve(sys, free_nodes, 1e-3, hp::DampingModel::kVelocity);
        iters = ie.info().cg_iterations;
      });
      if (ls == hp::LinearSolver::kConjugateGradient) t_cg = t_solve;
      std::printf("%-10zu %-22s %12.3f %10d %10.2f\n", sys.node_count(),
                  ls == hp::LinearSolver::kConjugateGradient ? "conjugate gradient" : "simplicial LDLT", 1e3 * t_solve,
                  iters, t_solve / t_cg);
    }
  }
  std::printf("\n(sink %g)\n", static_cast<double>(g_sink));
  return 0;
}
