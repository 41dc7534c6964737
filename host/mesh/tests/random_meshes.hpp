// Random test meshes: generator surfaces with scrambled node ids, face order and starting corners, so
// tests don't depend on the generators' tidy numbering. Deterministic for a given seed.
#pragma once

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::mesh::testing {

inline Surface scramble(Surface s, std::mt19937& rng) {
  std::vector<Index> perm(s.nodes.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Vec3d> nodes(s.nodes.size());
  for (std::size_t i = 0; i < perm.size(); ++i) nodes[perm[i]] = s.nodes[i];
  for (Triangle& t : s.faces) {
    for (Index& v : t) v = perm[v];
    std::rotate(t.begin(), t.begin() + static_cast<long>(rng() % 3), t.end());  // same orientation ([0034])
  }
  std::shuffle(s.faces.begin(), s.faces.end(), rng);
  s.nodes = std::move(nodes);
  return s;
}

// One of: grid (random size, jittered), disc, icosphere, each scrambled.
inline Surface random_surface(std::mt19937& rng) {
  std::uniform_int_distribution<unsigned> kind(0, 2);
  Surface s;
  switch (kind(rng)) {
    case 0: {
      std::uniform_int_distribution<unsigned> n(1, 14);
      s = make_grid(n(rng), n(rng), 1.0, 0.7);
      std::uniform_real_distribution<double> j(-0.01, 0.01);
      for (Vec3d& v : s.nodes) v += Vec3d{j(rng), j(rng), j(rng)};
      break;
    }
    case 1: s = make_disc(0.05, std::uniform_int_distribution<unsigned>(1, 8)(rng)); break;
    default: s = make_icosphere(0.02, std::uniform_int_distribution<unsigned>(0, 3)(rng)); break;
  }
  return scramble(std::move(s), rng);
}

}  // namespace hapticsim::mesh::testing
