// The explicit-integration stability check of DESIGN.md "Numerics", run on every scene at load:
// an undamped node of mass m held by springs of total stiffness K is stable under explicit (and
// semi-implicit) integration only for dt < dt_crit = 2 sqrt(m / K). K sums the node's edge springs,
// its home spring ([0044]) and the mesh-connecting springs ([0130]) that touch it.
#pragma once

#include <cstddef>
#include <vector>

#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::mesh {

struct NodeStability {
  Index object = 0, node = 0;
  double mass = 0;       // kg
  double stiffness = 0;  // K, N/m
  double dt_crit = 0;    // s (infinite for a node with K = 0)
};

struct StabilityReport {
  std::vector<NodeStability> worst;  // the smallest dt_crit first
  double dt_crit = 0;                // over the whole scene (s)
  double step = 0;                   // solver.dt / solver.substeps (s)
  bool bound_applies = true;         // false for implicit_euler (unconditionally stable)
  bool passes = true;                // !bound_applies || step < dt_crit
  unsigned substeps_needed = 1;      // smallest substep count with dt / substeps < dt_crit
};

// K per node of one mesh: home_ks plus the ks of every edge spring at the node. O(N + E).
[[nodiscard]] std::vector<double> node_stiffness(const Mesh& m);
// The whole scene. O(total nodes + edges + connector springs + N log worst_count).
[[nodiscard]] StabilityReport check_stability(const Scene& scene, std::size_t worst_count = 5);

}  // namespace hapticsim::mesh
