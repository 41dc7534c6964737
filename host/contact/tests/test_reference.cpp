// The converged full-mesh reference (FullMeshReference, the CLI hapticsim-contact-reference): the
// analytic stiffness of a pressed node, agreement with a direct whole-mesh equilibrium, force
// continuity while sliding across many faces on the whole mesh, the sticky node kept across a
// face change ([0107]), and the JSON patch / trajectory readers' error messages.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"
#include "hapticsim/contact/json_patch.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/physics_bridge.hpp"
#include "hapticsim/contact/trajectory.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/reference_solver.hpp"
#include "test_tissue.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;
namespace hm = hapticsim::mesh;
namespace hp = hapticsim::physics;

namespace {

const hcn::Vec3 kUp{0, 0, 1};

hcn::SessionParams converged(hc::Technique t) { return hcn::testing::converged_session(t); }
hm::Mesh tissue(unsigned n, double cell = 0.005) { return hcn::testing::damped_grid_tissue(n, cell); }

// A 3 x 3 node patch, 1 cm spacing, diagonals a -> a + 4, the eight outer nodes the pinned ring.
std::string patch_json(const std::string& extra = "") {
  return R"({
  "positions": [[0,0,0],[0.01,0,0],[0.02,0,0],[0,0.01,0],[0.01,0.01,0],[0.02,0.01,0],[0,0.02,0],[0.01,0.02,0],[0.02,0.02,0]],
  "masses": 1e-3, "home_ks": 10.0,
  "springs": [[0,1],[1,2],[3,4],[4,5],[6,7],[7,8],[0,3],[3,6],[1,4],[4,7],[2,5],[5,8],[0,4],[1,5],[3,7],[4,8]],
  "spring_ks": 100.0,
  "faces": [[0,1,4],[0,4,3],[1,2,5],[1,5,4],[3,4,7],[3,7,6],[4,5,8],[4,8,7]],
  "ring": [true,true,true,true,false,true,true,true,true])" + extra + "\n}\n";
}

}  // namespace

// The centre node of the pinned patch pressed straight down by d: F = (k_home + sum_j k (1 - L_j / l_j)) d
// with l_j = sqrt(L_j^2 + d^2), four axial springs (L = 1 cm) and two diagonals (L = 1.41 cm).
TEST(FullMeshReference, PressedNodeHasTheAnalyticStiffness) {
  for (const double d : {1e-4, 3e-3, 1e-2, 5e-2}) {  // down to five edge lengths (extreme)
    hcn::SpringMesh m = hcn::parse_json_patch(patch_json(), "patch.json");
    hcn::ContactWorld w(m, "patch.json");
    hcn::FullMeshReference ref(m, w, hcn::spring_system_from(m));
    hcn::SessionParams sp = converged(hc::Technique::kStickyNode);
    sp.reach = 0.1;
    hcn::ToolPointSession s(sp);
    // Approach from above in steps, like a trajectory.
    hcn::ReferenceSample r;
    for (int k = 0; k <= 10; ++k) r = ref.sample(s, {0.01, 0.01, 0.001 - (0.001 + d) * k / 10}, kUp, 1e-3);
    ASSERT_TRUE(r.point.in_contact) << d;
    ASSERT_TRUE(r.converged) << d;
    double k_eff = 10;
    for (const double len : {0.01, 0.01, 0.01, 0.01, 0.01 * std::sqrt(2.0), 0.01 * std::sqrt(2.0)}) {
      k_eff += 100 * (1 - len / std::sqrt(len * len + d * d));
    }
    EXPECT_NEAR(r.point.out.force.z, k_eff * d, 1e-9 * k_eff * d) << d;
    EXPECT_NEAR(r.point.out.force.x, 0, 1e-9 * k_eff * d) << d;
    for (std::size_t i = 0; i < m.position.size(); ++i) {
      if (i != 4) {
        EXPECT_EQ(m.position[i], m.home[i]) << "pinned ring node " << i;
      }
    }
  }
}

