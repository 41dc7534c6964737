// Patch building: capacities, bad input reported with field and index, incidence lists, forces.
#include "core/patch.hpp"

#include <gtest/gtest.h>

#include "patch_fixtures.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class PatchTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PatchTest, Scalars);

TYPED_TEST(PatchTest, BadInputIsReportedWithFieldAndIndex) {
  using T = TypeParam;
  hc::Patch<T, 4, 4, 2> p;
  hc::NodeInit<T> n;
  n.mass = T(0);
  auto s = p.add_node(n);
  EXPECT_EQ(s.code, hc::StatusCode::kBadValue);
  EXPECT_EQ(s.field, hc::Field::kNodeMass);
  EXPECT_EQ(s.index, 0);
  n.mass = T(1);
  n.position.x = std::numeric_limits<T>::quiet_NaN();
  EXPECT_EQ(p.add_node(n).field, hc::Field::kNodePosition);
  n.position = {};
  n.home_spring.ks = T(-1);
  EXPECT_EQ(p.add_node(n).field, hc::Field::kHomeSpring);
  n.home_spring.ks = T(1);
  for (int i = 0; i < 4; ++i) {
    n.position = {static_cast<T>(i), 0, 0};
    ASSERT_TRUE(p.add_node(n).ok());
  }
  s = p.add_node(n);
  EXPECT_EQ(s.code, hc::StatusCode::kCapacity);
  EXPECT_EQ(s.index, 4);
  EXPECT_EQ(p.add_spring(0, 0, {T(1), 0, 0}).code, hc::StatusCode::kBadIndex);
  EXPECT_EQ(p.add_spring(0, 9, {T(1), 0, 0}).field, hc::Field::kSpringNodes);
  EXPECT_EQ(p.add_spring(0, 1, {T(1), T(-2), 0}).field, hc::Field::kSpringParams);
  EXPECT_EQ(p.add_spring(0, 1, {T(1), 0, 0}, {std::numeric_limits<T>::infinity(), 0, 0}).field,
            hc::Field::kReturnSpringParams);
  EXPECT_EQ(p.add_face(0, 1, 1).code, hc::StatusCode::kBadIndex);
  EXPECT_EQ(p.add_face(0, 1, 2, T(-0.1)).field, hc::Field::kFaceFriction);
  ASSERT_TRUE(p.add_face(0, 1, 2).ok());
  ASSERT_TRUE(p.add_face(1, 2, 3).ok());
  EXPECT_EQ(p.add_face(0, 2, 3).code, hc::StatusCode::kCapacity);
  EXPECT_STREQ(hc::to_string(hc::StatusCode::kCapacity), "capacity exceeded");
  EXPECT_NE(std::string(hc::to_string(hc::Field::kNodeMass)).find("node.mass"), std::string::npos);
}

TYPED_TEST(PatchTest, IncidenceListsAndNetForce) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  g.n = 5;
  ht::add_grid(p, g);
  p.finalize();
  // Interior node (2, 2) of this grid has 6 springs, a corner (0, 0) has 3.
  const int c = 2 * 5 + 2;
  EXPECT_EQ(p.inc_begin[c + 1] - p.inc_begin[c], 6);
  EXPECT_EQ(p.inc_begin[1] - p.inc_begin[0], 3);
  // At rest no force; pressed down by d with neighbours in place the force points up (restoring).
  EXPECT_LT(hc::norm(hc::static_net_force(p, c, p.pos[c])), T(1e-6));
  const T d = T(0.002);
  p.pos[c].z -= d;
  const auto f = hc::node_force(p, c, T(0));
  EXPECT_GT(f.z, g.home_ks * d * T(0.999));
  EXPECT_NEAR(f.x, T(0), T(1e-5));
  int out[8];
  EXPECT_EQ(hc::displaced_nodes(p, T(1e-6), out, 8), 1);
  EXPECT_EQ(out[0], c);
}

TYPED_TEST(PatchTest, DampingOfEquationOneOpposesTheTickMotion) {
  using T = TypeParam;
  ht::TestPatch<T> p;
  ht::GridSpec<T> g;
  g.n = 3;
  g.kd = T(0.5);
  ht::add_grid(p, g);
  p.finalize();
  p.commit_lengths();
  const int c = 4;
  p.pos[c].x += T(0.001);  // moved this tick: springs to the +x side shorten, to -x lengthen
  const auto damped = hc::node_force(p, c, T(1e-3));
  const auto elastic = hc::node_force(p, c, T(0));
  EXPECT_LT(damped.x, elastic.x);  // the dampers resist the motion along +x
}
