#include "hapticsim/contact/face_adjacency.hpp"

#include <algorithm>
#include <tuple>

namespace hapticsim::contact {

FaceAdjacency::FaceAdjacency(std::size_t node_count, std::span<const Triangle> tris) {
  std::vector<std::int32_t> begin(node_count + 1, 0);
  for (const Triangle& t : tris)
    for (const std::int32_t n : t) ++begin[static_cast<std::size_t>(n) + 1];
  for (std::size_t i = 0; i < node_count; ++i) begin[i + 1] += begin[i];
  std::vector<std::int32_t> items(tris.size() * 3);
  std::vector<std::int32_t> fill(begin.begin(), begin.end() - 1);
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (const std::int32_t n : tris[f]) items[static_cast<std::size_t>(fill[static_cast<std::size_t>(n)]++)] = static_cast<std::int32_t>(f);
  node_faces_.assign_csr(begin, items);

  // Edge neighbours: sort (min, max, face, corner) and pair equal keys.
  struct Key {
    std::int32_t lo, hi, face, corner;
  };
  std::vector<Key> keys;
  keys.reserve(tris.size() * 3);
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = tris[f][static_cast<std::size_t>(k)], b = tris[f][static_cast<std::size_t>((k + 1) % 3)];
      keys.push_back({std::min(a, b), std::max(a, b), static_cast<std::int32_t>(f), k});
    }
  std::sort(keys.begin(), keys.end(),
            [](const Key& x, const Key& y) { return std::tie(x.lo, x.hi, x.face) < std::tie(y.lo, y.hi, y.face); });
  edge_nbr_.assign(tris.size() * 3, -1);
  for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
    // A manifold edge has exactly two faces; anything else stays a boundary for block 540.
    if (keys[i].lo == keys[i + 1].lo && keys[i].hi == keys[i + 1].hi &&
        (i + 2 >= keys.size() || keys[i + 2].lo != keys[i].lo || keys[i + 2].hi != keys[i].hi) &&
        (i == 0 || keys[i - 1].lo != keys[i].lo || keys[i - 1].hi != keys[i].hi)) {
      edge_nbr_[static_cast<std::size_t>(keys[i].face) * 3 + static_cast<std::size_t>(keys[i].corner)] = keys[i + 1].face;
      edge_nbr_[static_cast<std::size_t>(keys[i + 1].face) * 3 + static_cast<std::size_t>(keys[i + 1].corner)] = keys[i].face;
      ++i;
    }
  }
}

void FaceAdjacency::node_neighbours(std::span<const Triangle> tris, std::int32_t f, std::vector<std::int32_t>& out) const {
  const Triangle& t = tris[static_cast<std::size_t>(f)];
  const std::size_t start = out.size();
  for (const std::int32_t n : t) {
    for (const std::int32_t g : node_faces(n)) {
      if (g == f) continue;
      const Triangle& u = tris[static_cast<std::size_t>(g)];
      int shared = 0;
      for (const std::int32_t a : u)
        for (const std::int32_t b : t) shared += a == b ? 1 : 0;
      if (shared != 1) continue;
      if (std::find(out.begin() + static_cast<std::ptrdiff_t>(start), out.end(), g) == out.end()) out.push_back(g);
    }
  }
}

}  // namespace hapticsim::contact