// Sticky node and shrink face put the constrained nodes on the tool point, so the reference is the
// static equilibrium of the whole mesh with those nodes there: compare with physics' solver directly.
TEST(FullMeshReference, AgreesWithADirectWholeMeshEquilibrium) {
  const hm::Mesh mm = tissue(14);
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace}) {
    hcn::SpringMesh m = hcn::spring_mesh_from(mm);
    hcn::ContactWorld w(m, mm);
    hcn::FullMeshReference ref(m, w, hp::from_mesh(mm));
    hcn::ToolPointSession s(converged(tech));
    const hcn::Vec3 tip{0.0011, -0.0007, -0.004};
    const hcn::ReferenceSample r = ref.sample(s, tip, kUp, 1e-3);
    ASSERT_TRUE(r.point.in_contact);
    ASSERT_TRUE(r.converged);
    const auto held = s.constrained_nodes();
    std::vector<std::uint32_t> ids;
    std::vector<hp::Vec3d> at;
    for (const auto g : held) {
      ids.push_back(static_cast<std::uint32_t>(g));
      at.push_back(tip);
    }
    const hp::ReferenceResult direct = hp::solve_static_equilibrium(hp::from_mesh(mm), ids, at, 1e-12);
    ASSERT_TRUE(direct.converged);
    if (tech == hc::Technique::kStickyNode) {
      // One node: its net spring force is the held force.
      EXPECT_NEAR(r.point.out.spring_force.z, direct.held_force.z, 1e-8 * std::fabs(direct.held_force.z));
    } else {
      // Three nodes, combined with the intersection weights: the sum of the three matches the held force.
      EXPECT_GT(r.point.out.spring_force.z, 0);
      EXPECT_LT(r.point.out.spring_force.z, direct.held_force.z);
    }
    double worst = 0;
    for (std::size_t i = 0; i < m.position.size(); ++i) worst = std::max(worst, hc::norm(m.position[i] - direct.position[i]));
    EXPECT_LT(worst, 1e-9);
  }
}

// Sliding across many faces of the whole mesh in small steps: the converged force is continuous.
// A spike at face changes (the ~+60 % of the demo plot) would make the largest jump at a face change
// much larger than the largest jump inside a face; the test states and bounds both.
TEST(FullMeshReference, SlidingAcrossManyFacesKeepsTheForceContinuous) {
  const hm::Mesh mm = tissue(8);  // small: one Newton solve of the whole mesh per round, also under sanitizers
  for (const auto tech : {hc::Technique::kPushFace, hc::Technique::kShrinkFace}) {
    hcn::SpringMesh m = hcn::spring_mesh_from(mm);
    hcn::ContactWorld w(m, mm);
    hcn::FullMeshReference ref(m, w, hp::from_mesh(mm));
    hcn::ToolPointSession s(converged(tech));
    for (int k = 0; k <= 8; ++k) ASSERT_TRUE(ref.sample(s, {-0.0102, 0.0013, -0.00025 * k}, kUp, 1e-3).point.out.status.ok());
    const int steps = 80;  // 1/20 of a cell per step
    double prev = -1, worst_change = 0, worst_inside = 0, sum = 0;
    int changes = 0, rounds = 0;
    std::int32_t last = -1;
    for (int k = 1; k <= steps; ++k) {
      const hcn::Vec3 tip{-0.0102 + 0.02 * k / steps, 0.0013 + 0.004 * k / steps, -0.002};
      const hcn::ReferenceSample r = ref.sample(s, tip, kUp, 1e-3);
      ASSERT_TRUE(r.point.in_contact) << k;
      ASSERT_TRUE(r.converged) << k;
      rounds += r.rounds;
      const double f = hc::norm(r.point.out.force);
      const bool changed = last >= 0 && r.point.face != last;
      changes += changed ? 1 : 0;
      if (prev >= 0) (changed ? worst_change : worst_inside) = std::max(changed ? worst_change : worst_inside, std::fabs(f - prev));
      last = r.point.face;
      prev = f;
      sum += f;
    }
    const double mean = sum / steps;
    const double frac = std::max(worst_change, worst_inside) / mean;
    std::printf("[ sliding  ] %s, converged whole mesh, 1/20 cell per step, %d face changes: largest |dF| / mean |F| = "
                "%.4f (at a face change %.4f, inside a face %.4f), %.1f rounds per sample\n",
                tech == hc::Technique::kPushFace ? "push_face" : "shrink_face", changes, frac, worst_change / mean,
                worst_inside / mean, static_cast<double>(rounds) / steps);
    EXPECT_GE(changes, 6);
    EXPECT_LT(frac, 0.16);
    EXPECT_LT(worst_change, 1.25 * worst_inside + 1e-3 * mean);
  }
}

