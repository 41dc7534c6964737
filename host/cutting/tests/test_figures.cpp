// Figs. 18A-18D and 19A-19H ([0114]-[0127]): each case is driven through CutSession on the face ABC
// of a small mesh (neighbours BAX, CBY, ACZ) and the resulting faces and springs of ABC are compared
// with the figure, node names given by position: A, B, C corners, P the first edge crossing (E/F of
// the figures), Q the second (D/D' when the tip became the exit point), D a node inside the face.
#include <gtest/gtest.h>

#include "cut_test_util.hpp"

namespace hapticsim::cutting::test {
namespace {

constexpr Index kABC = 0, kBAX = 1, kACZ = 3;

struct Case {
  Star star = make_star();
  CutSession session{star.m};
  PathRun run;
  Labelled abc;
  void go(Index face, const std::vector<Vec3d>& path, bool finish = true) {
    run = run_path(star.m, session, face, path, finish);
    abc = labelled(star.m, faces_inside(star.m, star.at['A'], star.at['B'], star.at['C']), star.at, run.points);
  }
  [[nodiscard]] std::size_t copies(char c) const { return abc.ids.count(c) ? abc.ids.at(c).size() : 0; }
};

// 18A: start-cut face left through edge BC. New faces BED, DAB, CAD, FCD; springs BE, BD, DE, DF, CD, CF
// (plus DA, which faces DAB and CAD share).
TEST(Figures, Fig18A_StartFaceEdgeExit) {
  Case c;
  c.go(kABC, {v2(0.5, 0.3), v2(1.0, 0.6)});
  ASSERT_GE(c.run.left.size(), 1u);
  EXPECT_EQ(c.run.left[0], Figure::k18A);
  EXPECT_EQ(c.abc.faces, canon_all({"BPD", "DAB", "CAD", "PCD"}));
  EXPECT_EQ(c.abc.edges, sorted({"BP", "BD", "DP", "DP", "CD", "CP", "AD", "AB", "CA"}));
  EXPECT_EQ(c.copies('P'), 2u);  // E and F
  EXPECT_EQ(c.copies('D'), 1u);
  // New nodes have home springs at their creation positions ([0114]).
  for (Index e : c.abc.ids['P']) {
    EXPECT_GT(c.star.m.home_ks[e], 0.0);
    EXPECT_TRUE(near(c.star.m.home[e], c.run.points[0].second));
  }
}

// 18B: start-cut face left through node C: C divides into E and F; faces BED, BDA, ADF.
TEST(Figures, Fig18B_StartFaceNodeExit) {
  Case c;
  c.go(kABC, {v2(0.5, 0.3), v2(0.5, 0.9), v2(0.5, 1.2)});  // through C and off the mesh
  ASSERT_GE(c.run.left.size(), 1u);
  EXPECT_EQ(c.run.left[0], Figure::k18B);
  EXPECT_EQ(c.session.phase(), Phase::kIdle);
  EXPECT_EQ(c.abc.faces, canon_all({"BCD", "DAB", "ADC"}));
  EXPECT_EQ(c.abc.edges, sorted({"BD", "BC", "CD", "CD", "DA", "CA", "AB"}));
  EXPECT_EQ(c.copies('C'), 2u);
}

// 18C: end-cut face entered through edge AB: E, F on AB, D at the tool; faces BDE, BCD, CAD, FDA;
// springs BE, ED, BD, FD, DA, AF (and CD). D and D' are bound into one node.
TEST(Figures, Fig18C_EndFaceEdgeEntry) {
  Case c;
  c.go(kBAX, {v2(0.5, -0.3), v2(0.5, 0.3)});
  EXPECT_EQ(c.run.entered[0], Figure::k18C);
  EXPECT_EQ(c.run.left.back(), Figure::k18C);
  EXPECT_EQ(c.abc.faces, canon_all({"BDP", "BCD", "CAD", "PDA"}));
  EXPECT_EQ(c.abc.edges, sorted({"BP", "PD", "BD", "PD", "DA", "AP", "CD", "BC", "CA"}));
  EXPECT_EQ(c.copies('P'), 2u);
  EXPECT_EQ(c.copies('D'), 1u);
}

// 18D: end-cut face entered through node A: A and A'; faces BDA, CDB, DCA'; springs AD, BD, CD, A'D, CA', BA.
TEST(Figures, Fig18D_EndFaceNodeEntry) {
  Case c;
  c.go(kACZ, {v2(0.0, 0.5), v2(0.0, 0.0), v2(0.5, 0.3)});
  EXPECT_EQ(c.run.left[0], Figure::k18B);  // ACZ was left through its node A
  EXPECT_EQ(c.run.entered[0], Figure::k18D);
  EXPECT_EQ(c.abc.faces, canon_all({"BDA", "CDB", "DCA"}));
  EXPECT_EQ(c.abc.edges, sorted({"AD", "BD", "CD", "AD", "CA", "BA", "BC"}));
  EXPECT_EQ(c.copies('A'), 2u);
  EXPECT_EQ(c.copies('D'), 1u);
}

// 19A: in through edge AB, out through edge BC: faces BDE, D'AF, D'CA.
TEST(Figures, Fig19A_EdgeInEdgeOut) {
  Case c;
  c.go(kBAX, {v2(0.5, -0.3), v2(1.0, 0.6)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19A);
  EXPECT_EQ(c.abc.faces, canon_all({"BQP", "QAP", "QCA"}));
  EXPECT_EQ(c.abc.edges, sorted({"BQ", "QP", "PB", "QA", "AP", "PQ", "QC", "CA"}));
  EXPECT_EQ(c.copies('P'), 2u);
  EXPECT_EQ(c.copies('Q'), 2u);  // D and D' uncoupled
}

// 19B: in through edge AB, out through node C: faces DEB, D'AF (D, D' the two sides of C).
TEST(Figures, Fig19B_EdgeInOtherNodeOut) {
  Case c;
  c.go(kBAX, {v2(0.5, -0.3), v2(0.5, 0.9), v2(0.8, 0.8)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19B);
  EXPECT_EQ(c.abc.faces, canon_all({"CPB", "CAP"}));
  EXPECT_EQ(c.abc.edges, sorted({"CP", "PB", "BC", "CA", "AP", "PC"}));
  EXPECT_EQ(c.copies('C'), 2u);
  EXPECT_EQ(c.copies('P'), 2u);
}

// 19C: in through edge AB, out through its node B: DEB is deleted (edge DE is BE of the neighbour) and
// the rest C, A, F, D' is the face. The figure splits it into CAD' and AFD'; with D' exactly on B
// (the tool left through B) AFD' would have zero area, so the same quadrilateral is split from C
// instead: CAF and CFD' (same nodes, same outline).
TEST(Figures, Fig19C_EdgeInSameEdgeNodeOut) {
  Case c;
  c.go(kBAX, {v2(0.5, -0.3), v2(0.5, 0.3), v2(1.0, 0.0), v2(1.0, 0.4)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19C);
  EXPECT_EQ(c.abc.faces, canon_all({"CAP", "CPB"}));
  EXPECT_EQ(c.abc.edges, sorted({"CA", "AP", "PC", "PB", "BC"}));
  EXPECT_EQ(c.copies('P'), 1u);  // only F is in this face; E stays with the neighbour
  EXPECT_EQ(c.copies('B'), 1u);
}

// 19D: in and out through the same edge AB: D and D' collapse into one node D inside the face, which
// is then cut like the start face of 18A (D joined to A, B, C and to the entry and exit points); the
// wedge between the entry, D and the exit hangs on the neighbour across AB.
TEST(Figures, Fig19D_EdgeInSameEdgeOut) {
  Case c;
  c.go(kBAX, {v2(0.5, -0.3), v2(0.5, 0.3), v2(0.9, -0.3)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19D);
  EXPECT_EQ(c.abc.faces, canon_all({"DPQ", "DQB", "DBC", "DCA", "DAP"}));
  EXPECT_EQ(c.abc.edges, sorted({"DP", "PQ", "QD", "DQ", "QB", "BD", "BC", "CD", "CA", "AD", "AP", "PD"}));
  EXPECT_EQ(c.copies('D'), 2u);  // the wedge tip and the face's D
}

// 19E: in through node A, out through edge BC: faces BDA, D'CA'.
TEST(Figures, Fig19E_NodeInOppositeEdgeOut) {
  Case c;
  c.go(kACZ, {v2(0.0, 0.5), v2(0.0, 0.0), v2(1.0, 0.6)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19E);
  EXPECT_EQ(c.abc.faces, canon_all({"BPA", "PCA"}));  // the only edge crossing here is the exit: 'P'
  EXPECT_EQ(c.abc.edges, sorted({"BP", "PA", "AB", "PC", "CA", "AP"}));
  EXPECT_EQ(c.copies('A'), 2u);
  EXPECT_EQ(c.copies('P'), 2u);
}

// 19F: in through node A, out through node C: the face becomes BDA (D the side of C facing B).
TEST(Figures, Fig19F_NodeInOtherNodeOut) {
  Case c;
  c.go(kACZ, {v2(0.0, 0.5), v2(0.0, 0.0), v2(0.5, 0.3), v2(0.5, 0.9), v2(0.8, 0.8)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19F);
  EXPECT_EQ(c.abc.faces, canon_all({"BCA"}));
  EXPECT_EQ(c.abc.edges, sorted({"BC", "CA", "AB"}));
}

// 19G: in through node A, out through edge AB: the face becomes BCD' and A'D'C; AD is the
// neighbour's edge.
TEST(Figures, Fig19G_NodeInAdjacentEdgeOut) {
  Case c;
  c.go(kACZ, {v2(0.0, 0.5), v2(0.0, 0.0), v2(0.5, 0.3), v2(0.6, -0.3)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19G);
  EXPECT_EQ(c.abc.faces, canon_all({"BCP", "APC"}));
  EXPECT_EQ(c.abc.edges, sorted({"BC", "CP", "PB", "AP", "CA"}));
  EXPECT_EQ(c.copies('P'), 1u);  // D'; D is on the neighbour's side of the cut along AD
}

// 19H: in and out through node A: D and D' collapse into one node D; the face keeps the 18D
// subdivision (like 18B: D inside, A divided).
TEST(Figures, Fig19H_NodeInSameNodeOut) {
  Case c;
  c.go(kACZ, {v2(0.0, 0.5), v2(0.0, 0.0), v2(0.5, 0.3), v2(0.0, 0.0), v2(0.5, -0.3)});
  ASSERT_GE(c.run.left.size(), 2u);
  EXPECT_EQ(c.run.left[1], Figure::k19H);
  EXPECT_EQ(c.abc.faces, canon_all({"DAB", "DBC", "DCA"}));
  EXPECT_EQ(c.abc.edges, sorted({"AD", "AB", "BD", "BC", "CD", "CA", "AD"}));
  EXPECT_EQ(c.copies('D'), 1u);
}

}  // namespace
}  // namespace hapticsim::cutting::test
