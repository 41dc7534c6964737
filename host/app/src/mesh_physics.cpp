#include "hapticsim/app/mesh_physics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hapticsim/app/session_error.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "hapticsim/physics/stability.hpp"

namespace hapticsim::app {

std::unique_ptr<BodyPhysics> make_body_physics(const mesh::Scene& scene, std::span<const std::size_t> objects,
                                               const physics::PropagationConfig& config) {
  auto bp = std::make_unique<BodyPhysics>();
  bp->objects.assign(objects.begin(), objects.end());
  std::size_t n = 0;
  std::string names;
  for (const std::size_t o : objects) {
    bp->offset.push_back(n);
    n += scene.objects[o].mesh.node_count();
    names += (names.empty() ? "object[" : ", object[") + std::to_string(o) + "] '" + scene.objects[o].name + "'";
  }
  try {
    bp->sys = physics::body_spring_system(scene, objects);
    bp->prop = std::make_unique<physics::Propagator>(bp->sys, config);
  } catch (const std::exception& e) {
    throw SessionError(scene.file + ": " + names + ": " + e.what());
  }
  return bp;
}

physics::StabilityDecision apply_scene_stability(const mesh::Scene& scene, const physics::PropagationConfig& config) {
  physics::StabilityDecision d;
  try {
    d = physics::scene_stability(scene, config);
  } catch (const std::exception& e) {
    throw SessionError(scene.file + ": stability: " + e.what());
  }
  std::fprintf(stderr, "hapticsim: stability: %s\n", d.message.c_str());
  if (d.action == physics::StabilityAction::kRefused) throw SessionError(d.message);
  return d;
}

MeshPhysics::MeshPhysics(mesh::Scene& scene)
    : MeshPhysics(scene, apply_scene_stability(scene, physics::scene_propagation_config(scene)).config) {}

MeshPhysics::MeshPhysics(mesh::Scene& scene, const physics::PropagationConfig& config) : scene_(scene), config_(config) {
  const std::size_t n = scene_.objects.size();
  body_of_.assign(n, 0);
  offset_.assign(n, 0);
  count_.assign(n, 0);
  load_.resize(n);
  change_.resize(n);
  for (const auto& objects : physics::scene_bodies(scene_)) {
    for (const std::size_t o : objects) body_of_[o] = bodies_.size();
    bodies_.emplace_back();
    build(bodies_.size() - 1, objects);
  }
}

void MeshPhysics::build(std::size_t b, std::vector<std::size_t> objects) {
  bodies_[b] = make_body_physics(scene_, objects, config_);
  // Room for what cuts append (rebuild()), so that the first cuts do not copy every array.
  physics::SpringSystem& s = bodies_[b]->sys;
  const std::size_t rn = s.node_count() + s.node_count() / 8 + 256, rs = s.spring_count() + s.spring_count() / 8 + 256;
  for (auto* v : {&s.position, &s.prev_position, &s.velocity, &s.home}) v->reserve(rn);
  for (auto* v : {&s.mass, &s.inv_mass, &s.home_ks, &s.home_kd}) v->reserve(rn);
  for (auto* v : {&s.ks, &s.kd, &s.rest}) v->reserve(rs);
  for (auto* v : {&s.adj_begin, &s.adj_end, &s.adj_capacity}) v->reserve(rn);
  for (auto* v : {&s.spring_i, &s.spring_j}) v->reserve(rs);
  for (auto* v : {&s.adj_spring, &s.adj_node}) v->reserve(2 * rs);
  if (visit_.size() < rn) visit_.resize(rn, 0);
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const std::size_t o = objects[k];
    offset_[o] = static_cast<std::uint32_t>(bodies_[b]->offset[k]);
    count_[o] = scene_.objects[o].mesh.node_count();
    load_[o].ks.assign(count_[o], 0.0);
    load_[o].kd.assign(count_[o], 0.0);
  }
  // Each connector seen from one end: in series with the home spring that holds its far end (the far
  // layer moves with the pressed one, so its edge springs add little); a far end without one adds nothing.
  auto add = [&](std::size_t obj, mesh::Index node, std::size_t far_obj, mesh::Index far_node, const mesh::ConnectorSpring& c) {
    const auto& far = scene_.objects[far_obj].mesh;
    if (body_of_[obj] != b || node >= load_[obj].ks.size() || far_node >= far.node_count()) return;
    const double kh = far.home_ks[far_node];
    const double share = kh > 0 ? kh / (c.ks + kh) : 0.0;
    load_[obj].ks[node] += c.ks * share;
    load_[obj].kd[node] += c.kd * share;
  };
  for (const mesh::ConnectorSpring& c : scene_.connector_springs) {
    add(c.object_a, c.node_a, c.object_b, c.node_b, c);
    add(c.object_b, c.node_b, c.object_a, c.node_a, c);
  }
}

