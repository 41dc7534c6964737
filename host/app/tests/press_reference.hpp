// The converged contact force of a straight press for the app's tests: FullMeshReference (the whole mesh, or a
// patch given as a mesh with its ring pinned, in static equilibrium per sample) with push face, the tool coming
// straight down (-z) from 2 mm above `point` to `depth` below it; and the face a tool straight above a point meets.
#pragma once
#include <limits>
#include <memory>
#include <utility>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"

namespace hapticsim::app::test {

// The force along the contact face's normal at the deepest sample (0 when not in contact there).
inline double press_force(contact::SpringMesh& sm, contact::ContactWorld& world, physics::SpringSystem sys,
                          const mesh::Vec3d& point, double depth) {
  contact::SessionParams sp;
  sp.technique.technique = core::Technique::kPushFace;
  sp.technique.combine = core::default_combine(core::Technique::kPushFace);
  sp.technique.max_iterations = 400;
  sp.technique.tolerance = 1e-12;
  sp.technique.relax.stop_displacement = 1e-13;
  sp.technique.relax.max_passes = 2000;
  contact::ToolPointSession session(sp);
  contact::FullMeshReference ref(sm, world, std::move(sys));
  double f = 0;
  const int steps = 5;
  for (int i = 0; i <= steps; ++i) {
    const double z = point.z + 0.002 - (depth + 0.002) * i / steps;
    const auto s = ref.sample(session, {point.x, point.y, z}, {0, 0, 1}, i == 0 ? 0.0 : 0.01);
    f = s.point.in_contact ? s.point.out.normal : 0.0;
  }
  return f;
}

// The topmost face of `m` straight below (x, y) and the point on it (home positions).
inline std::pair<mesh::Index, mesh::Vec3d> face_below(const mesh::Mesh& m, double x, double y) {
  std::pair<mesh::Index, mesh::Vec3d> best{mesh::kNone, {0, 0, -std::numeric_limits<double>::infinity()}};
  for (mesh::Index f = 0; f < m.face_count(); ++f) {
    const auto& t = m.face_nodes[f];
    const mesh::Vec3d a = m.home[t[0]], b = m.home[t[1]], c = m.home[t[2]];
    const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if (det == 0) continue;
    const double u = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
    const double w = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
    if (u < 0 || w < 0 || u + w > 1) continue;
    const double z = a.z + u * (b.z - a.z) + w * (c.z - a.z);
    if (z > best.second.z) best = {f, {x, y, z}};
  }
  return best;
}

}  // namespace hapticsim::app::test
