// Helpers shared by the cutting tests: small meshes, the invariants assertion, and naming the nodes
// of a cut face by where they sit, so a figure's faces and springs can be compared as letters.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/invariants.hpp"

namespace hapticsim::cutting::test {

inline std::string invariant_report(const Mesh& m) {
  std::string s;
  for (const auto& is : mesh::check_invariants(m)) s += mesh::format_issue(is, {}) + "\n";
  return s;
}

#define EXPECT_MESH_VALID(m) EXPECT_EQ(::hapticsim::cutting::test::invariant_report(m), "")
#define ASSERT_MESH_VALID(m) ASSERT_EQ(::hapticsim::cutting::test::invariant_report(m), "")

inline Vec3d v2(double x, double y) { return {x, y, 0.0}; }

// Face ABC with a neighbour across each edge: BAX below AB, CBY right of BC, ACZ left of CA.
struct Star {
  Mesh m;
  std::map<char, Vec3d> at;
};
inline Star make_star(double kr = 1.0) {
  Star s;
  s.at = {{'A', v2(0, 0)}, {'B', v2(1, 0)}, {'C', v2(0.5, 0.9)},
          {'X', v2(0.5, -0.9)}, {'Y', v2(1.5, 0.9)}, {'Z', v2(-0.5, 0.9)}};
  const std::vector<Vec3d> nodes{s.at['A'], s.at['B'], s.at['C'], s.at['X'], s.at['Y'], s.at['Z']};
  const std::vector<mesh::Triangle> tris{{0, 1, 2}, {1, 0, 3}, {2, 1, 4}, {0, 2, 5}};
  mesh::Material mat;
  mat.kr = kr;
  s.m = mesh::build_mesh(nodes, tris, mat);
  return s;
}

inline bool near(const Vec3d& a, const Vec3d& b) { return norm(a - b) < 1e-9; }

// Label of a node: a named corner it sits on, else a named crossing point, else 'D'.
inline char label(const Mesh& m, Index v, const std::map<char, Vec3d>& corners,
                  const std::vector<std::pair<char, Vec3d>>& points) {
  for (const auto& [c, p] : corners)
    if (near(m.home[v], p)) return c;
  for (const auto& [c, p] : points)
    if (near(m.home[v], p)) return c;
  return 'D';
}

// The same face written from its smallest rotation (orientation kept).
inline std::string canon(std::string f) {
  std::string best = f;
  for (int k = 0; k < 2; ++k) {
    std::rotate(f.begin(), f.begin() + 1, f.end());
    best = std::min(best, f);
  }
  return best;
}
inline std::vector<std::string> canon_all(std::vector<std::string> fs) {
  for (auto& f : fs) f = canon(f);
  std::sort(fs.begin(), fs.end());
  return fs;
}

inline bool inside_tri(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  auto side = [](const Vec3d& o, const Vec3d& d, const Vec3d& q) {
    return (d.x - o.x) * (q.y - o.y) - (d.y - o.y) * (q.x - o.x);
  };
  return side(a, b, p) > 1e-12 && side(b, c, p) > 1e-12 && side(c, a, p) > 1e-12;
}

// Faces whose home centroid lies inside the home triangle (a, b, c).
inline std::vector<Index> faces_inside(const Mesh& m, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  std::vector<Index> out;
  for (Index f = 0; f < m.face_count(); ++f) {
    const auto& n = m.face_nodes[f];
    const Vec3d g = (m.home[n[0]] + m.home[n[1]] + m.home[n[2]]) / 3.0;
    if (inside_tri(g, a, b, c)) out.push_back(f);
  }
  return out;
}

struct Labelled {
  std::vector<std::string> faces;  // canonical, sorted
  std::vector<std::string> edges;  // two sorted letters each, sorted
  std::map<char, std::vector<Index>> ids;  // distinct node ids per letter
};
inline Labelled labelled(const Mesh& m, const std::vector<Index>& faces, const std::map<char, Vec3d>& corners,
                         const std::vector<std::pair<char, Vec3d>>& points) {
  Labelled out;
  std::vector<Index> edges;
  for (Index f : faces) {
    std::string s;
    for (Index v : m.face_nodes[f]) {
      const char c = label(m, v, corners, points);
      s += c;
      auto& l = out.ids[c];
      if (std::find(l.begin(), l.end(), v) == l.end()) l.push_back(v);
    }
    out.faces.push_back(s);
    for (Index h : mesh::face_springs(m, f)) edges.push_back(h >> 1);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  for (Index e : edges) {
    std::string s{label(m, m.hs_origin[2 * e], corners, points), label(m, m.hs_origin[2 * e + 1], corners, points)};
    std::sort(s.begin(), s.end());
    out.edges.push_back(s);
  }
  out.faces = canon_all(out.faces);
  std::sort(out.edges.begin(), out.edges.end());
  return out;
}
inline std::vector<std::string> sorted(std::vector<std::string> v) {
  for (auto& s : v) std::sort(s.begin(), s.end());
  std::sort(v.begin(), v.end());
  return v;
}

// Runs a cut along `path` (begin at path[0] in `face`, advance to the rest), checking the invariants
// after every call; collects the edge crossing points as 'P', 'Q', ... in order.
struct PathRun {
  std::vector<Figure> left, entered;
  std::vector<std::pair<char, Vec3d>> points;
};
inline PathRun run_path(Mesh& m, CutSession& s, Index face, const std::vector<Vec3d>& path, bool finish = true) {
  PathRun r;
  auto collect = [&] {
    for (const auto& t : s.transitions()) {
      r.left.push_back(t.left);
      r.entered.push_back(t.entered);
      const bool end_record = t.left == Figure::k18C || t.left == Figure::k18D;  // from end()
      if (!t.through_node && !end_record) r.points.emplace_back(static_cast<char>('P' + r.points.size()), t.point);
    }
  };
  s.begin(face, path[0]);
  collect();
  EXPECT_MESH_VALID(m);
  for (std::size_t i = 1; i < path.size(); ++i) {
    s.advance(path[i]);
    collect();
    EXPECT_MESH_VALID(m);
  }
  if (finish) {
    s.end();
    collect();
    EXPECT_MESH_VALID(m);
  }
  return r;
}

}  // namespace hapticsim::cutting::test
