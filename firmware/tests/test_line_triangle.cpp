// Line-triangle test of blocks 530/540: interior, misses, ranges, sides, and the watertight cases:
// a line through an edge or a vertex is found by exactly one face.
#include "core/line_triangle.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace hc = hapticsim::core;

template <typename T>
class LineTriangleTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LineTriangleTest, Scalars);

namespace {

template <typename T>
struct Mesh {
  std::vector<hc::Vec3<T>> v;
  std::vector<std::array<int, 3>> f;
};

// n x n grid of unit cells in z = 0, optionally with jittered vertices; faces CCW from +z.
template <typename T>
Mesh<T> grid(int n, T jitter, unsigned seed) {
  Mesh<T> m;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const bool inner = i > 0 && j > 0 && i < n && j < n;
      const double jx = inner ? u(rng) * static_cast<double>(jitter) : 0.0;
      const double jy = inner ? u(rng) * static_cast<double>(jitter) : 0.0;
      const double jz = u(rng) * static_cast<double>(jitter);
      m.v.push_back({static_cast<T>(i + jx), static_cast<T>(j + jy), static_cast<T>(jz)});
    }
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      // Alternate the diagonal so vertices have 4, 6 and 8 faces around them.
      if ((i + j) % 2 == 0) {
        m.f.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        m.f.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      } else {
        m.f.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
        m.f.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
      }
    }
  return m;
}

template <typename T>
int count_hits(const Mesh<T>& m, const hc::Vec3<T>& o, const hc::Vec3<T>& d, hc::FaceSide side = hc::FaceSide::kEither) {
  int hits = 0;
  for (const auto& f : m.f) {
    hits += hc::intersect_line_triangle(o, d, m.v[f[0]], m.v[f[1]], m.v[f[2]], T(-1e6), T(1e6), side).hit ? 1 : 0;
  }
  return hits;
}

}  // namespace

TYPED_TEST(LineTriangleTest, InteriorHitGivesPointWeightsAndT) {
  using T = TypeParam;
  const hc::Vec3<T> a{0, 0, 0}, b{T(1), 0, 0}, c{0, T(1), 0};
  const auto h = hc::intersect_line_triangle<T>({T(0.25), T(0.25), T(-2)}, {0, 0, T(1)}, a, b, c, T(0), T(10));
  ASSERT_TRUE(h.hit);
  EXPECT_TRUE(h.along_normal);  // normal is +z, direction +z
  EXPECT_NEAR(h.t, T(2), T(1e-6));
  EXPECT_NEAR(h.bary[0], T(0.5), T(1e-6));
  EXPECT_NEAR(h.bary[1], T(0.25), T(1e-6));
  EXPECT_NEAR(h.bary[2], T(0.25), T(1e-6));
  EXPECT_NEAR(h.point.x, T(0.25), T(1e-6));
  EXPECT_NEAR(h.point.z, T(0), T(1e-6));
}

TYPED_TEST(LineTriangleTest, MissesOutsideOutOfRangeWrongSideAndDegenerate) {
  using T = TypeParam;
  const hc::Vec3<T> a{0, 0, 0}, b{T(1), 0, 0}, c{0, T(1), 0};
  const hc::Vec3<T> up{0, 0, T(1)};
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.8), T(0.8), T(-1)}, up, a, b, c, T(0), T(10)).hit);
  // Behind the origin: t = -1 is outside [0, 10].
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.2), T(0.2), T(1)}, up, a, b, c, T(0), T(10)).hit);
  // Too far: t = 2 > 1.
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.2), T(0.2), T(-2)}, up, a, b, c, T(0), T(1)).hit);
  // Side filter.
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.2), T(0.2), T(-1)}, up, a, b, c, T(0), T(10),
                                              hc::FaceSide::kAgainstNormal).hit);
  const auto down = hc::intersect_line_triangle<T>({T(0.2), T(0.2), T(1)}, -up, a, b, c, T(0), T(10));
  ASSERT_TRUE(down.hit);
  EXPECT_FALSE(down.along_normal);
  // Line in the plane of the face, degenerate face, zero direction, NaN.
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(-1), T(0.2), 0}, {T(1), 0, 0}, a, b, c, T(-9), T(9)).hit);
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.2), 0, T(-1)}, up, a, b, b * T(2), T(-9), T(9)).hit);
  EXPECT_FALSE(hc::intersect_line_triangle<T>({T(0.2), T(0.2), T(-1)}, {}, a, b, c, T(-9), T(9)).hit);
  const T nan = std::numeric_limits<T>::quiet_NaN();
  EXPECT_FALSE(hc::intersect_line_triangle<T>({nan, T(0.2), T(-1)}, up, a, b, c, T(-9), T(9)).hit);
}

