#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include "hapticsim/app/patch_builder.hpp"
#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/physics_bridge.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "press_reference.hpp"
#include "protocol/transport.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

namespace {

const mesh::Mesh& disc() {
  static const mesh::Scene s = mesh::load_scene(scene_path("default.toml"));
  return s.objects.front().mesh;
}

}  // namespace

TEST(PatchBuilder, InteriorFacePatchHasLevelOneNodesRingAndHomeSprings) {
  const mesh::Mesh& m = disc();
  app::PatchBuilder b;
  // An interior face: none of its nodes on the boundary.
  mesh::Index face = mesh::kNone;
  for (mesh::Index f = 0; f < m.face_count() && face == mesh::kNone; ++f) {
    bool interior = true;
    for (auto v : m.face_nodes[f]) interior = interior && !mesh::is_boundary_node(m, v);
    if (interior) face = f;
  }
  ASSERT_NE(face, mesh::kNone);
  const auto p = b.build(m, face, PatchSpec{.patch_id = 7, .features = protocol::feature_bits::kPushFace});
  const auto& msg = p.msg;
  EXPECT_EQ(msg.patch_id, 7);
  ASSERT_GE(p.board_nodes.size(), 6u);
  // Level 0 is the face, the contact face is patch face 0 and its corners are patch nodes 0..2.
  EXPECT_EQ(p.faces.front(), face);
  std::set<mesh::Index> corners(m.face_nodes[face].begin(), m.face_nodes[face].end());
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(corners.count(p.board_nodes[static_cast<std::size_t>(k)]));
  // Every ring node is outside the board set; every spring's a is a board node; protocol 2.0: no spring
  // joins a node to itself, the home springs are in the node records with the mesh's per-node constants.
  std::set<mesh::Index> board(p.board_nodes.begin(), p.board_nodes.end());
  for (auto r : p.ring_nodes) EXPECT_FALSE(board.count(r));
  EXPECT_FALSE(p.ring_nodes.empty());
  for (std::size_t s = 0; s < msg.spring_count; ++s) {
    EXPECT_LT(msg.springs[s].a, msg.node_count);
    EXPECT_LT(msg.springs[s].b, msg.node_count + msg.ring_count);
    EXPECT_NE(msg.springs[s].a, msg.springs[s].b) << "spring " << s;
  }
  for (std::size_t k = 0; k < msg.node_count; ++k) {
    EXPECT_EQ(msg.nodes[k].home_k_s, static_cast<float>(m.home_ks[p.board_nodes[k]])) << "node " << k;
    EXPECT_EQ(msg.nodes[k].home_k_d, static_cast<float>(m.home_kd[p.board_nodes[k]])) << "node " << k;
    EXPECT_GT(msg.nodes[k].home_k_s, 0.0f);
    // The host id is the mesh node, so the board can carry its state across a swap (protocol 2.2).
    EXPECT_EQ(msg.nodes[k].id, static_cast<std::uint32_t>(p.board_nodes[k])) << "node " << k;
  }
  for (std::size_t f = 0; f < msg.face_count; ++f) {
    for (auto v : msg.faces[f].n) EXPECT_LT(v, msg.node_count + msg.ring_count);
    EXPECT_EQ(msg.faces[f].id, static_cast<std::uint32_t>(p.faces[f])) << "face " << f;
  }
  // Positions are relative to the origin at the contact face (small numbers).
  for (std::size_t k = 0; k < msg.node_count; ++k) {
    EXPECT_LT(std::abs(msg.nodes[k].home[0]), 0.05f);
    EXPECT_GT(msg.nodes[k].mass, 0.0f);
  }
  // It encodes (the capacities and ranges of the wire format hold).
  std::uint8_t tid = 0;
  int frames = 0;
  const auto r = protocol::send(msg, protocol::Profile::kFd, tid, [&](const protocol::Frame&) { ++frames; });
  EXPECT_EQ(r.error, protocol::Error::kOk);
  EXPECT_GT(frames, 1);
}