std::span<const mesh::Vec3d> MeshPhysics::positions(std::size_t o) const {
  const BodyPhysics& bp = *bodies_[body_of_[o]];
  return std::span<const mesh::Vec3d>(bp.sys.position).subspan(offset_[o], count_[o]);
}

void MeshPhysics::to_body(std::size_t o, std::span<const std::uint32_t> nodes) {
  scratch_.resize(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) scratch_[k] = offset_[o] + nodes[k];
}

void MeshPhysics::propagate(std::size_t o, std::span<const std::uint32_t> nodes, std::span<const mesh::Vec3d> at) {
  auto& bp = body(o);
  if (offset_[o] == 0) {
    bp.prop->displace(nodes, at);
  } else {
    to_body(o, nodes);
    bp.prop->displace(scratch_, at);
  }
  (void)bp.prop->step();
  note_moved(bp);
  const auto active = bp.prop->active_nodes();
  if (active.size() < peak_active_) return;
  peak_active_ = active.size();
  for (const std::uint32_t n : active) {
    const std::uint32_t l = bp.prop->level(n);
    if (l != physics::kNoLevelCap) peak_level_ = std::max(peak_level_, l);  // a node relaxing with no level
  }
}

void MeshPhysics::release(std::size_t o) { body(o).prop->release(); }

void MeshPhysics::rebuild_full(std::size_t o, std::span<const std::uint32_t> displaced) {
  // The nodes still moving keep moving in the new system (an inner layer relaxing while the outer one is cut):
  // each as (object, node of the object), renumbered by the new offsets after the build.
  const BodyPhysics& old = body(o);
  std::vector<std::pair<std::size_t, std::uint32_t>> moving;
  for (const std::uint32_t n : old.prop->active_nodes()) {
    for (std::size_t k = 0; k < old.objects.size(); ++k) {
      const std::size_t q = old.objects[k];
      if (n >= old.offset[k] && n < old.offset[k] + count_[q]) {
        moving.emplace_back(q, static_cast<std::uint32_t>(n - old.offset[k]));
        break;
      }
    }
  }
  build(body_of_[o], old.objects);
  to_body(o, displaced);
  for (const auto& [q, local] : moving)
    if (local < count_[q]) scratch_.push_back(offset_[q] + local);
  if (!scratch_.empty()) body(o).prop->activate(scratch_);
  for (const std::size_t q : body(o).objects) change_[q] = {};
}