// Lines exactly through edges and vertices of an exact grid (edge functions exactly zero): the
// symbolic perturbation gives each to exactly one face, for several directions.
TYPED_TEST(LineTriangleTest, ExactEdgesAndVerticesAreFoundExactlyOnce) {
  using T = TypeParam;
  const auto m = grid<T>(6, T(0), 1u);
  const hc::Vec3<T> dirs[] = {{0, 0, T(1)}, {0, 0, T(-1)}, {T(1), T(1), T(1)}, {T(-0.5), T(0.25), T(1)},
                              {T(1), 0, T(1)}};
  int tested = 0;
  for (const auto& d : dirs) {
    for (int j = 1; j < 6 * 2; ++j)
      for (int i = 1; i < 6 * 2; ++i) {
        // Half-integer steps: vertices (i, j even), edge midpoints and cell centres (diagonals).
        const hc::Vec3<T> q{static_cast<T>(i) * T(0.5), static_cast<T>(j) * T(0.5), 0};
        const hc::Vec3<T> o = q - d * T(2);
        EXPECT_EQ(count_hits(m, o, d), 1) << "through (" << q.x << ", " << q.y << ")";
        ++tested;
      }
  }
  EXPECT_GT(tested, 500);
}

// A vertex with a fan of 8 faces and the lines through it in many directions.
TYPED_TEST(LineTriangleTest, VertexFanFoundOnceFromEveryDirection) {
  using T = TypeParam;
  const auto m = grid<T>(4, T(0), 2u);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.7, 0.7);
  for (int k = 0; k < 300; ++k) {
    const hc::Vec3<T> d{static_cast<T>(u(rng)), static_cast<T>(u(rng)), T(1)};
    const hc::Vec3<T> q{T(2), T(2), 0};  // 8 faces meet here
    EXPECT_EQ(count_hits(m, q - d * T(3), d), 1);
    const hc::Vec3<T> r{T(1), T(2), 0};  // 4 faces meet here
    EXPECT_EQ(count_hits(m, r - d * T(3), d), 1);
  }
}

// A jittered (non-planar) grid: lines aimed at computed edge points and at vertices still cross it
// exactly once; the shared edge is evaluated once per direction, so the two faces never disagree.
TYPED_TEST(LineTriangleTest, JitteredMeshIsWatertightAtEdgesAndVertices) {
  using T = TypeParam;
  const auto m = grid<T>(8, T(0.3), 3u);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(m.f.size()) - 1);
  int lines = 0;
  for (int k = 0; k < 3000; ++k) {
    const auto& f = m.f[static_cast<std::size_t>(pick(rng))];
    const int e = k % 3;
    const hc::Vec3<T>& a = m.v[f[e]];
    const hc::Vec3<T>& b = m.v[f[(e + 1) % 3]];
    const T s = k % 5 == 0 ? T(0) : static_cast<T>(u(rng));  // every fifth line through a vertex
    const hc::Vec3<T> q = a + (b - a) * s;
    if (q.x <= T(0.01) || q.y <= T(0.01) || q.x >= T(7.99) || q.y >= T(7.99)) continue;  // mesh border
    const hc::Vec3<T> d{static_cast<T>(u(rng) - 0.5), static_cast<T>(u(rng) - 0.5), T(1)};
    EXPECT_EQ(count_hits(m, q - d * T(2), d), 1) << "line " << k;
    ++lines;
  }
  EXPECT_GT(lines, 2000);
}

TYPED_TEST(LineTriangleTest, SideFilterSplitsCrossingsOfAClosedSurface) {
  using T = TypeParam;
  // Octahedron, faces CCW from outside: a line through it enters once and leaves once.
  const hc::Vec3<T> px{T(1), 0, 0}, nx{T(-1), 0, 0}, py{0, T(1), 0}, ny{0, T(-1), 0}, pz{0, 0, T(1)}, nz{0, 0, T(-1)};
  Mesh<T> m;
  m.v = {px, nx, py, ny, pz, nz};
  m.f = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < 200; ++k) {
    const hc::Vec3<T> o{static_cast<T>(u(rng)), static_cast<T>(u(rng)), static_cast<T>(u(rng))};
    const hc::Vec3<T> d{static_cast<T>(u(rng)), static_cast<T>(u(rng)), T(0.5)};
    EXPECT_EQ(count_hits(m, o, d, hc::FaceSide::kAlongNormal), 1);
    EXPECT_EQ(count_hits(m, o, d, hc::FaceSide::kAgainstNormal), 1);
  }
}