TEST(PatchBuilder, PerNodeHomeSpringsFollowTheMeshNotOneGlobalValue) {
  // [0044]: each node may carry its own home spring. Stiff and zero extremes on neighbouring nodes must
  // reach the board unchanged, and a node without a home spring sends zeros rather than a stand-in.
  mesh::Mesh m = disc();
  app::PatchBuilder b;
  const mesh::Index face = 0;
  const auto& fn = m.face_nodes[face];
  m.home_ks[fn[0]] = 1.0e5;
  m.home_kd[fn[0]] = 3.5;
  m.home_ks[fn[1]] = 0.0;
  m.home_kd[fn[1]] = 0.0;
  const auto p = b.build(m, face, PatchSpec{.patch_id = 2, .features = protocol::feature_bits::kPushFace});
  bool seen_stiff = false, seen_zero = false;
  for (std::size_t k = 0; k < p.msg.node_count; ++k) {
    const mesh::Index v = p.board_nodes[k];
    EXPECT_EQ(p.msg.nodes[k].home_k_s, static_cast<float>(m.home_ks[v]));
    EXPECT_EQ(p.msg.nodes[k].home_k_d, static_cast<float>(m.home_kd[v]));
    seen_stiff = seen_stiff || (v == fn[0] && p.msg.nodes[k].home_k_s == 1.0e5f);
    seen_zero = seen_zero || (v == fn[1] && p.msg.nodes[k].home_k_s == 0.0f);
  }
  EXPECT_TRUE(seen_stiff);
  EXPECT_TRUE(seen_zero);
}

TEST(PatchBuilder, BoundaryFaceAndRepeatedBuildsAreConsistent) {
  const mesh::Mesh& m = disc();
  app::PatchBuilder b;
  const auto last = static_cast<mesh::Index>(m.face_count() - 1);
  const auto a = b.build(m, last, PatchSpec{.patch_id = 1});
  const auto a2 = b.build(m, last, PatchSpec{.patch_id = 1});
  EXPECT_EQ(a.board_nodes, a2.board_nodes);
  EXPECT_EQ(a.ring_nodes, a2.ring_nodes);
  EXPECT_TRUE(a.msg == a2.msg);
}

TEST(PatchBuilder, BadFaceIsAClearErrorAndOverCapacityIsTrimmed) {
  app::PatchBuilder b;
  const mesh::Mesh& m = disc();
  try {
    (void)b.build(m, static_cast<mesh::Index>(m.face_count()), {});
    FAIL();
  } catch (const app::PatchError& e) {
    EXPECT_NE(std::string(e.what()).find("contact face"), std::string::npos);
  }
  // A fan of 40 triangles: the centre's level-one set exceeds the 32 patch nodes the protocol carries; the
  // patch is trimmed to fit (the farthest level-one nodes held), not refused.
  mesh::Mesh fan;
  std::vector<mesh::Vec3d> pts{{0, 0, 0}};
  std::vector<std::array<mesh::Index, 3>> tris;
  const int n = 40;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * i / n;
    pts.push_back({0.01 * std::cos(a), 0.01 * std::sin(a), 0});
  }
  for (int i = 0; i < n; ++i) {
    tris.push_back({0, static_cast<mesh::Index>(1 + i), static_cast<mesh::Index>(1 + (i + 1) % n)});
  }
  fan = mesh::build_mesh(pts, tris, mesh::Material{});
  const auto p = b.build(fan, 0, {});
  EXPECT_EQ(p.msg.node_count, 32);
  EXPECT_EQ(p.held_level_one, 41u - 32u);
}

// ---- Patches that always fit: a trimmed patch against the full region and the whole mesh ----