// Node v of the body's only object: its data from the mesh, its springs matched by far end against the mesh's
// edges at v (added, retired, constants updated). True when anything but the position and velocity differed.
bool MeshPhysics::sync_node(BodyPhysics& bp, const mesh::Mesh& m, std::uint32_t v) {
  physics::SpringSystem& s = bp.sys;
  bool diff = s.home[v] != m.home[v] || s.mass[v] != m.mass[v] || s.home_ks[v] != m.home_ks[v] || s.home_kd[v] != m.home_kd[v];
  s.position[v] = m.position[v];
  s.prev_position[v] = m.position[v];
  s.velocity[v] = m.velocity.size() == m.node_count() ? m.velocity[v] : mesh::Vec3d{};
  s.home[v] = m.home[v];
  s.mass[v] = m.mass[v];
  s.inv_mass[v] = 1.0 / m.mass[v];
  s.home_ks[v] = m.home_ks[v];
  s.home_kd[v] = m.home_kd[v];
  // The springs at v now, each matched once (a slit may join the same two nodes twice).
  const auto first = static_cast<std::uint32_t>(seen_springs_.size());
  mesh::for_each_outgoing(m, v, [&](mesh::Index h) {
    const mesh::Index e = mesh::edge_of(h);
    const mesh::Index w = mesh::terminal_node(m, h);
    for (std::uint32_t k = s.adj_begin[v]; k < s.adj_end[v]; ++k) {
      const std::uint32_t sp = s.adj_spring[k];
      if (s.adj_node[k] != w || std::find(seen_springs_.begin() + first, seen_springs_.end(), sp) != seen_springs_.end())
        continue;
      if (s.ks[sp] != m.ks[e] || s.kd[sp] != m.kd[e] || s.rest[sp] != m.rest_length[e]) {
        s.ks[sp] = m.ks[e];
        s.kd[sp] = m.kd[e];
        s.rest[sp] = m.rest_length[e];
        diff = true;
      }
      seen_springs_.push_back(sp);
      return;
    }
    seen_springs_.push_back(physics::add_spring(s, v, w, m.ks[e], m.kd[e], m.rest_length[e]));
    diff = true;
  });
  for (std::uint32_t k = s.adj_begin[v]; k < s.adj_end[v];) {
    const std::uint32_t sp = s.adj_spring[k];
    if (std::find(seen_springs_.begin() + first, seen_springs_.end(), sp) != seen_springs_.end()) {
      ++k;
      continue;
    }
    physics::retire_spring(s, sp);  // the list's last entry moves into slot k
    diff = true;
  }
  seen_springs_.resize(first);
  return diff;
}

void MeshPhysics::rebuild(std::size_t o, std::span<const std::uint32_t> displaced, std::span<const mesh::Index> seeds) {
  BodyPhysics& bp = body(o);
  const mesh::Mesh& m = scene_.objects[o].mesh;
  const std::size_t old_n = count_[o], new_n = m.node_count();
  if (bp.objects.size() != 1 || new_n < old_n || new_n == 0) {
    rebuild_full(o, displaced);
    return;
  }
  physics::SpringSystem& s = bp.sys;
  // The nodes still moving keep moving: the ids of a one-object body do not change.
  std::vector<std::uint32_t> moving(bp.prop->active_nodes().begin(), bp.prop->active_nodes().end());
  physics::add_nodes(s, new_n - old_n);
  count_[o] = new_n;
  load_[o].ks.resize(new_n, 0.0);  // a cut's new node has no connector
  load_[o].kd.resize(new_n, 0.0);
  if (visit_.size() < new_n) visit_.resize(std::max(new_n, 2 * visit_.size()), 0);
  if (++epoch_ == 0) {
    std::fill(visit_.begin(), visit_.end(), 0u);
    epoch_ = 1;
  }
  // The walk: the seeds and their neighbours (old springs and new edges) always, further out only from a node
  // that differed. queue_ holds (node, depth 0 for a seed).
  queue_.clear();
  scratch_.clear();  // each visit collects its old neighbours here; what to_body() or an earlier rebuild left is not
                     // a neighbour (it would pull every moving node into the walk)
  auto push = [&](std::uint32_t v, std::uint32_t seed) {
    if (v >= new_n || visit_[v] == epoch_) return;
    visit_[v] = epoch_;
    queue_.push_back(v);
    queue_.push_back(seed);
  };
  for (const std::uint32_t v : displaced) push(v, 1);
  for (const mesh::Index v : seeds) push(v, 1);
  for (std::size_t v = old_n; v < new_n; ++v) push(static_cast<std::uint32_t>(v), 1);
  TopologyChange& ch = change_[o];
  ch.everything = false;
  ch.nodes.clear();
  try {
    for (std::size_t q = 0; q < queue_.size(); q += 2) {
      const std::uint32_t v = queue_[q];
      const bool seed = queue_[q + 1] != 0;
      // Old neighbours first (the springs sync_node may retire), then the mesh's.
      for (std::uint32_t k = s.adj_begin[v]; k < s.adj_end[v]; ++k) {
        const std::uint32_t w = s.adj_node[k];
        if (visit_[w] != epoch_) scratch_.push_back(w);
      }
      const bool diff = sync_node(bp, m, v);
      if (diff || seed) ch.nodes.push_back(v);
      if (diff || seed) {
        for (const std::uint32_t w : scratch_) push(w, 0);
        mesh::for_each_outgoing(m, v, [&](mesh::Index h) { push(mesh::terminal_node(m, h), 0); });
      }
      scratch_.clear();
      if (!(m.mass[v] > 0) || !std::isfinite(m.mass[v])) {
        throw physics::PhysicsError("node " + std::to_string(v) + " mass = " + std::to_string(m.mass[v]) +
                                    ": expected a finite mass > 0");
      }
    }
    ch.visited = queue_.size() / 2;
    to_body(o, displaced);
    scratch_.insert(scratch_.end(), moving.begin(), moving.end());
    bp.prop->restart(scratch_, ch.nodes);
  } catch (const std::exception& e) {
    throw SessionError(scene_.file + ": object[" + std::to_string(o) + "] '" + scene_.objects[o].name + "': " + e.what());
  }
}