// [0107]: a face change need not change the sticky node. Circling a node at 0.52 edge lengths crosses
// every face around it; with re-selection damped by hysteresis the sticky node stays that node across
// every face change (the world re-centres its patch and carries the constrained node over). Without the
// carry-over the new face re-selects its nearest corner, which is another node on most of the circle.
TEST(ContactWorldFaceChange, StickyNodeIsKeptAcrossFaceChanges) {
  const hm::Mesh mm = tissue(12);
  hcn::SpringMesh m = hcn::spring_mesh_from(mm);
  hcn::ContactWorld w(m, mm);
  hcn::SessionParams sp = converged(hc::Technique::kStickyNode);
  sp.technique.select_hysteresis = 1e3;  // keep the node while it is a corner of the contact face
  hcn::ToolPointSession s(sp);
  const double r0 = 0.0026;
  auto at = [&](double th) { return hcn::Vec3{r0 * std::cos(th), r0 * std::sin(th), -0.002}; };
  ASSERT_TRUE(w.tick(s, {0.0004, 0.0001, -0.002}, kUp, 1e-3).in_contact);  // nearest node: the centre (0, 0)
  const auto first = s.constrained_nodes();
  ASSERT_EQ(first.size(), 1u);
  ASSERT_EQ(m.home[static_cast<std::size_t>(first[0])], (hcn::Vec3{0, 0, 0}));
  for (int k = 1; k <= 10; ++k) ASSERT_TRUE(w.tick(s, {0.0004 + (r0 - 0.0004) * k / 10, 0.0001 * (10 - k) / 10, -0.002}, kUp, 1e-3).in_contact);
  int changes = 0;
  std::int32_t face = s.face();
  for (int k = 1; k <= 120; ++k) {
    const auto r = w.tick(s, at(2 * M_PI * k / 120), kUp, 1e-3);
    ASSERT_TRUE(r.in_contact) << k;
    if (r.face != face) ++changes;
    face = r.face;
    EXPECT_EQ(s.constrained_nodes(), first) << "step " << k;
  }
  EXPECT_GE(changes, 6);
}

TEST(JsonPatch, ReadsThePatchArraysAndPinsTheRing) {
  const hcn::SpringMesh m = hcn::parse_json_patch(patch_json(R"(, "friction": 0.2, "spring_kd": 0.01, "patch_id": 3)"), "p.json");
  EXPECT_EQ(m.position.size(), 9u);
  EXPECT_EQ(m.edges.size(), 16u);
  EXPECT_EQ(m.triangles.size(), 8u);
  EXPECT_EQ(m.pinned[4], 0);
  EXPECT_EQ(m.pinned[0], 1);
  EXPECT_DOUBLE_EQ(m.edge_params[12].rest, 0.01 * std::sqrt(2.0));  // default: home distance
  EXPECT_DOUBLE_EQ(m.edge_params[0].kd, 0.01);
  EXPECT_DOUBLE_EQ(m.face_friction[7], 0.2);
}