namespace {

namespace hcn = hapticsim::contact;

// The board's view as a mesh: patch nodes free, ring nodes pinned where the patch puts them, the patch's springs
// and faces (positions back in the mesh's frame).
hcn::SpringMesh board_mesh(const app::BuiltPatch& p) {
  const auto& msg = p.msg;
  const mesh::Vec3d o = p.origin;
  auto abs = [&](const std::array<float, 3>& v) {
    return hcn::Vec3{o.x + static_cast<double>(v[0]), o.y + static_cast<double>(v[1]), o.z + static_cast<double>(v[2])};
  };
  auto d = [](float v) { return static_cast<double>(v); };
  hcn::SpringMesh sm;
  for (std::size_t k = 0; k < msg.node_count; ++k) {
    sm.position.push_back(abs(msg.nodes[k].pos));
    sm.home.push_back(abs(msg.nodes[k].home));
    sm.mass.push_back(d(msg.nodes[k].mass));
    sm.home_spring.push_back({d(msg.nodes[k].home_k_s), d(msg.nodes[k].home_k_d), 0.0});
    sm.pinned.push_back(0);
  }
  for (std::size_t k = 0; k < msg.ring_count; ++k) {
    sm.position.push_back(abs(msg.ring[k].pos));
    sm.home.push_back(sm.position.back());
    sm.mass.push_back(1.0);
    sm.home_spring.push_back({0.0, 0.0, 0.0});
    sm.pinned.push_back(1);
  }
  for (std::size_t s = 0; s < msg.spring_count; ++s) {
    sm.edges.push_back({msg.springs[s].a, msg.springs[s].b});
    sm.edge_params.push_back({d(msg.springs[s].k_s), d(msg.springs[s].k_d), d(msg.springs[s].rest)});
  }
  for (std::size_t f = 0; f < msg.face_count; ++f) sm.triangles.push_back({msg.faces[f].n[0], msg.faces[f].n[1], msg.faces[f].n[2]});
  return sm;
}

// The untrimmed region as a mesh the same way (what the patch would be with unlimited capacities).
hcn::SpringMesh region_mesh(const mesh::Mesh& m, mesh::Index face) {
  std::vector<hcn::Triangle> tris(m.face_count());
  for (std::size_t f = 0; f < m.face_count(); ++f)
    tris[f] = {static_cast<std::int32_t>(m.face_nodes[f][0]), static_cast<std::int32_t>(m.face_nodes[f][1]),
               static_cast<std::int32_t>(m.face_nodes[f][2])};
  hcn::PatchRegionFinder finder;
  finder.build(m);
  hcn::PatchRegion r;
  finder.select(static_cast<std::int32_t>(face), tris, hcn::FaceAdjacency(m), r);
  std::map<std::int32_t, std::int32_t> local;
  hcn::SpringMesh sm;
  for (const auto& list : {r.simulated, r.ring}) {
    for (const std::int32_t v : list) {
      const auto vi = static_cast<std::size_t>(v);
      const bool ring = &list != &r.simulated && std::find(r.simulated.begin(), r.simulated.end(), v) == r.simulated.end();
      local[v] = static_cast<std::int32_t>(sm.position.size());
      sm.position.push_back(m.position[vi]);
      sm.home.push_back(ring ? m.position[vi] : m.home[vi]);
      sm.mass.push_back(m.mass[vi]);
      sm.home_spring.push_back({ring ? 0.0 : m.home_ks[vi], ring ? 0.0 : m.home_kd[vi], 0.0});
      sm.pinned.push_back(ring ? 1 : 0);
    }
  }
  for (const auto& sp : r.springs) {
    const auto e = static_cast<std::size_t>(sp.edge);
    sm.edges.push_back({local[sp.a], local[sp.b]});
    sm.edge_params.push_back({m.ks[e], m.kd[e], m.rest_length[e]});
  }
  for (const std::int32_t f : r.faces) {
    const auto& t = m.face_nodes[static_cast<std::size_t>(f)];
    sm.triangles.push_back({local[static_cast<std::int32_t>(t[0])], local[static_cast<std::int32_t>(t[1])],
                            local[static_cast<std::int32_t>(t[2])]});
  }
  return sm;
}

double press(hcn::SpringMesh sm, const mesh::Mesh* topology, const mesh::Vec3d& point, double depth) {
  std::unique_ptr<hcn::ContactWorld> world = topology != nullptr ? std::make_unique<hcn::ContactWorld>(sm, *topology, "mesh")
                                                                 : std::make_unique<hcn::ContactWorld>(sm, "patch");
  physics::SpringSystem sys = topology != nullptr ? physics::from_mesh(*topology) : hcn::spring_system_from(sm, "patch");
  return app::test::press_force(sm, *world, std::move(sys), point, depth);
}

struct PressErrors {
  double whole = 0, full = 0, trimmed = 0;
};

PressErrors press_all(const mesh::Mesh& m, mesh::Index face, const app::BuiltPatch& p, double depth) {
  const auto& fn = m.face_nodes[face];
  const mesh::Vec3d c = (m.position[fn[0]] + m.position[fn[1]] + m.position[fn[2]]) * (1.0 / 3.0);
  return {press(hcn::spring_mesh_from(m), &m, c, depth), press(region_mesh(m, face), nullptr, c, depth),
          press(board_mesh(p), nullptr, c, depth)};
}

// A disc whose centre has valence 12, in a finely meshed surround: ring 1 has 12 nodes, rings 2.. 48, so the
// contact face at the centre reaches far more level-two nodes than the 32 ring entries the protocol carries.
mesh::Mesh valence_12_disc() {
  std::vector<mesh::Vec3d> pts{{0, 0, 0}};
  std::vector<std::array<mesh::Index, 3>> tris;
  const double r = 0.008, pi = 3.14159265358979;
  const int rings = 4;
  auto id = [&](int ring, int i) {  // ring 1: 12 nodes; ring k >= 2: 48 nodes
    const int n = ring == 1 ? 12 : 48;
    i = ((i % n) + n) % n;
    return static_cast<mesh::Index>(ring == 1 ? 1 + i : 13 + 48 * (ring - 2) + i);
  };
  for (int i = 0; i < 12; ++i) pts.push_back({r * std::cos(2 * pi * i / 12), r * std::sin(2 * pi * i / 12), 0});
  for (int k = 2; k <= rings; ++k)
    for (int i = 0; i < 48; ++i) pts.push_back({k * r * std::cos(2 * pi * i / 48), k * r * std::sin(2 * pi * i / 48), 0});
  for (int i = 0; i < 12; ++i) tris.push_back({0, id(1, i), id(1, i + 1)});
  for (int i = 0; i < 12; ++i) {
    // Ring-1 node i fans out to ring-2 nodes 4i-2 .. 4i+2, then one face to the next ring-1 node.
    for (int j = 4 * i - 2; j < 4 * i + 2; ++j) tris.push_back({id(1, i), id(2, j), id(2, j + 1)});
    tris.push_back({id(1, i), id(2, 4 * i + 2), id(1, i + 1)});
  }
  for (int k = 2; k < rings; ++k)
    for (int i = 0; i < 48; ++i) {
      tris.push_back({id(k, i), id(k + 1, i), id(k + 1, i + 1)});
      tris.push_back({id(k, i), id(k + 1, i + 1), id(k, i + 1)});
    }
  mesh::Material mat;
  mat.ks = 40.0;
  mat.home_ks = 4.0;
  mat.kr = 0.95;
  return mesh::build_mesh(pts, tris, mat);
}

}  // namespace

