#include "hapticsim/cutting/local_remesh.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "hapticsim/cutting/error.hpp"
#include "hapticsim/mesh/edit.hpp"

namespace hapticsim::cutting {
namespace {

constexpr std::size_t kNoPos = static_cast<std::size_t>(-1);

bool contains(std::span<const Index> v, Index x) { return std::find(v.begin(), v.end(), x) != v.end(); }

bool is_cut_pair(std::span<const NodePair> cut, Index a, Index b) {
  for (const auto& [p, q] : cut)
    if ((p == a && q == b) || (p == b && q == a)) return true;
  return false;
}

std::string tri_text(const Tri& t) {
  return "(" + std::to_string(t[0]) + ", " + std::to_string(t[1]) + ", " + std::to_string(t[2]) + ")";
}

}  // namespace

// The slots hold only the nodes of the faces one transition removes and adds (a few dozen), so a node's slot is
// found by a scan over them: the cost follows the cut, not the mesh (no per-node array sized to the whole mesh).
Index LocalRemesher::slot_index(Index v) const {
  for (std::size_t i = 0; i < used_slots_; ++i)
    if (slots_[i].node == v) return static_cast<Index>(i);
  return kNone;
}

Index LocalRemesher::slot_of(const Mesh& m, Index v) {
  if (const Index i = slot_index(v); i != kNone) return i;
  if (used_slots_ == slots_.size()) slots_.emplace_back();
  NodeSlot& s = slots_[used_slots_];
  s.node = v;
  s.out.clear();
  mesh::for_each_outgoing(m, v, [&](Index h) { s.out.push_back(h); });
  return static_cast<Index>(used_slots_++);
}

Index LocalRemesher::find_half(const Mesh& m, Index a, Index b) const {
  const NodeSlot& s = slots_[slot_index(a)];
  for (Index h : s.out)
    if (m.hs_origin[h ^ 1u] == b) return h;
  return kNone;
}

Index LocalRemesher::new_edge(Mesh& m, Index a, Index b, const EdgeMaterial& mat, RemeshResult& out) {
  const double rest = mat.kr * norm(m.home[a] - m.home[b]);
  const Index e = mesh::add_edge(m, a, b, rest, mat.ks, mat.kd);
  slots_[slot_index(a)].out.push_back(2 * e);
  slots_[slot_index(b)].out.push_back(2 * e + 1);
  out.new_edges.push_back(e);
  return e;
}

void LocalRemesher::move_edge(Mesh& m, Index from, Index to) {
  auto remap = [&](Index x) { return (x >> 1) == from ? Index(2 * to + (x & 1u)) : x; };
  for (Index j = 0; j < 2; ++j) {
    const Index s = 2 * from + j, t = 2 * to + j;
    m.hs_origin[t] = m.hs_origin[s];
    m.hs_face[t] = m.hs_face[s];
    m.hs_next[t] = remap(m.hs_next[s]);
    m.hs_prev[t] = remap(m.hs_prev[s]);
  }
  for (Index j = 0; j < 2; ++j) {
    const Index s = 2 * from + j, t = 2 * to + j;
    m.hs_prev[m.hs_next[t]] = t;
    m.hs_next[m.hs_prev[t]] = t;
    if (m.hs_face[t] != kNone && m.face_spring[m.hs_face[t]] == s) m.face_spring[m.hs_face[t]] = t;
    if (m.node_spring[m.hs_origin[t]] == s) m.node_spring[m.hs_origin[t]] = t;
  }
  m.rest_length[to] = m.rest_length[from];
  m.ks[to] = m.ks[from];
  m.kd[to] = m.kd[from];
}

void LocalRemesher::move_face(Mesh& m, Index from, Index to) {
  m.face_nodes[to] = m.face_nodes[from];
  m.face_spring[to] = m.face_spring[from];
  Index h = m.face_spring[to];
  for (int c = 0; c < 3; ++c) {
    m.hs_face[h] = to;
    h = m.hs_next[h];
  }
}

void LocalRemesher::apply(Mesh& m, std::span<const Index> remove, std::span<const Tri> add,
                          std::span<const NodePair> cut, std::span<const EdgeMaterial> mats, RemeshResult& out) {
  out.clear();
  const std::size_t nf = m.face_count(), nn = m.node_count();
  // ---- checks before any change ----
  for (std::size_t i = 0; i < remove.size(); ++i) {
    if (remove[i] >= nf)
      throw CutError(cut_message("removed face", i, std::to_string(remove[i]), "a face below " + std::to_string(nf)));
    if (std::find(remove.begin(), remove.begin() + static_cast<std::ptrdiff_t>(i), remove[i]) !=
        remove.begin() + static_cast<std::ptrdiff_t>(i))
      throw CutError(cut_message("removed face", i, std::to_string(remove[i]), "each face listed once"));
  }
  if (mats.empty() || (mats.size() != 1 && mats.size() != add.size()))
    throw CutError(cut_message("edge materials", static_cast<std::size_t>(-1), std::to_string(mats.size()),
                               "1 or one per new triangle (" + std::to_string(add.size()) + ")"));
  for (std::size_t i = 0; i < add.size(); ++i) {
    const Tri& t = add[i];
    for (Index v : t)
      if (v >= nn)
        throw CutError(cut_message("new triangle", i, tri_text(t), "nodes below " + std::to_string(nn)));
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      throw CutError(cut_message("new triangle", i, tri_text(t), "three distinct nodes"));
  }
  used_slots_ = 0;
  for (Index r : remove)
    for (Index v : m.face_nodes[r]) slot_of(m, v);
  for (const Tri& t : add)
    for (Index v : t) slot_of(m, v);
  for (std::size_t i = 0; i < add.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      const Index a = add[i][static_cast<std::size_t>(c)], b = add[i][static_cast<std::size_t>((c + 1) % 3)];
      const Index h = find_half(m, a, b);
      if (h != kNone && m.hs_face[h] != kNone && !contains(remove, m.hs_face[h]))
        throw CutError(cut_message("new triangle", i, tri_text(add[i]),
                                   "no side already used by face " + std::to_string(m.hs_face[h]) + " that stays"));
      for (std::size_t j = 0; j < i; ++j)
        for (int d = 0; d < 3; ++d)
          if (add[j][static_cast<std::size_t>(d)] == a && add[j][static_cast<std::size_t>((d + 1) % 3)] == b)
            throw CutError(cut_message("new triangle", i, tri_text(add[i]),
                                       "no side shared in the same direction with new triangle " + std::to_string(j)));
    }
  }