void MeshPhysics::note_moved(BodyPhysics& bp) {
  if (bp.moved_flag.size() < bp.sys.node_count()) {
    bp.moved_flag.resize(std::max(bp.sys.node_count(), 2 * bp.moved_flag.size()), 0);
  }
  for (const std::uint32_t n : bp.prop->touched_nodes()) {
    if (bp.moved_flag[n] != 0) continue;
    bp.moved_flag[n] = 1;
    bp.moved.push_back(n);
  }
}

void MeshPhysics::sync_mesh(std::size_t o) {
  auto& m = scene_.objects[o].mesh;
  BodyPhysics& bp = body(o);
  const auto& sys = bp.sys;
  const std::size_t n = std::min(m.node_count(), count_[o]);
  const std::size_t base = offset_[o];
  const bool vel = m.velocity.size() == m.node_count();
  // The moved nodes of o copied and dropped from the list; those of the body's other objects kept.
  std::size_t keep = 0;
  for (const std::uint32_t b : bp.moved) {
    if (b < base || b >= base + count_[o]) {
      bp.moved[keep++] = b;
      continue;
    }
    bp.moved_flag[b] = 0;
    const std::size_t i = b - base;
    if (i >= n) continue;
    m.position[i] = sys.position[b];
    if (vel) m.velocity[i] = sys.velocity[b];
  }
  bp.moved.resize(keep);
}

void MeshPhysics::sync_mesh_all(std::size_t o) {
  auto& m = scene_.objects[o].mesh;
  const auto& sys = body(o).sys;
  const std::size_t n = std::min(m.node_count(), count_[o]);
  const std::size_t base = offset_[o];
  for (std::size_t i = 0; i < n; ++i) m.position[i] = sys.position[base + i];
  if (m.velocity.size() == m.node_count()) {
    for (std::size_t i = 0; i < n; ++i) m.velocity[i] = sys.velocity[base + i];
  }
  sync_mesh(o);  // drops o's moved list
}

bool MeshPhysics::stale(std::size_t o) const { return scene_.objects[o].mesh.node_count() != count_[o]; }

}  // namespace hapticsim::app