TEST(PatchBuilder, AValence12NodeGetsATrimmedPatchThatFeelsLikeTheFullOne) {
  const mesh::Mesh m = valence_12_disc();
  std::vector<mesh::Index> around;
  mesh::node_neighbours(m, 0, around);
  ASSERT_EQ(around.size(), 12u);
  app::PatchBuilder b;
  const mesh::Index face = 0;  // (centre, ring-1 node 0, ring-1 node 1)
  const auto p = b.build(m, face, PatchSpec{.patch_id = 1, .features = protocol::feature_bits::kPushFace});
  // Before: "40 ring nodes, the protocol carries at most 32" and no patch.
  EXPECT_GT(p.dropped_ring, 0u);
  EXPECT_LE(p.msg.ring_count, 32);
  EXPECT_EQ(p.homes.size(), p.board_nodes.size());
  std::uint8_t tid = 0;
  EXPECT_EQ(protocol::send(p.msg, protocol::Profile::kFd, tid, [](const protocol::Frame&) {}).error, protocol::Error::kOk);
  const PressErrors f = press_all(m, face, p, 0.003);
  std::printf("valence 12: whole mesh %.5f N, full region %.5f N (%+.2f %%), trimmed patch %.5f N (%+.2f %%; %+.2f %% of the "
              "full region's); %zu ring nodes dropped, %zu level-one held\n",
              f.whole, f.full, 100 * (f.full - f.whole) / f.whole, f.trimmed, 100 * (f.trimmed - f.whole) / f.whole,
              100 * (f.trimmed - f.full) / f.full, p.dropped_ring, p.held_level_one);
  ASSERT_GT(f.whole, 0.01);
  // The dropped ring nodes pulled only on level-one nodes; folded into their home springs, the contact force
  // moves by little against the full region's.
  EXPECT_LE(std::abs(f.trimmed - f.full), 0.05 * f.full);
}

