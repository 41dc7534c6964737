// A cut's local update against the full rebuild: after random cut strokes (the cutting stress generator's) on a
// disc and a grid, driven as the host's cut driver drives them (the mesh synced from the physics before each
// call, an update only after a call that changed the topology, so tip moves without a transition reach the
// physics at the next one), MeshPhysics::rebuild and SceneContact::update give what a new MeshPhysics and a new
// SceneContact on the same mesh give: the same springs (end nodes, k_s, k_d, rest lengths), node data, moving
// nodes, contact answers and patch regions, and the same propagation over the following steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "../../cutting/stress/random_strokes.hpp"
#include "core/line_triangle.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/scene_contact.hpp"

using namespace hapticsim;
namespace stress = hapticsim::cutting::stress;

namespace {

using SpringKey = std::tuple<std::uint32_t, std::uint32_t, double, double, double>;

std::vector<SpringKey> live_springs(const physics::SpringSystem& s) {
  std::vector<SpringKey> out;
  for (std::uint32_t k = 0; k < s.spring_count(); ++k) {
    if (s.is_retired(k)) continue;
    out.emplace_back(std::min(s.spring_i[k], s.spring_j[k]), std::max(s.spring_i[k], s.spring_j[k]), s.ks[k], s.kd[k], s.rest[k]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Every node's list holds exactly its live springs, each with its far end.
void expect_adjacency_consistent(const physics::SpringSystem& s, const std::string& where) {
  std::vector<std::uint32_t> seen(s.spring_count(), 0);
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
      const std::uint32_t sp = s.adj_spring[k];
      ASSERT_FALSE(s.is_retired(sp)) << where << ": node " << n << " lists retired spring " << sp;
      const bool ends = (s.spring_i[sp] == n && s.spring_j[sp] == s.adj_node[k]) || (s.spring_j[sp] == n && s.spring_i[sp] == s.adj_node[k]);
      ASSERT_TRUE(ends) << where << ": node " << n << " spring " << sp;
      ++seen[sp];
    }
  }
  for (std::uint32_t sp = 0; sp < s.spring_count(); ++sp) ASSERT_EQ(seen[sp], s.is_retired(sp) ? 0u : 2u) << where << ": spring " << sp;
}

std::set<std::uint32_t> active_set(const physics::Propagator& p) {
  return {p.active_nodes().begin(), p.active_nodes().end()};
}

mesh::Scene scene_of(mesh::Mesh m) {
  mesh::Scene scene;
  scene.file = "incremental-cut-test";
  mesh::SceneObject ob;
  ob.name = "tissue";
  ob.mesh = std::move(m);
  scene.objects.push_back(std::move(ob));
  return scene;
}

physics::PropagationConfig config() {
  physics::PropagationConfig pc;
  pc.groups[0].min_displacement = 1e-9;
  pc.bound_omega = 1e4;  // fixed: a new propagator and a restarted one check against the same bound
  pc.bound_damping_rate = 10;
  return pc;
}

// The incremental state against everything built again from the mesh as it is now.
void expect_equal_to_rebuild(mesh::Scene& scene, app::MeshPhysics& inc, app::SceneContact& search,
                             std::span<const std::uint32_t> displaced, const std::set<std::uint32_t>& moving_before,
                             const std::string& where, std::mt19937& rng) {
  const mesh::Mesh& m = scene.objects[0].mesh;
  app::MeshPhysics full(scene, inc.config());  // what rebuild_full makes: the system from the mesh ...
  std::vector<std::uint32_t> act(displaced.begin(), displaced.end());
  act.insert(act.end(), moving_before.begin(), moving_before.end());
  if (!act.empty()) full.body(0).prop->activate(act);  // ... with the cut's nodes and the moving ones active
  const auto& a = inc.body(0).sys;
  const auto& b = full.body(0).sys;
  ASSERT_EQ(a.node_count(), b.node_count()) << where;
  expect_adjacency_consistent(a, where);
  ASSERT_EQ(live_springs(a), live_springs(b)) << where;
  for (std::uint32_t n = 0; n < a.node_count(); ++n) {
    ASSERT_EQ(a.position[n], b.position[n]) << where << " node " << n;
    ASSERT_EQ(a.home[n], b.home[n]) << where << " node " << n;
    ASSERT_EQ(a.velocity[n], b.velocity[n]) << where << " node " << n;
    ASSERT_EQ(a.mass[n], b.mass[n]) << where << " node " << n;
    ASSERT_EQ(a.home_ks[n], b.home_ks[n]) << where << " node " << n;
  }
  ASSERT_EQ(active_set(*inc.body(0).prop), active_set(*full.body(0).prop)) << where;
  // Contact: the same face and crossing for tool lines through random faces, the same patch regions.
  app::SceneContact fresh;
  std::vector<std::span<const mesh::Vec3d>> views{full.positions(0)};
  fresh.build(scene, views);
  ASSERT_EQ(search.face_count(0), fresh.face_count(0)) << where;
  std::uniform_int_distribution<mesh::Index> face(0, static_cast<mesh::Index>(m.face_count() - 1));
  std::uniform_real_distribution<double> w(0.05, 0.9);
  contact::PatchRegion ra, rb;
  for (int q = 0; q < 40; ++q) {
    const auto f = face(rng);
    const auto& c = m.face_nodes[f];
    const double u = w(rng), v = (1 - u) * w(rng);
    const mesh::Vec3d p = m.position[c[0]] * u + m.position[c[1]] * v + m.position[c[2]] * (1 - u - v);
    const mesh::Vec3d nrm = core::unit_face_normal(m.position[c[0]], m.position[c[1]], m.position[c[2]]);
    const mesh::Vec3d tool = p - nrm * 0.001;  // pressed 1 mm in, the axis out through the face
    const app::SceneHit ha = search.find(tool, nrm, 0.01, 0.005), hb = fresh.find(tool, nrm, 0.01, 0.005);
    ASSERT_EQ(ha.hit, hb.hit) << where << " query " << q;
    ASSERT_EQ(ha.face, hb.face) << where << " query " << q;
    ASSERT_EQ(ha.t, hb.t) << where << " query " << q;
    search.region(0, f, ra);
    fresh.region(0, f, rb);
    ASSERT_EQ(ra.simulated, rb.simulated) << where << " region of face " << f;
    ASSERT_EQ(ra.ring, rb.ring) << where << " region of face " << f;
    ASSERT_EQ(ra.faces, rb.faces) << where << " region of face " << f;
    ASSERT_EQ(ra.springs.size(), rb.springs.size()) << where << " region of face " << f;
    for (std::size_t k = 0; k < ra.springs.size(); ++k) {
      ASSERT_EQ(ra.springs[k].edge, rb.springs[k].edge) << where << " region of face " << f;
      ASSERT_EQ(ra.springs[k].b, rb.springs[k].b) << where << " region of face " << f;
    }
  }
}

// The same propagation over some steps: a press on a face's corners, held, then released.
void expect_same_propagation(mesh::Scene& scene, app::MeshPhysics& inc, const std::string& where) {
  app::MeshPhysics full(scene, inc.config());
  const auto act = std::vector<std::uint32_t>(inc.body(0).prop->active_nodes().begin(), inc.body(0).prop->active_nodes().end());
  if (!act.empty()) full.body(0).prop->activate(act);
  const mesh::Mesh& m = scene.objects[0].mesh;
  const auto c = m.face_nodes[m.face_count() / 2];
  const std::vector<std::uint32_t> held{c[0], c[1], c[2]};
  std::vector<mesh::Vec3d> at;
  for (const auto n : held) at.push_back(m.position[n] + mesh::Vec3d{0, 0, -0.002});
  for (int k = 0; k < 30; ++k) {
    inc.propagate(0, held, at);
    full.propagate(0, held, at);
  }
  inc.release(0);
  full.release(0);
  for (int k = 0; k < 10; ++k) {
    (void)inc.body(0).prop->step();
    (void)full.body(0).prop->step();
  }
  const auto pa = inc.positions(0), pb = full.positions(0);
  ASSERT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, core::norm(pa[i] - pb[i]));
  EXPECT_LT(worst, 1e-12) << where << ": the propagations differ by " << worst << " m";
}

void run(stress::Shape shape, std::uint32_t seed, int strokes) {
  mesh::Scene scene = scene_of(stress::make_shape(shape));
  mesh::Mesh& m = scene.objects[0].mesh;
  app::MeshPhysics inc(scene, config());
  app::SceneContact search;
  {
    std::vector<std::span<const mesh::Vec3d>> views{inc.positions(0)};
    search.build(scene, views);
  }
  stress::Walker w(shape, seed);
  std::mt19937 rng(seed);
  int checks = 0;
  for (int p = 0; p < strokes; ++p) {
    cutting::CutSession s(m);
    const mesh::Index f = w.pick(m.face_count());
    mesh::Vec3d tool = w.start(m, f), before = tool;
    const std::string stroke = std::string(stress::to_string(shape)) + " seed " + std::to_string(seed) + " stroke " + std::to_string(p);
    // One call as the cut driver makes it: sync, the call, and the update when the topology changed.
    auto call = [&](auto&& fn, bool always, const std::string& where) {
      inc.sync_mesh(0);
      const std::size_t nodes = m.node_count(), faces = m.face_count();
      const std::size_t n = fn();
      if (!always && n == 0 && nodes == m.node_count() && faces == m.face_count()) return;
      const std::set<std::uint32_t> moving = active_set(*inc.body(0).prop);
      const std::vector<std::uint32_t> displaced(s.displaced_nodes().begin(), s.displaced_nodes().end());
      inc.rebuild(0, displaced);
      ASSERT_FALSE(inc.last_change(0).everything);
      search.update(0, m, inc.positions(0), inc.last_change(0));
      expect_equal_to_rebuild(scene, inc, search, displaced, moving, where, rng);
      ++checks;
    };
    call([&] { s.begin(f, tool); return std::size_t{0}; }, false, stroke + " begin");
    if (::testing::Test::HasFatalFailure()) return;
    const int steps = w.steps();
    for (int k = 0; k < steps; ++k) {
      const mesh::Vec3d to = w.next(m, tool, before);
      before = tool;
      tool = to;
      call([&] { return s.advance(tool); }, false, stroke + " step " + std::to_string(k));
      if (::testing::Test::HasFatalFailure()) return;
    }
    call([&] { s.end(); return std::size_t{0}; }, true, stroke + " end");
    if (::testing::Test::HasFatalFailure()) return;
    expect_same_propagation(scene, inc, stroke);
  }
  EXPECT_GT(checks, strokes) << "the strokes made too few transitions to test";
}

}  // namespace

