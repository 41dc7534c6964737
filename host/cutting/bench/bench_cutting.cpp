// Cutting benchmark (a small harness, not run by ctest): time per cut step (one face transition) on
// grids of about 10k and 100k faces, and nodes and faces created per centimetre of cut.
//
// Baselines measured in the same run: the 10k-face step time (the 100k/10k ratio shows the step does
// not grow with the mesh) and one O(N) pass over the node positions of the same mesh (what a step
// would cost if it touched the whole mesh even once).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace {

using hapticsim::cutting::CutSession;
using hapticsim::mesh::Index;
using hapticsim::mesh::Mesh;
using hapticsim::mesh::Vec3d;
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Index face_at(const Mesh& m, double x, double y) {
  for (Index f = 0; f < m.face_count(); ++f) {
    const auto& n = m.face_nodes[f];
    const Vec3d a = m.position[n[0]], b = m.position[n[1]], c = m.position[n[2]];
    auto side = [&](const Vec3d& o, const Vec3d& d) { return (d.x - o.x) * (y - o.y) - (d.y - o.y) * (x - o.x); };
    if (side(a, b) > 0 && side(b, c) > 0 && side(c, a) > 0) return f;
  }
  return 0;
}

struct Row {
  std::size_t faces = 0;
  std::uint64_t transitions = 0;
  double ns_per_step = 0, ns_pass = 0, nodes_per_cm = 0, faces_per_cm = 0;
};

Row run(unsigned n) {
  constexpr double kSize = 0.1;  // 10 cm square
  const auto sf = hapticsim::mesh::make_grid(n, n, kSize, kSize);
  Row r;
  std::vector<double> per_step, pass;
  for (int rep = 0; rep < 5; ++rep) {
    Mesh m = hapticsim::mesh::build_mesh(sf.nodes, sf.faces, hapticsim::mesh::Material{});
    r.faces = m.face_count();
    CutSession s(m);
    const double cell = kSize / n;
    double t_cut = 0;
    std::uint64_t transitions = 0;
    double length = 0, nodes = 0, faces = 0;
    for (int line = 0; line < 8; ++line) {  // 8 cuts of 8 cm, each in its own row of cells
      const double y = -0.04 + 0.01 * line + 0.37 * cell;
      const std::size_t n0 = m.node_count(), f0 = m.face_count();
      s.begin(face_at(m, -0.04 + 0.21 * cell, y), {-0.04 + 0.21 * cell, y, 0});
      const double len0 = s.stats().length;
      const auto t0 = Clock::now();
      for (double x = -0.04 + 0.21 * cell; x < 0.04; x += 0.3 * cell) transitions += s.advance({x, y + 0.1 * cell * (x > 0), 0});
      t_cut += std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
      s.end();
      length += s.stats().length - len0;
      nodes += static_cast<double>(m.node_count() - n0);
      faces += static_cast<double>(m.face_count() - f0);
    }
    per_step.push_back(t_cut / static_cast<double>(transitions));
    r.transitions = transitions;
    r.nodes_per_cm = nodes / (length * 100);
    r.faces_per_cm = faces / (length * 100);
    // Baseline: one pass over every node position of the same mesh.
    volatile double sink = 0;
    const auto t0 = Clock::now();
    double acc = 0;
    for (const Vec3d& p : m.position) acc += p.x + p.y + p.z;
    sink = acc;
    (void)sink;
    pass.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
  }
  r.ns_per_step = median(per_step);
  r.ns_pass = median(pass);
  return r;
}

}  // namespace

int main() {
  const Row small = run(71);   // 10 082 faces, 1.4 mm cells
  const Row large = run(224);  // 100 352 faces, 0.45 mm cells
  std::printf("%-12s %12s %14s %12s %16s %14s %12s %12s\n", "mesh faces", "transitions", "ns per step",
              "vs 10k step", "O(N) pass (ns)", "step/O(N)", "nodes/cm", "faces/cm");
  for (const Row* r : {&small, &large})
    std::printf("%-12zu %12llu %14.0f %12.2f %16.0f %14.4f %12.1f %12.1f\n", r->faces,
                static_cast<unsigned long long>(r->transitions), r->ns_per_step, r->ns_per_step / small.ns_per_step,
                r->ns_pass, r->ns_per_step / r->ns_pass, r->nodes_per_cm, r->faces_per_cm);
  return 0;
}