TEST(PatchBuilder, RepeatedCutsMeetingAtOnePointLeaveNoFaceWithoutAPatch) {
  // Sixteen radial strokes ending at the centre of a pre-tensioned disc: the cuts' fans pile up there until the
  // faces around the centre reach more level-two nodes than the protocol carries (before: "patch not sent").
  const mesh::Surface s = mesh::make_disc(0.025, 10);
  mesh::Material mat;
  mat.ks = 40.0;
  mat.home_ks = 4.0;
  mat.kr = 0.95;
  mesh::Mesh m = mesh::build_mesh(s.nodes, s.faces, mat);
  for (int k = 0; k < 16; ++k) {
    const double a = 2 * 3.14159265358979 * (k + 0.3) / 16, c = std::cos(a), sn = std::sin(a);
    cutting::CutSession cut(m);
    const auto [face, start] = app::test::face_below(m, 0.02 * c, 0.02 * sn);
    ASSERT_NE(face, mesh::kNone);
    cut.begin(face, start);
    for (int i = 1; i <= 40; ++i) {
      const double r = 0.02 - 0.000499 * i;
      cut.advance({r * c, r * sn, 0.0});
    }
    cut.end();
  }
  app::PatchBuilder b;
  mesh::Index worst = mesh::kNone;
  std::size_t trimmed = 0, worst_dropped = 0;
  for (mesh::Index f = 0; f < m.face_count(); ++f) {
    app::BuiltPatch p;
    ASSERT_NO_THROW(p = b.build(m, f, PatchSpec{.patch_id = 1, .features = protocol::feature_bits::kPushFace})) << "face " << f;
    ASSERT_LE(p.msg.ring_count, 32);
    ASSERT_LE(p.msg.node_count, 32);
    if (p.dropped_ring + p.held_level_one > 0) ++trimmed;
    if (p.dropped_ring + p.held_level_one > worst_dropped) {
      worst_dropped = p.dropped_ring + p.held_level_one;
      worst = f;
    }
  }
  ASSERT_GT(trimmed, 0u) << "the cuts made no face beyond the capacities (" << s.faces.size() << " -> " << m.face_count() << " faces)";
  const auto p = b.build(m, worst, PatchSpec{.patch_id = 1, .features = protocol::feature_bits::kPushFace});
  const PressErrors f = press_all(m, worst, p, 0.002);
  std::printf("after 16 cuts: %zu of %zu faces trimmed; face %u: whole mesh %.5f N, full region %.5f N (%+.2f %%), trimmed "
              "patch %.5f N (%+.2f %%; %+.2f %% of the full region's); %zu ring nodes dropped, %zu level-one held\n",
              trimmed, m.face_count(), worst, f.whole, f.full, 100 * (f.full - f.whole) / f.whole, f.trimmed,
              100 * (f.trimmed - f.whole) / f.whole, 100 * (f.trimmed - f.full) / f.full, p.dropped_ring, p.held_level_one);
  ASSERT_GT(f.full, 0.001);
  EXPECT_LE(std::abs(f.trimmed - f.full), 0.10 * f.full);
}
