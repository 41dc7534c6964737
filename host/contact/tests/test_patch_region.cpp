// The one patch selection (patch_region.hpp) against its definition, computed here by brute force over every
// edge and face of the mesh: levels 0-1 simulated, level 2 the ring, every spring with a simulated end once, every
// face with all corners in the patch; the same region from the flat edge list and from host/mesh's navigation;
// repeated selects give the same answer (no marks left behind).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/patch_region.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"

using namespace hapticsim;
namespace hcn = hapticsim::contact;

namespace {

struct Expected {
  std::set<std::int32_t> simulated, ring, faces;
  std::set<std::int32_t> springs;
};

Expected brute(const mesh::Mesh& m, std::int32_t face) {
  Expected x;
  std::set<std::int32_t> level0;
  for (const auto v : m.face_nodes[static_cast<std::size_t>(face)]) level0.insert(static_cast<std::int32_t>(v));
  auto ends = [&](std::size_t e) {
    return std::pair{static_cast<std::int32_t>(m.hs_origin[2 * e]), static_cast<std::int32_t>(m.hs_origin[2 * e + 1])};
  };
  x.simulated = level0;
  for (std::size_t e = 0; e < m.edge_count(); ++e) {
    const auto [a, b] = ends(e);
    if (level0.count(a)) x.simulated.insert(b);
    if (level0.count(b)) x.simulated.insert(a);
  }
  for (std::size_t e = 0; e < m.edge_count(); ++e) {
    const auto [a, b] = ends(e);
    const bool sa = x.simulated.count(a) > 0, sb = x.simulated.count(b) > 0;
    if (sa && !sb) x.ring.insert(b);
    if (sb && !sa) x.ring.insert(a);
    if (sa || sb) x.springs.insert(static_cast<std::int32_t>(e));
  }
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    bool all = true;
    for (const auto v : m.face_nodes[f]) {
      all = all && (x.simulated.count(static_cast<std::int32_t>(v)) || x.ring.count(static_cast<std::int32_t>(v)));
    }
    if (all) x.faces.insert(static_cast<std::int32_t>(f));
  }
  return x;
}

}  // namespace

TEST(PatchRegion, EqualsItsDefinitionOnEveryFaceAndFromBothSources) {
  const auto disc = mesh::make_disc(0.03, 6);
  mesh::Material mat;
  const mesh::Mesh m = mesh::build_mesh(disc.nodes, disc.faces, mat);
  const hcn::SpringMesh sm = hcn::spring_mesh_from(m);
  const hcn::FaceAdjacency adj(m);
  hcn::PatchRegionFinder from_mesh, from_edges;
  from_mesh.build(m);
  from_edges.build(sm.position.size(), sm.edges);
  hcn::PatchRegion r, q;
  for (std::int32_t f = 0; f < static_cast<std::int32_t>(m.face_count()); ++f) {
    from_mesh.select(f, sm.triangles, adj, r);
    const Expected x = brute(m, f);
    ASSERT_EQ(r.face, f);
    ASSERT_FALSE(r.faces.empty());
    EXPECT_EQ(r.faces[0], f) << "the contact face first";
    // The contact face's corners first.
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(r.simulated[k], static_cast<std::int32_t>(m.face_nodes[static_cast<std::size_t>(f)][k]));
    EXPECT_EQ(std::set<std::int32_t>(r.simulated.begin(), r.simulated.end()), x.simulated) << f;
    EXPECT_EQ(r.simulated.size(), x.simulated.size()) << f << ": each node once";
    EXPECT_EQ(std::set<std::int32_t>(r.ring.begin(), r.ring.end()), x.ring) << f;
    EXPECT_EQ(r.ring.size(), x.ring.size()) << f;
    EXPECT_EQ(std::set<std::int32_t>(r.faces.begin(), r.faces.end()), x.faces) << f;
    EXPECT_EQ(r.faces.size(), x.faces.size()) << f;
    std::set<std::int32_t> springs;
    for (const auto& s : r.springs) {
      EXPECT_TRUE(x.simulated.count(s.a)) << f << ": a spring's first end is simulated";
      springs.insert(s.edge);
    }
    EXPECT_EQ(springs, x.springs) << f;
    EXPECT_EQ(r.springs.size(), x.springs.size()) << f << ": each spring once";
    // The flat edge list (the same edge ids) gives the same sets; a second select the same region.
    from_edges.select(f, sm.triangles, adj, q);
    EXPECT_EQ(std::set<std::int32_t>(q.simulated.begin(), q.simulated.end()), x.simulated);
    EXPECT_EQ(std::set<std::int32_t>(q.ring.begin(), q.ring.end()), x.ring);
    EXPECT_EQ(q.springs.size(), r.springs.size());
    from_mesh.select(f, sm.triangles, adj, q);
    EXPECT_EQ(q.simulated, r.simulated);
    EXPECT_EQ(q.ring, r.ring);
    EXPECT_EQ(q.faces, r.faces);
  }
  EXPECT_THROW(from_mesh.select(static_cast<std::int32_t>(m.face_count()), sm.triangles, adj, r), std::out_of_range);
  EXPECT_THROW(from_mesh.select(-1, sm.triangles, adj, r), std::out_of_range);
}
