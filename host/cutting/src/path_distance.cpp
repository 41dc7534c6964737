#include "hapticsim/cutting/path_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hapticsim::cutting {
namespace {

using mesh::Vec3d;

double distance_to_segment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
  const Vec3d ab = b - a;
  const double l2 = dot(ab, ab);
  const double t = l2 > 0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
  return norm(p - (a + ab * t));
}

}  // namespace

double directed_distance(std::span<const Vec3d> a, std::span<const Vec3d> b, double spacing) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  if (!(spacing > 0)) spacing = std::numeric_limits<double>::max();
  double worst = distance_to_polyline(a.front(), b);
  for (std::size_t i = 1; i < a.size(); ++i) {
    const Vec3d d = a[i] - a[i - 1];
    const double len = norm(d);
    const auto n = static_cast<std::size_t>(std::ceil(len / spacing));
    for (std::size_t k = 1; k <= n; ++k)
      worst = std::fmax(worst, distance_to_polyline(a[i - 1] + d * (static_cast<double>(k) / static_cast<double>(n)), b));
  }
  return worst;
}

double distance_to_polyline(const Vec3d& p, std::span<const Vec3d> b) {
  if (b.empty()) return std::numeric_limits<double>::infinity();
  double best = norm(p - b.front());
  for (std::size_t i = 1; i < b.size(); ++i) best = std::fmin(best, distance_to_segment(p, b[i - 1], b[i]));
  return best;
}

double hausdorff_distance(std::span<const Vec3d> a, std::span<const Vec3d> b, double spacing) {
  return std::fmax(directed_distance(a, b, spacing), directed_distance(b, a, spacing));
}

double mean_home_edge_length(const mesh::Mesh& m) {
  const std::size_t e = m.edge_count();
  if (e == 0) return 0;
  double sum = 0;
  for (std::size_t k = 0; k < e; ++k) sum += norm(m.home[m.hs_origin[2 * k]] - m.home[m.hs_origin[2 * k + 1]]);
  return sum / static_cast<double>(e);
}

}  // namespace hapticsim::cutting