// sync_mesh before a cut step copies the nodes the propagation moved, not the mesh: a node it never reached
// keeps what the mesh holds (here a value no physics state has), every moved node gets the physics state;
// sync_mesh_all copies every node.
TEST(IncrementalCut, SyncMeshCopiesOnlyTheNodesPropagationMoved) {
  mesh::Scene scene = scene_of(stress::make_shape(stress::Shape::kGrid));
  mesh::Mesh& m = scene.objects[0].mesh;
  app::MeshPhysics phys(scene, config());
  const std::uint32_t pressed = 0;
  const mesh::Vec3d at = m.home[pressed] + mesh::Vec3d{0, 0, -1e-3};
  for (int k = 0; k < 3; ++k) phys.propagate(0, std::span(&pressed, 1), std::span(&at, 1));
  const auto pos = phys.positions(0);
  std::uint32_t far = 0;
  for (std::uint32_t v = 0; v < m.node_count(); ++v)
    if (core::norm(m.home[v] - m.home[pressed]) > core::norm(m.home[far] - m.home[pressed])) far = v;
  ASSERT_EQ(pos[far], m.position[far]) << "the propagation reached the far node";
  const mesh::Vec3d mark{1.5, 2.5, 3.5};
  m.position[far] = mark;
  phys.sync_mesh(0);
  std::size_t moved = 0;
  for (std::uint32_t v = 0; v < m.node_count(); ++v) {
    if (v == far) continue;
    EXPECT_EQ(m.position[v], pos[v]) << "node " << v;
    moved += pos[v] == m.home[v] ? 0 : 1;
  }
  EXPECT_GT(moved, 3u);
  EXPECT_EQ(m.position[far], mark);
  phys.sync_mesh_all(0);
  EXPECT_EQ(m.position[far], pos[far]);
}

