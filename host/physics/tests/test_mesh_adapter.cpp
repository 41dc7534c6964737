// The hapticsim::mesh adapter: a generated mesh becomes a spring system the engine pokes.
#include "hapticsim/physics/mesh_adapter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "hapticsim/physics/propagation.hpp"

namespace hp = hapticsim::physics;
namespace hm = hapticsim::mesh;

TEST(MeshAdapter, DiscFromTheMeshLibraryIsPokedAndMatchesItsReference) {
  const hm::Surface disc = hm::make_disc(0.01, 5);
  const hm::Mesh mesh = hm::build_mesh(disc.nodes, disc.faces, hm::Material{});
  hp::SpringSystem s = hp::from_mesh(mesh);
  ASSERT_EQ(s.node_count(), mesh.node_count());
  ASSERT_EQ(s.spring_count(), mesh.edge_count());
  std::size_t ends = 0;
  for (std::uint32_t n = 0; n < s.node_count(); ++n) ends += s.degree(n);
  EXPECT_EQ(ends, 2 * s.spring_count());
  hp::PropagationConfig cfg;
  cfg.integrator = hp::Integrator::kImplicitEuler;
  cfg.dt = 1e-3;
  cfg.groups[0].min_displacement = 1e-12;
  hp::Propagator prop(s, cfg);
  const std::uint32_t x[] = {0};  // the centre node
  const hp::Vec3d p[] = {s.home[0] + hp::Vec3d{0, 0, -1e-3}};
  prop.displace(x, p);
  for (int i = 0; i < 150 && prop.step(); ++i) {
  }
  const hp::ReferenceResult r = hp::solve_static_equilibrium(s, x, p);
  ASSERT_TRUE(r.converged);
  // The dynamic run stops at its continue threshold, close to (not at) the Newton equilibrium.
  EXPECT_NEAR(prop.held_force().z, r.held_force.z, 1e-2 * std::fabs(r.held_force.z));
}

TEST(MeshAdapter, BadConnectingSpringIsReported) {
  const hm::Surface g = hm::make_grid(2, 2, 1.0, 1.0);
  const hm::Mesh mesh = hm::build_mesh(g.nodes, g.faces, hm::Material{});
  const hp::ExtraSpring bad[] = {{0, 99, 1.0, 0.0, 0.1}};
  try {
    (void)hp::from_mesh(mesh, hp::ForceLaw::kHooke, 2.0, bad, "organ.toml");
    FAIL();
  } catch (const hp::PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("organ.toml: extra[0] = (0, 99): expected two distinct node indices < 9"),
              std::string::npos);
  }
}
