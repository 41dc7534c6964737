// The material of one object: what the builder writes into the node and edge-spring arrays, plus the
// per-object constants later subsystems read (cutting threshold [0112], friction [0130]). SI units.
#pragma once

#include <vector>

#include "hapticsim/mesh/issue.hpp"

namespace hapticsim::mesh {

struct Material {
  double node_mass = 1e-3;            // kg per node, > 0 ([0043] mass value 236D)
  double ks = 10.0;                   // edge spring constant, N/m, > 0
  double kd = 0.05;                   // edge spring damping, N s/m, >= 0
  double kr = 1.0;                    // rest length factor, 0 < k_r <= 1 ([0042]; < 1 pre-tensions the mesh)
  double home_ks = 5.0;               // home spring constant, N/m, >= 0 ([0037], [0044])
  double home_kd = 0.05;              // home spring damping, N s/m, >= 0
  double cut_force_threshold = 0.0;   // N, >= 0; 0 = this object cannot be cut ([0112])
  double cut_hysteresis = 0.0;        // 0 <= h <= 0.99: a cut stops below (1 - h) x the threshold ([0117]: 0)
  double cut_give = 0.5;              // 0 <= g <= 1: the rendered force drops by this share while cutting ([0112])
  double friction = 0.0;              // Coulomb coefficient, >= 0 ([0130], fifth bullet)
  // A cut's new nodes rest on the undeformed surface (true) or where they were made ([0115] literally).
  bool cut_home_on_surface = true;
  // [0130] second bullet: 0 is Hooke's law (equation (1)); p >= 1 makes every spring pull with ks |e|^p (ks in
  // N/m^p), in the host's propagation and on the board.
  double spring_power = 0.0;
  // Claims 10-12, 40-44: > 0 gives every edge spring a return half-spring of this many times its ks and kd, and the
  // haptic force comes from the return halves (and the home spring); the deformation stays the forward springs'.
  // 0: the force is the net spring force.
  double return_scale = 0.0;
  // [0067]: the half-spring data model, each directed half-edge spring at ks/2 (the edge's two halves act on its
  // two ends, so a node feels half the full model's ks).
  bool half_edge_springs = false;

  // Physical form (0 = not used; each replaces the per-node / per-edge constant above it when set, and
  // apply_physical_material() fills the mesh from the triangles' geometry, so the feel does not depend on
  // the resolution). Areal density is either given or density x thickness.
  double areal_density = 0.0;   // kg/m^2: node mass = areal density x the node's area (a third of its faces')
  double youngs_modulus = 0.0;  // Pa, with thickness and poisson_ratio: the membrane's edge springs
  double poisson_ratio = 1.0 / 3.0;
  double thickness = 0.0;       // m
  double home_stiffness = 0.0;  // N/m per m^2 of surface: home_ks = this x the node's area
  double damping_ratio = -1.0;  // >= 0: kd and home_kd as this share of each spring's critical damping
};

// Appends one kBadParameter issue per out-of-range (or NaN) field, naming it "material.<field>".
void validate_material(const Material& mat, std::vector<Issue>& out);

}  // namespace hapticsim::mesh