  // ---- 1. detach the removed faces ----
  for (Index r : remove) {
    Index h = m.face_spring[r];
    for (int c = 0; c < 3; ++c) {
      const Index nx = m.hs_next[h];
      m.hs_face[h] = kNone;
      h = nx;
    }
  }
  // ---- 2./3. the new triangles, their edges, the slit ----
  for (std::size_t i = 0; i < add.size(); ++i) {
    Index f;
    if (i < remove.size()) {
      f = remove[i];
    } else {
      f = static_cast<Index>(m.face_count());
      m.face_nodes.push_back({});
      m.face_spring.push_back(kNone);
    }
    out.faces.push_back(f);
    m.face_nodes[f] = add[i];
    const EdgeMaterial& mat = mats.size() == 1 ? mats[0] : mats[i];
    std::array<Index, 3> hs{};
    for (std::size_t c = 0; c < 3; ++c) {
      const Index a = add[i][c], b = add[i][(c + 1) % 3];
      Index h = find_half(m, a, b);
      if (h != kNone && m.hs_face[h] != kNone)
        throw std::logic_error("cutting: half-spring " + std::to_string(h) + " used twice");
      if (h != kNone && m.hs_face[h ^ 1u] != kNone && is_cut_pair(cut, a, b)) h = kNone;  // other slit side
      if (h == kNone) h = 2 * new_edge(m, a, b, mat, out);
      m.hs_face[h] = f;
      hs[c] = h;
    }
    for (std::size_t c = 0; c < 3; ++c) {
      m.hs_next[hs[c]] = hs[(c + 1) % 3];
      m.hs_prev[hs[(c + 1) % 3]] = hs[c];
    }
    m.face_spring[f] = hs[0];
  }
  // ---- 6a. edges left without a face ----
  dead_edges_.clear();
  for (std::size_t s = 0; s < used_slots_; ++s) {
    auto& o = slots_[s].out;
    for (Index h : o)
      if (m.hs_face[h] == kNone && m.hs_face[h ^ 1u] == kNone && (h & 1u) == 0) dead_edges_.push_back(h >> 1);
    o.erase(std::remove_if(o.begin(), o.end(),
                           [&](Index h) { return m.hs_face[h] == kNone && m.hs_face[h ^ 1u] == kNone; }),
            o.end());
  }
  // An edge whose even half starts at a node without a slot would have been missed: every dead edge
  // belonged to a removed face, so both its ends have slots and its even half is seen above.
  // ---- 4./5. fans, node splits, boundary links ----
  const std::size_t slot_count = used_slots_;
  for (std::size_t s = 0; s < slot_count; ++s) {
    const Index v = slots_[s].node;
    const auto& o = slots_[s].out;
    seen_.assign(o.size(), 0);
    auto pos = [&](Index h) {
      for (std::size_t k = 0; k < o.size(); ++k)
        if (o[k] == h) return k;
      return kNoPos;
    };
    fan_.clear();  // fans, each terminated by kNone
    std::size_t fans = 0;
    auto walk = [&](std::size_t k0, bool open) {
      std::size_t k = k0;
      for (std::size_t guard = 0; guard <= o.size(); ++guard) {
        const Index h = o[k];
        seen_[k] = 1;
        fan_.push_back(h);
        if (m.hs_face[h] == kNone) break;
        const std::size_t nk = pos(m.hs_prev[h] ^ 1u);
        if (nk == kNoPos)
          throw std::logic_error("cutting: rotation around node " + std::to_string(v) + " leaves its half-springs");
        if (!open && nk == k0) break;
        k = nk;
      }
      fan_.push_back(kNone);
      ++fans;
    };
    for (std::size_t k = 0; k < o.size(); ++k)
      if (m.hs_face[o[k]] != kNone && m.hs_face[o[k] ^ 1u] == kNone) walk(k, true);
    for (std::size_t k = 0; k < o.size(); ++k)
      if (!seen_[k]) {
        if (m.hs_face[o[k]] == kNone)
          throw std::logic_error("cutting: boundary half-spring " + std::to_string(o[k]) + " at node " +
                                 std::to_string(v) + " ends no fan");
        walk(k, false);
      }
    if (fans == 0) {
      m.node_spring[v] = kNone;
      continue;
    }
    std::size_t begin = 0;
    for (std::size_t fi = 0; fi < fans; ++fi) {
      std::size_t end = begin;
      while (fan_[end] != kNone) ++end;
      Index w = v;
      if (fi > 0) {
        w = static_cast<Index>(m.node_count());
        m.position.push_back(m.position[v]);
        m.home.push_back(m.home[v]);
        m.velocity.push_back(m.velocity[v]);
        m.mass.push_back(m.mass[v]);
        m.home_ks.push_back(m.home_ks[v]);
        m.home_kd.push_back(m.home_kd[v]);
        m.node_spring.push_back(kNone);
        out.split_nodes.emplace_back(v, w);
        for (std::size_t k = begin; k < end; ++k) {
          const Index h = fan_[k];
          m.hs_origin[h] = w;
          if (m.hs_face[h] != kNone)
            for (Index& c : m.face_nodes[m.hs_face[h]])
              if (c == v) c = w;
        }
      }
      const Index first = fan_[begin], last = fan_[end - 1];
      if (m.hs_face[last] == kNone) {  // open fan: link the boundary loop through this node
        m.hs_next[first ^ 1u] = last;
        m.hs_prev[last] = first ^ 1u;
        m.node_spring[w] = last;
      } else {
        m.node_spring[w] = first;
      }
      begin = end + 1;
    }
  }
  // ---- 6b. compaction: dead edges, surplus faces ----
  std::sort(dead_edges_.begin(), dead_edges_.end(), std::greater<>());
  dead_edges_.erase(std::unique(dead_edges_.begin(), dead_edges_.end()), dead_edges_.end());
  for (Index d : dead_edges_) {
    const Index last = static_cast<Index>(m.edge_count() - 1);
    if (d != last) {
      move_edge(m, last, d);
      for (Index& e : out.new_edges)
        if (e == last) e = d;
    }
    m.rest_length.pop_back();
    m.ks.pop_back();
    m.kd.pop_back();
    for (int j = 0; j < 2; ++j) {
      m.hs_origin.pop_back();
      m.hs_face.pop_back();
      m.hs_next.pop_back();
      m.hs_prev.pop_back();
    }
    ++out.removed_edges;
  }
  if (remove.size() > add.size()) {
    free_faces_.assign(remove.begin() + static_cast<std::ptrdiff_t>(add.size()), remove.end());
    std::sort(free_faces_.begin(), free_faces_.end(), std::greater<>());
    for (Index d : free_faces_) {
      const Index last = static_cast<Index>(m.face_count() - 1);
      if (d != last) {
        move_face(m, last, d);
        out.moved_faces.emplace_back(last, d);
        for (Index& f : out.faces)
          if (f == last) f = d;
      }
      m.face_nodes.pop_back();
      m.face_spring.pop_back();
    }
  }
}

void refresh_rest_lengths(Mesh& m, Index v, double kr) {
  mesh::for_each_outgoing(m, v, [&](Index h) {
    m.rest_length[h >> 1] = kr * norm(m.home[v] - m.home[m.hs_origin[h ^ 1u]]);
  });
}

}  // namespace hapticsim::cutting