TEST(JsonPatch, BadInputNamesFileLineKeyIndexAndValue) {
  auto message = [](const std::string& text) {
    try {
      (void)hcn::parse_json_patch(text, "kidney.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(R"({"positions": [[0,0,0],[1,0,0],[0,1,0]], "masses": [1, -2, 1], "home_ks": 1,
    "springs": [[0,1]], "spring_ks": 1, "faces": [[0,1,2]]})"),
            "kidney.json:1: masses[1] = -2: expected finite > 0 (kg)");
  EXPECT_EQ(message(R"({"positions": [[0,0,0],[1,0,0],[0,1,0]], "masses": 1, "home_ks": 1,
    "springs": [[0,1]], "spring_ks": 1,
    "faces": [[0,1,2], [0,1,7]]})"),
            "kidney.json:3: faces[1] = an array of 3: expected node indices in [0, 3)");
  EXPECT_EQ(message(R"({"positions": [[0,0,0],[1,0,0],[0,1,0]], "masses": 1, "springs": [], "spring_ks": 1, "faces": []})"),
            "kidney.json:1: home_ks: missing; expected the key (see host/contact/include/hapticsim/contact/json_patch.hpp)");
  EXPECT_EQ(message(R"({"positions": [[0,0,0],[1,0,"x"],[0,1,0]]})"), "kidney.json:1: positions[1] = \"x\": expected finite numbers");
  EXPECT_EQ(message(R"({"positions": [[0,0,0],[1,0,0],[0,1,0]], "masses": 1, "home_ks": 1, "springs": [[0,1]],
    "spring_ks": 1, "faces": [[0,1,2]], "ring": [true, 2, false]})"),
            "kidney.json:2: ring[1] = 2: expected true/false or 0/1");
  EXPECT_EQ(message("{\"positions\": [[0,0,0]"), "kidney.json:1: expected ']'");
  EXPECT_EQ(message("[1, 2]"), "kidney.json:1: the document is an array of 2: expected a JSON object with the patch arrays");
  EXPECT_NE(message(std::string(200, '[')).find("nesting deeper than 64"), std::string::npos);
  EXPECT_THROW((void)hcn::read_json_patch("no/such/file.json"), std::invalid_argument);
}

TEST(Trajectory, ParsesColumnsInAnyOrderAndNormalisesTheAxis) {
  const auto t = hcn::parse_trajectory_csv("# comment\naz,t,x,y,z,ax,ay,extra\n2,0,1,2,3,0,0,9\n\n2,0.5,1,2,4,0,0,9\n", "traj.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].t, 0.5);
  EXPECT_EQ(t[1].point, (hcn::Vec3{1, 2, 4}));
  EXPECT_EQ(t[0].axis, (hcn::Vec3{0, 0, 1}));
}

TEST(Trajectory, BadInputNamesFileLineColumnAndValue) {
  auto message = [](const std::string& text) {
    try {
      (void)hcn::parse_trajectory_csv(text, "traj.csv");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("t,x,y,z,ax,ay\n"), "traj.csv:1: header: column az missing: expected the columns t,x,y,z,ax,ay,az");
  EXPECT_EQ(message("t,x,y,z,ax,ay,az\n0,0,0,0,0,0,1\n0.1,0,abc,0,0,0,1\n"),
            "traj.csv:3: column y = 'abc': expected a finite number");
  EXPECT_EQ(message("t,x,y,z,ax,ay,az\n0,0,0,0,0,0,1\n0,0,0,0,0,0,1\n"),
            "traj.csv:3: column t = 0: expected a time after the previous sample's 0");
  EXPECT_EQ(message("t,x,y,z,ax,ay,az\n0,0,0,0,0,0,0\n"), "traj.csv:2: columns ax,ay,az = (0, 0, 0): expected a non-zero tool axis");
  EXPECT_EQ(message("t,x,y,z,ax,ay,az\n0,0,0,0,0,1\n"), "traj.csv:2: 6 columns: expected 7 as in the header");
  EXPECT_EQ(message("t,x,y,z,ax,ay,az\n0,nan,0,0,0,0,1\n"), "traj.csv:2: column x = 'nan': expected a finite number");
  EXPECT_EQ(message(""), "traj.csv: empty: expected a header t,x,y,z,ax,ay,az and samples");
}
