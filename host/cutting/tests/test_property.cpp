// Property test: random cut strokes over several meshes (open grid, disc, closed sphere, the layered organ's outer
// surface, an organ read from OBJ), with the invariants checked after every begin/advance/end and zero failures
// allowed (the generator of host/cutting/stress, shared with the stress target hapticsim-cut-stress).
// Stroke count: HAPTICSIM_CUT_PATHS if set; else 3000 (Release) or 300 under the sanitizers.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "random_strokes.hpp"

namespace hapticsim::cutting::test {
namespace {

using stress::Shape;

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

// Slivers are avoided, not merged: crossings snap to nodes within `snap` of an edge's length and tips keep a
// margin, so one cut leaves no corner angle near 0 or 180 degrees. Cutting the same faces again subdivides the
// pieces further, so the bound compounds (still never a zero-area face).
constexpr double kOneCutMinSine = 5e-3;

void run_shape(Shape shape, int paths, std::uint32_t seed) {
  const stress::StrokeReport r = stress::run_strokes(shape, paths, seed);
  std::printf("%s, %d strokes: transitions %llu, min corner sine after one cut %.3g, after repeated cuts %.3g\n",
              stress::to_string(shape), r.strokes, static_cast<unsigned long long>(r.transitions), r.min_sine_one_cut,
              r.min_sine_any);
  EXPECT_EQ(r.failures, 0) << r.first_failure;
  EXPECT_GT(r.min_sine_one_cut, kOneCutMinSine);
  EXPECT_GT(r.min_sine_any, 1e-9);
  EXPECT_GT(r.transitions, static_cast<std::uint64_t>(paths));  // the strokes really cut
}

TEST(Property, RandomCutsOnGrid) { run_shape(Shape::kGrid, path_count() / 5, 1); }
TEST(Property, RandomCutsOnDisc) { run_shape(Shape::kDisc, path_count() / 5, 2); }
TEST(Property, RandomCutsOnSphere) { run_shape(Shape::kSphere, path_count() / 5, 3); }
TEST(Property, RandomCutsOnTheLayeredOrgan) { run_shape(Shape::kLayeredOrgan, path_count() / 5, 4); }
TEST(Property, RandomCutsOnAnObjOrgan) { run_shape(Shape::kObjOrgan, path_count() / 5, 5); }

}  // namespace
}  // namespace hapticsim::cutting::test
