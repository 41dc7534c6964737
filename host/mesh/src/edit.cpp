#include "hapticsim/mesh/edit.hpp"

#include <stdexcept>
#include <string>

namespace hapticsim::mesh {

Index add_node(Mesh& m, const NodeInit& init) {
  const auto v = static_cast<Index>(m.node_count());
  m.position.push_back(init.position);
  m.home.push_back(init.home);
  m.velocity.push_back(init.velocity);
  m.mass.push_back(init.mass);
  m.home_ks.push_back(init.home_ks);
  m.home_kd.push_back(init.home_kd);
  m.node_spring.push_back(kNone);
  return v;
}

Index add_edge(Mesh& m, Index a, Index b, double rest_length, double ks, double kd) {
  const auto e = static_cast<Index>(m.edge_count());
  m.rest_length.push_back(rest_length);
  m.ks.push_back(ks);
  m.kd.push_back(kd);
  for (Index origin : {a, b}) {
    m.hs_origin.push_back(origin);
    m.hs_face.push_back(kNone);
    m.hs_next.push_back(kNone);
    m.hs_prev.push_back(kNone);
  }
  return e;
}

namespace {

void link(Mesh& m, Index from, Index to) {
  m.hs_next[from] = to;
  m.hs_prev[to] = from;
}

// face_nodes follow the loop from face_spring (corner 0 = origin of face_spring).
void refresh_face(Mesh& m, Index f) {
  const Index h0 = m.face_spring[f];
  const Index h1 = m.hs_next[h0];
  m.face_nodes[f] = {m.hs_origin[h0], m.hs_origin[h1], m.hs_origin[m.hs_next[h1]]};
}

Index new_face(Mesh& m, Index h0, Index h1, Index h2) {
  const auto f = static_cast<Index>(m.face_count());
  m.face_nodes.push_back({});
  m.face_spring.push_back(h0);
  for (Index h : {h0, h1, h2}) m.hs_face[h] = f;
  link(m, h0, h1);
  link(m, h1, h2);
  link(m, h2, h0);
  refresh_face(m, f);
  return f;
}

// Splits the face left of `left` (a -> w after the edge split), whose old loop was a->b, b->c, c->a,
// with `right_part` = the new w -> b half. Returns nothing; all links are rewritten.
void split_face(Mesh& m, Index left, Index right_part, Index hn, Index hp, double ratio, Index ks_edge) {
  const Index f = m.hs_face[left];
  const Index w = m.hs_origin[right_part];
  const Index c = m.hs_origin[hp];
  const double rest = ratio * norm(m.home[w] - m.home[c]);
  const Index k = add_edge(m, w, c, rest, m.ks[ks_edge], m.kd[ks_edge]);
  const Index k0 = 2 * k, k1 = 2 * k + 1;  // w -> c, c -> w
  // Old face keeps a -> w -> c.
  m.hs_face[k0] = f;
  link(m, left, k0);
  link(m, k0, hp);
  if (m.face_spring[f] == hn) m.face_spring[f] = k0;
  refresh_face(m, f);
  // New face w -> b -> c.
  new_face(m, right_part, hn, k1);
}

}  // namespace

Index split_edge(Mesh& m, Index h, double t, double mass) {
  if (h >= m.half_spring_count()) throw std::out_of_range(std::string("split_edge: half-spring ") + std::to_string(h) + " does not exist");
  if (!(t > 0.0 && t < 1.0)) throw std::invalid_argument(std::string("split_edge: t = ") + std::to_string(t) + ", expected 0 < t < 1");
  const Index h0 = h, h1 = h ^ 1u;
  const Index a = m.hs_origin[h0], b = m.hs_origin[h1];
  const Index e = edge_of(h);
  const double home_len = norm(m.home[b] - m.home[a]);
  const double ratio = home_len > 0 ? m.rest_length[e] / home_len : 1.0;
  const double old_rest = m.rest_length[e];
  // Remember the old loops before rewiring.
  const Index f0 = m.hs_face[h0], f1 = m.hs_face[h1];
  const Index n0 = m.hs_next[h0], p0 = m.hs_prev[h0];
  const Index n1 = m.hs_next[h1], p1 = m.hs_prev[h1];

  const double s = 1.0 - t;
  const Index w = add_node(m, {m.position[a] * s + m.position[b] * t, m.home[a] * s + m.home[b] * t,
                               m.velocity[a] * s + m.velocity[b] * t, mass, m.home_ks[a] * s + m.home_ks[b] * t,
                               m.home_kd[a] * s + m.home_kd[b] * t});
  const Index e2 = add_edge(m, w, b, s * old_rest, m.ks[e], m.kd[e]);
  const Index g0 = 2 * e2, g1 = 2 * e2 + 1;  // w -> b, b -> w
  m.rest_length[e] = t * old_rest;
  m.hs_origin[h1] = w;                        // h0: a -> w, h1: w -> a
  if (m.node_spring[b] == h1) m.node_spring[b] = g1;

  // Side of h0 (a -> b): face (a, b, c) or the boundary.
  if (f0 == kNone) {
    m.hs_face[g0] = kNone;
    link(m, h0, g0);
    link(m, g0, n0);
  } else {
    split_face(m, h0, g0, n0, p0, ratio, e);
  }
  // Side of h1 (old b -> a, now w -> a): face (b, a, d) becomes (w, a, d) + (b, w, d).
  if (f1 == kNone) {
    m.hs_face[g1] = kNone;
    link(m, p1, g1);
    link(m, g1, h1);
  } else {
    // The loop of f1 is h1 (w -> a), n1 (a -> d), p1 (d -> b). Split it at w: f1 keeps w -> a -> d,
    // the new face is b -> w -> d.
    const Index d = m.hs_origin[p1];
    const double rest = ratio * norm(m.home[w] - m.home[d]);
    const Index k = add_edge(m, w, d, rest, m.ks[e], m.kd[e]);
    const Index l0 = 2 * k, l1 = 2 * k + 1;  // w -> d, d -> w
    m.hs_face[l1] = f1;
    link(m, n1, l1);
    link(m, l1, h1);
    if (m.face_spring[f1] == p1) m.face_spring[f1] = l1;
    refresh_face(m, f1);
    new_face(m, g1, l0, p1);
  }
  // w's node_spring must be its boundary half-spring if it has one.
  m.node_spring[w] = (f0 == kNone) ? g0 : h1;
  return w;
}

}  // namespace hapticsim::mesh
