// Material in physical units and the scene's rest state.
//
// apply_physical_material: a Material's physical form (areal density, Young's modulus with Poisson ratio and
// thickness, home stiffness per unit area, a damping ratio) becomes per-node and per-edge constants from the
// triangles' home geometry, so the same tissue feels the same at any resolution:
//   node mass   m_i = rho_A * A_i                       A_i: a third of the area of the faces around node i
//   home spring k_i = k_A * A_i
//   edge spring k_e = E t * 4 / (3 (1 + nu)) * sum_{faces T at e} A_T / |e|^2
// The edge formula is Van Gelder's for triangulated spring meshes (k_e = E t sum A_T / |e|^2), which a
// spring lattice reproduces at its own Poisson ratio 1/3; for another nu the factor keeps the shear modulus
// E / (2 (1 + nu)). Damping ratio z: each spring's kd = 2 z sqrt(k m), m the node's mass for a home spring and
// the reduced mass m_a m_b / (m_a + m_b) for an edge spring. Fields left at their "unused" value keep the
// material's per-node / per-edge constant.
//
// settle_pretension: with k_r < 1 (or connectors) the home configuration is not in equilibrium: the edge
// springs pull every node of a curved surface or of a boundary. This moves each node's home anchor (the zero
// of its home spring) by -F_i / home_ks_i, F_i the net spring force at the home positions, so the user's
// geometry is the static equilibrium with the tension in it and nothing moves until touched. Positions and
// rest lengths stay; a node without a home spring cannot be settled (reported).
#pragma once

#include <string>
#include <vector>

#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/material.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

struct Scene;

// True when any physical field is set (the per-node / per-edge constants it replaces may then be absent).
[[nodiscard]] bool has_physical_form(const Material& mat);

// Overwrites mass / home_ks / home_kd per node and ks / kd per edge from the home geometry where the
// material's physical form says so, and sets the material's scalar constants to the means (what elements
// a cut adds get). O(N + E + F).
void apply_physical_material(Mesh& m, Material& mat);

// The means apply_physical_material would give, from a surface before it is built (so build_mesh's
// material validation sees positive constants). O(N + F log F).
void physical_means(const Surface& s, Material& mat);

struct SettleReport {
  std::size_t nodes_moved = 0;   // home anchors moved
  double max_shift = 0.0;        // m, the largest anchor move
  double max_force = 0.0;        // N, the largest net force at home before
  std::size_t unsettled = 0;     // nodes with a net force but no home spring (they will move)
};

// Settles every object of the scene (edge springs with the material's law, plus the connectors) at its
// home positions; positions must equal homes (as load_scene leaves them). O(N + E + connectors).
SettleReport settle_pretension(Scene& scene);

}  // namespace hapticsim::mesh
