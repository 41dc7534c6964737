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
};

// Appends one kBadParameter issue per out-of-range (or NaN) field, naming it "material.<field>".
void validate_material(const Material& mat, std::vector<Issue>& out);

}  // namespace hapticsim::mesh
