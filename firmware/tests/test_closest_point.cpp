// closest_point_weights against a brute-force search over the triangle, inside, beyond each edge and each
// vertex, and on a degenerate face.
#include "core/closest_point.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace hc = hapticsim::core;
using V = hc::Vec3<double>;

namespace {

V at(const V& a, const V& b, const V& c, const double (&w)[3]) { return a * w[0] + b * w[1] + c * w[2]; }

// The nearest of a fine lattice of points of the triangle.
double brute_distance(const V& p, const V& a, const V& b, const V& c) {
  double best = 1e300;
  constexpr int kN = 400;
  for (int i = 0; i <= kN; ++i) {
    for (int j = 0; i + j <= kN; ++j) {
      const double w[3] = {1.0 - (i + j) / double(kN), i / double(kN), j / double(kN)};
      best = std::min(best, hc::norm(at(a, b, c, w) - p));
    }
  }
  return best;
}

}  // namespace

TEST(ClosestPoint, MatchesTheNearestPointOfTheTriangleEverywhere) {
  const V a{0, 0, 0}, b{0.01, 0, 0}, c{0.002, 0.008, 0.001};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.01, 0.02);
  for (int k = 0; k < 300; ++k) {
    const V p{u(rng), u(rng), u(rng) * 0.2};
    double w[3];
    hc::closest_point_weights(p, a, b, c, w);
    for (const double x : w) EXPECT_GE(x, -1e-12);
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
    // The lattice is 25 um at most from any triangle point: the exact answer is never farther than it.
    EXPECT_LE(hc::norm(at(a, b, c, w) - p), brute_distance(p, a, b, c) + 1e-12) << k;
  }
}

TEST(ClosestPoint, RegionsGiveTheirVertexOrEdge) {
  const V a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  double w[3];
  hc::closest_point_weights(V{-1, -1, 0.3}, a, b, c, w);
  EXPECT_EQ(w[0], 1.0);
  hc::closest_point_weights(V{2, -0.5, 0}, a, b, c, w);
  EXPECT_EQ(w[1], 1.0);
  hc::closest_point_weights(V{0.5, -2, -0.1}, a, b, c, w);  // beyond edge ab
  EXPECT_DOUBLE_EQ(w[0], 0.5);
  EXPECT_DOUBLE_EQ(w[1], 0.5);
  EXPECT_EQ(w[2], 0.0);
  hc::closest_point_weights(V{1, 1, 0}, a, b, c, w);  // beyond edge bc
  EXPECT_EQ(w[0], 0.0);
  EXPECT_DOUBLE_EQ(w[1], 0.5);
  hc::closest_point_weights(V{0.2, 0.3, 0.5}, a, b, c, w);  // above the inside
  EXPECT_DOUBLE_EQ(w[1], 0.2);
  EXPECT_DOUBLE_EQ(w[2], 0.3);
}

TEST(ClosestPoint, DegenerateFaceGivesFiniteWeights) {
  const V a{0, 0, 0};
  double w[3];
  hc::closest_point_weights(V{1, 2, 3}, a, a, a, w);
  EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
  for (const double x : w) EXPECT_TRUE(std::isfinite(x));
  // Two equal vertices: the one edge left.
  const V c{1, 0, 0};
  for (const V& p : {V{0.5, 1, 0}, V{-1, 0.2, 0}, V{2, -1, 0.5}, V{0.3, 0, 0}}) {
    for (int order = 0; order < 3; ++order) {
      const V x[3] = {order == 0 ? c : a, order == 1 ? c : a, order == 2 ? c : a};
      hc::closest_point_weights(p, x[0], x[1], x[2], w);
      for (const double v : w) EXPECT_TRUE(std::isfinite(v)) << order;
      EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
      const V q = x[0] * w[0] + x[1] * w[1] + x[2] * w[2];
      const double t = std::clamp(p.x, 0.0, 1.0);
      EXPECT_NEAR(hc::norm(q - V{t, 0, 0}), 0.0, 1e-12) << order;
    }
  }
}
