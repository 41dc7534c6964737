#include "hapticsim/mesh/invariants.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace hapticsim::mesh {
namespace {

struct Checker {
  std::vector<Issue> out;
  bool full() const { return out.size() >= kMaxIssues; }
  void fail(const char* element, std::size_t index, std::string value, std::string expected) {
    if (!full()) out.push_back({IssueKind::kBrokenInvariant, element, index, std::move(value), std::move(expected)});
  }
};

std::string id(Index i) { return i == kNone ? std::string("none") : std::to_string(i); }

}  // namespace

std::vector<Issue> check_invariants(const Mesh& m) {
  Checker ck;
  const std::size_t n = m.node_count(), ne = m.edge_count(), nh = m.half_spring_count(), nf = m.face_count();
  auto sz = [&](const char* what, std::size_t got, std::size_t want) {
    if (got != want) ck.fail(what, kNoIndex, std::string("size ") + std::to_string(got), std::string("size ") + std::to_string(want));
  };
  sz("home", m.home.size(), n);
  sz("velocity", m.velocity.size(), n);
  sz("mass", m.mass.size(), n);
  sz("home_ks", m.home_ks.size(), n);
  sz("home_kd", m.home_kd.size(), n);
  sz("node_spring", m.node_spring.size(), n);
  sz("ks", m.ks.size(), ne);
  sz("kd", m.kd.size(), ne);
  sz("hs_origin", nh, 2 * ne);
  sz("hs_face", m.hs_face.size(), nh);
  sz("hs_next", m.hs_next.size(), nh);
  sz("hs_prev", m.hs_prev.size(), nh);
  sz("face_spring", m.face_spring.size(), nf);
  if (!ck.out.empty()) return ck.out;  // the rest would index out of bounds

  // Ids in range first, so the structural checks below can follow pointers safely.
  for (std::size_t h = 0; h < nh; ++h) {
    if (m.hs_origin[h] >= n) ck.fail("half-spring", h, std::string("origin ") + id(m.hs_origin[h]), std::string("a node below ") + std::to_string(n));
    if (m.hs_face[h] != kNone && m.hs_face[h] >= nf) ck.fail("half-spring", h, std::string("face ") + id(m.hs_face[h]), std::string("a face below ") + std::to_string(nf) + " or none");
    if (m.hs_next[h] >= nh) ck.fail("half-spring", h, std::string("next ") + id(m.hs_next[h]), std::string("a half-spring below ") + std::to_string(nh));
    if (m.hs_prev[h] >= nh) ck.fail("half-spring", h, std::string("prev ") + id(m.hs_prev[h]), std::string("a half-spring below ") + std::to_string(nh));
  }
  for (std::size_t v = 0; v < n; ++v)
    if (m.node_spring[v] != kNone && m.node_spring[v] >= nh) ck.fail("node", v, std::string("node_spring ") + id(m.node_spring[v]), "a half-spring or none");
  for (std::size_t f = 0; f < nf; ++f) {
    if (m.face_spring[f] >= nh) ck.fail("face", f, std::string("face_spring ") + id(m.face_spring[f]), "a half-spring");
    for (Index v : m.face_nodes[f])
      if (v >= n) ck.fail("face", f, std::string("node ") + id(v), std::string("a node below ") + std::to_string(n));
  }
  if (!ck.out.empty()) return ck.out;

  for (std::size_t h = 0; h < nh && !ck.full(); ++h) {
    const Index hi = static_cast<Index>(h);
    if (m.hs_prev[m.hs_next[h]] != hi) ck.fail("half-spring", h, std::string("prev(next) = ") + id(m.hs_prev[m.hs_next[h]]), "the half-spring itself");
    if (m.hs_origin[m.hs_next[h]] != terminal_node(m, hi))
      ck.fail("half-spring", h, std::string("next starts at node ") + id(m.hs_origin[m.hs_next[h]]), std::string("the terminal node ") + id(terminal_node(m, hi)));
    if (m.hs_origin[h] == terminal_node(m, hi)) ck.fail("half-spring", h, std::string("origin = terminal = ") + id(m.hs_origin[h]), "two distinct end nodes");
    if (m.hs_face[h] == kNone && m.hs_face[h ^ 1u] == kNone)
      ck.fail("half-spring", h, "no face on either side", "a face on at least one side of every edge");
    if (m.hs_face[h] != kNone && m.hs_face[m.hs_next[h]] != m.hs_face[h])
      ck.fail("half-spring", h, std::string("next has face ") + id(m.hs_face[m.hs_next[h]]), std::string("the same left face ") + id(m.hs_face[h]));
    if (m.hs_face[h] == kNone && m.hs_face[m.hs_next[h]] != kNone)
      ck.fail("half-spring", h, std::string("boundary, next has face ") + id(m.hs_face[m.hs_next[h]]), "the next boundary half-spring");
  }
  for (std::size_t f = 0; f < nf && !ck.full(); ++f) {
    const Index h0 = m.face_spring[f];
    const Index h1 = m.hs_next[h0], h2 = m.hs_next[h1];
    const Index fi = static_cast<Index>(f);
    if (m.hs_next[h2] != h0) ck.fail("face", f, "loop longer than 3", "a triangle loop of 3 half-springs");
    const std::array<Index, 3> hs{h0, h1, h2};
    for (std::size_t c = 0; c < 3; ++c) {
      if (m.hs_face[hs[c]] != fi) ck.fail("face", f, std::string("half-spring ") + id(hs[c]) + " has face " + id(m.hs_face[hs[c]]), std::string("left face ") + id(fi));
      if (m.hs_origin[hs[c]] != m.face_nodes[f][c])
        ck.fail("face", f, std::string("corner ") + std::to_string(c) + " node " + id(m.face_nodes[f][c]), std::string("the origin ") + id(m.hs_origin[hs[c]]) + " of its half-spring");
    }
  }

  // Exactly three half-springs name each face (so no stray loop claims a face it is not the loop of).
  {
    std::vector<Index> per_face(nf, 0);
    for (std::size_t h = 0; h < nh; ++h)
      if (m.hs_face[h] != kNone) ++per_face[m.hs_face[h]];
    for (std::size_t f = 0; f < nf && !ck.full(); ++f)
      if (per_face[f] != 3) ck.fail("face", f, std::to_string(per_face[f]) + " half-springs have it as left face", "exactly 3");
  }

  // Rotation around each node covers exactly its outgoing half-springs.
  std::vector<Index> degree(n, 0);
  std::vector<char> boundary_out(n, 0);
  for (std::size_t h = 0; h < nh; ++h) {
    ++degree[m.hs_origin[h]];
    if (m.hs_face[h] == kNone) ++boundary_out[m.hs_origin[h]];
  }
  for (std::size_t v = 0; v < n && !ck.full(); ++v) {
    const Index first = m.node_spring[v];
    if (first == kNone) {
      if (degree[v] != 0) ck.fail("node", v, "node_spring none", std::string("one of its ") + std::to_string(degree[v]) + " outgoing half-springs");
      continue;
    }
    if (m.hs_origin[first] != v) { ck.fail("node", v, std::string("node_spring leaves node ") + id(m.hs_origin[first]), "a half-spring leaving the node"); continue; }
    if (boundary_out[v] > 1) ck.fail("node", v, std::to_string(+boundary_out[v]) + " boundary half-springs leave it", "at most one (single fan)");
    if (boundary_out[v] == 1 && m.hs_face[first] != kNone) ck.fail("node", v, std::string("node_spring ") + id(first) + " is interior", "its boundary half-spring");
    Index count = 0;
    Index h = first;
    do {
      if (m.hs_origin[h] != v) { ck.fail("node", v, std::string("rotation reached half-spring ") + id(h), "only half-springs leaving the node"); break; }
      h = next_around_node(m, h);
      ++count;
    } while (h != first && count <= degree[v]);
    if (count != degree[v]) ck.fail("node", v, std::string("rotation visits ") + std::to_string(count), std::to_string(degree[v]) + " outgoing half-springs (single fan)");
  }

  // No parallel edges.
  {
    std::vector<std::pair<Index, Index>> keys(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
      keys[e] = {std::min(a, b), std::max(a, b)};
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 1; i < ne; ++i)
      if (keys[i] == keys[i - 1]) ck.fail("edge", kNoIndex, std::string("(") + id(keys[i].first) + ", " + id(keys[i].second) + ") twice", "one edge per node pair");
  }

  for (std::size_t v = 0; v < n && !ck.full(); ++v) {
    if (!core::is_finite(m.position[v]) || !core::is_finite(m.home[v]) || !core::is_finite(m.velocity[v]))
      ck.fail("node", v, "non-finite position, home or velocity", "finite values");
    if (!(m.mass[v] > 0) || !std::isfinite(m.mass[v])) ck.fail("node", v, std::string("mass ") + std::to_string(m.mass[v]), "mass > 0");
    if (!(m.home_ks[v] >= 0) || !(m.home_kd[v] >= 0)) ck.fail("node", v, "negative or NaN home spring constant", "home_ks, home_kd >= 0");
  }
  for (std::size_t e = 0; e < ne && !ck.full(); ++e) {
    if (!(m.rest_length[e] >= 0) || !std::isfinite(m.rest_length[e])) ck.fail("edge", e, std::string("rest length ") + std::to_string(m.rest_length[e]), "finite >= 0");
    if (!(m.ks[e] > 0) || !std::isfinite(m.ks[e])) ck.fail("edge", e, std::string("ks ") + std::to_string(m.ks[e]), "finite > 0");
    if (!(m.kd[e] >= 0) || !std::isfinite(m.kd[e])) ck.fail("edge", e, std::string("kd ") + std::to_string(m.kd[e]), "finite >= 0");
  }
  return ck.out;
}

}  // namespace hapticsim::mesh