// A rebuild compares with the mesh only the cut's nodes and their neighbours, however many nodes still move: the
// nodes the previous rebuild restarted moving are not walked again.
TEST(IncrementalCut, ARebuildWalksTheCutNotTheMovingNodes) {
  const auto grid = mesh::make_grid(30, 30, 0.09, 0.09);
  mesh::Material mat;
  mat.kr = 0.9;
  mesh::Scene scene = scene_of(mesh::build_mesh(grid.nodes, grid.faces, mat));
  mesh::Mesh& m = scene.objects[0].mesh;
  app::MeshPhysics phys(scene, config());
  const std::uint32_t pressed = 0;
  const mesh::Vec3d at = m.home[pressed] + mesh::Vec3d{0, 0, -1e-3};
  for (int k = 0; k < 60; ++k) phys.propagate(0, std::span(&pressed, 1), std::span(&at, 1));
  const std::size_t moving = phys.body(0).prop->active_nodes().size();
  ASSERT_GT(moving, m.node_count() / 2) << "the press should leave most of the grid moving";
  cutting::CutSession s(m);
  const auto f = static_cast<mesh::Index>(m.face_count() / 2);
  const auto& c = m.face_nodes[f];
  const mesh::Vec3d from = (m.home[c[0]] + m.home[c[1]] + m.home[c[2]]) * (1.0 / 3);
  phys.sync_mesh(0);
  s.begin(f, from);
  std::size_t rebuilds = 0;
  for (int k = 1; k <= 40; ++k) {
    phys.sync_mesh(0);
    if (s.advance(from + mesh::Vec3d{0.0021 * k, 0.0007 * k, 0}) == 0) continue;
    const std::vector<std::uint32_t> displaced(s.displaced_nodes().begin(), s.displaced_nodes().end());
    phys.rebuild(0, displaced);
    ++rebuilds;
    EXPECT_LT(phys.last_change(0).visited, 80u) << "transition " << rebuilds << " walked " << phys.last_change(0).visited
                                                << " nodes with " << moving << " moving";
  }
  EXPECT_GE(rebuilds, 3u);
}

TEST(IncrementalCut, DiscAfterRandomStrokesEqualsAFullRebuild) { run(stress::Shape::kDisc, 7, 24); }

TEST(IncrementalCut, GridAfterRandomStrokesEqualsAFullRebuild) { run(stress::Shape::kGrid, 11, 24); }

TEST(IncrementalCut, SphereAfterRandomStrokesEqualsAFullRebuild) { run(stress::Shape::kSphere, 3, 16); }
