// Property test: thousands of random cut paths over several meshes (open grid, disc, closed sphere),
// with the invariants checker run after every begin/advance/end and zero failures allowed. Paths mix
// long moves across many faces, tiny moves, reversals, moves ending exactly on nodes or edges, and
// moves leaving the mesh; several paths share one mesh so later cuts cross earlier ones.
// Path count: HAPTICSIM_CUT_PATHS if set; else 3000 (Release) or 300 under the sanitizers.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "cut_test_util.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::cutting::test {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr int kDefaultPaths = 300;
#else
constexpr int kDefaultPaths = 3000;
#endif

int path_count() {
  if (const char* e = std::getenv("HAPTICSIM_CUT_PATHS")) {
    const int n = std::atoi(e);
    if (n > 0) return n;
  }
  return kDefaultPaths;
}

constexpr double kOneCutMinSine = 1e-3;

enum class Shape { kGrid, kDisc, kSphere };

Mesh make(Shape s) {
  mesh::Material mat;
  mat.kr = 0.9;
  mesh::Surface sf;
  switch (s) {
    case Shape::kGrid: sf = mesh::make_grid(8, 6, 0.08, 0.06); break;
    case Shape::kDisc: sf = mesh::make_disc(0.05, 5); break;
    case Shape::kSphere: sf = mesh::make_icosphere(0.05, 2); break;
  }
  return mesh::build_mesh(sf.nodes, sf.faces, mat);
}

double min_sine(const Mesh& m) {
  double worst = 1;
  for (const auto& f : m.face_nodes)
    for (int c = 0; c < 3; ++c) {
      const Vec3d p = m.position[f[static_cast<std::size_t>(c)]];
      const Vec3d e1 = m.position[f[static_cast<std::size_t>((c + 1) % 3)]] - p;
      const Vec3d e2 = m.position[f[static_cast<std::size_t>((c + 2) % 3)]] - p;
      worst = std::fmin(worst, norm(cross(e1, e2)) / (norm(e1) * norm(e2)));
    }
  return worst;
}

struct Walker {
  std::mt19937 rng;
  Shape shape;
  double scale;
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }
  Vec3d on_surface(Vec3d p) const {
    if (shape == Shape::kSphere) return p * (0.05 / norm(p));
    p.z = 0;
    return p;
  }
  Vec3d next(const Mesh& m, const Vec3d& from) {
    const double r = uni(0, 1);
    if (r < 0.15) return m.position[std::uniform_int_distribution<Index>(0, static_cast<Index>(m.node_count() - 1))(rng)];
    if (r < 0.25) {  // onto an edge midpoint
      const Index e = std::uniform_int_distribution<Index>(0, static_cast<Index>(m.edge_count() - 1))(rng);
      return (m.position[m.hs_origin[2 * e]] + m.position[m.hs_origin[2 * e + 1]]) * 0.5;
    }
    const double len = r < 0.4 ? scale * 1e-6 : (r < 0.6 ? scale * 0.05 : scale * uni(0.1, 0.8));
    const Vec3d d{uni(-1, 1), uni(-1, 1), uni(-1, 1)};
    return on_surface(from + d * (len / std::fmax(norm(d), 1e-12)));
  }
};

void run_shape(Shape shape, int paths, std::uint32_t seed) {
  Walker w{std::mt19937(seed), shape, 0.06};
  Mesh m = make(shape);
  int failures = 0;
  std::uint64_t transitions = 0;
  double worst_single = 1, worst_any = 1;
  for (int p = 0; p < paths && failures == 0; ++p) {
    if (p % 8 == 0) m = make(shape);  // fresh mesh every 8 paths; the 7 others cut over earlier cuts
    CutSession s(m);
    const Index f = std::uniform_int_distribution<Index>(0, static_cast<Index>(m.face_count() - 1))(w.rng);
    const auto& c = m.face_nodes[f];
    const double a = w.uni(0, 1), b = w.uni(0, 1 - a);
    Vec3d tool = m.position[c[0]] * a + m.position[c[1]] * b + m.position[c[2]] * (1 - a - b);
    std::string where = "path " + std::to_string(p) + " seed " + std::to_string(seed);
    try {
      s.begin(f, tool);
      std::string rep = invariant_report(m);
      const int steps = std::uniform_int_distribution<int>(1, 25)(w.rng);
      for (int k = 0; k < steps && rep.empty(); ++k) {
        tool = w.next(m, tool);
        transitions += s.advance(tool);
        rep = invariant_report(m);
        if (!rep.empty()) where += " step " + std::to_string(k);
      }
      if (rep.empty()) {
        s.end();
        rep = invariant_report(m);
      }
      if (!rep.empty()) {
        ++failures;
        ADD_FAILURE() << where << ":\n" << rep;
      }
    } catch (const std::exception& e) {
      ++failures;
      ADD_FAILURE() << where << ": " << e.what();
    }
    // Slivers are avoided, not merged: crossings snap to nodes within `snap` of an edge's length and
    // tips keep a margin, so one cut over the grid's faces leaves no corner angle near 0 or 180
    // degrees. Cutting the same faces again subdivides the pieces further, so the bound compounds
    // (still never a zero-area face).
    if (failures == 0) {
      const double sine = min_sine(m);
      if (p % 8 == 0) {
        EXPECT_GT(sine, kOneCutMinSine) << where;
        worst_single = std::fmin(worst_single, sine);
      }
      EXPECT_GT(sine, 1e-9) << where;
      worst_any = std::fmin(worst_any, sine);
    }
  }
  std::printf("paths %d: transitions %llu, min corner sine after one cut %.3g, after repeated cuts %.3g\n", paths,
              static_cast<unsigned long long>(transitions), worst_single, worst_any);
  EXPECT_EQ(failures, 0);
  EXPECT_GT(transitions, static_cast<std::uint64_t>(paths));  // the paths really cut
}

TEST(Property, RandomCutsOnGrid) { run_shape(Shape::kGrid, path_count() / 3, 1); }
TEST(Property, RandomCutsOnDisc) { run_shape(Shape::kDisc, path_count() / 3, 2); }
TEST(Property, RandomCutsOnSphere) { run_shape(Shape::kSphere, path_count() / 3, 3); }

}  // namespace
}  // namespace hapticsim::cutting::test
