// The damped tissue grid and the converged session settings the whole-mesh contact tests share: the grid
// of host/scenes/grid.toml, smaller (5 mm cells, soft home springs, damped), and method 600 run far past
// any iteration budget so that it serves as the reference the bounded runs are measured against.
#pragma once

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::contact::testing {

inline mesh::Mesh damped_grid_tissue(unsigned n, double cell = 0.005) {
  mesh::Material mat;
  mat.node_mass = 5e-4;
  mat.ks = 80;
  mat.kd = 0.2;
  mat.home_ks = 20;
  mat.home_kd = 0.1;
  const mesh::Surface s = mesh::make_grid(n, n, cell * n, cell * n);
  return mesh::build_mesh(s.nodes, s.faces, mat, {});
}

inline SessionParams converged_session(core::Technique t) {
  SessionParams sp;
  sp.technique.technique = t;
  sp.technique.max_iterations = 400;
  sp.technique.tolerance = 1e-12;
  sp.technique.relax.stop_displacement = 1e-13;
  sp.technique.relax.max_passes = 2000;
  return sp;
}

}  // namespace hapticsim::contact::testing
