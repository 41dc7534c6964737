#include "hapticsim/contact/contact_world.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "core/face_tracking.hpp"

namespace hapticsim::contact {

std::vector<std::int32_t> ToolPointSession::constrained_nodes() const {
  std::vector<std::int32_t> r;
  for (int k = 0; k < st_.held_count; ++k) r.push_back(patch_->node_id[st_.held[k]]);
  return r;
}

ContactWorld::ContactWorld(SpringMesh& mesh, const std::string& source, double cell_size) : mesh_(mesh) {
  validate_spring_mesh(mesh_, source);
  search_.build(mesh_.current(), cell_size, source);
  region_finder_.build(mesh_.position.size(), mesh_.edges);
  init_common(source);
}

ContactWorld::ContactWorld(SpringMesh& mesh, const mesh::Mesh& topology, const std::string& source, double cell_size)
    : mesh_(mesh) {
  validate_spring_mesh(mesh_, source);
  if (topology.edge_count() != mesh_.edges.size()) {
    throw std::invalid_argument(source + ": topology has " + std::to_string(topology.edge_count()) +
                                " edges: expected the spring mesh's " + std::to_string(mesh_.edges.size()) +
                                " (build the spring mesh with spring_mesh_from)");
  }
  for (std::size_t e = 0; e < mesh_.edges.size(); ++e) {
    const auto a = static_cast<std::int32_t>(topology.hs_origin[2 * e]);
    const auto b = static_cast<std::int32_t>(topology.hs_origin[2 * e + 1]);
    if (mesh_.edges[e][0] != a || mesh_.edges[e][1] != b) {
      throw std::invalid_argument(source + ": edges[" + std::to_string(e) + "] = (" + std::to_string(mesh_.edges[e][0]) +
                                  ", " + std::to_string(mesh_.edges[e][1]) + "): expected the topology's edge (" +
                                  std::to_string(a) + ", " + std::to_string(b) + ")");
    }
  }
  search_.build(mesh_.current(), topology, cell_size, source);
  region_finder_.build(topology);
  init_common(source);
}

void ContactWorld::init_common(const std::string&) {
  const std::size_t n = mesh_.position.size();
  local_.assign(n, -1);
  held_by_.assign(n, 0);
}

void ContactWorld::hold(std::int32_t g) {
  if (held_by_[static_cast<std::size_t>(g)]++ == 0) held_list_.push_back(g);
}

void ContactWorld::unhold(std::int32_t g) {
  if (--held_by_[static_cast<std::size_t>(g)] == 0) {
    const auto it = std::find(held_list_.begin(), held_list_.end(), g);
    if (it != held_list_.end()) {
      *it = held_list_.back();
      held_list_.pop_back();
    }
  }
}

void ContactWorld::notify(PropagateEvent ev, std::span<const std::int32_t> nodes) {
  if (propagate_ev_) {
    propagate_ev_(ev, nodes, mesh_);
  } else if (propagate_) {
    propagate_(nodes, mesh_);
  }
}

int ContactWorld::build_patch(std::int32_t f, RegionPatch& p) {
  for (const std::int32_t g : scratch_) local_[static_cast<std::size_t>(g)] = -1;
  scratch_.clear();
  p.clear();
  region_finder_.select(f, mesh_.triangles, search_.adjacency(), region_);
  auto add = [&](std::int32_t g, bool fixed) {
    core::NodeInit<double> ni;
    ni.position = mesh_.position[static_cast<std::size_t>(g)];
    ni.home = mesh_.home[static_cast<std::size_t>(g)];
    ni.mass = mesh_.mass[static_cast<std::size_t>(g)];
    ni.home_spring = mesh_.home_spring[static_cast<std::size_t>(g)];
    ni.fixed = fixed;
    ni.id = g;
    int idx = -1;
    const core::Status s = p.add_node(ni, &idx);
    if (!s.ok()) {
      throw std::length_error("contact patch around face " + std::to_string(f) + ": node " + std::to_string(g) + ": " +
                              core::to_string(s.code) + " (" + core::to_string(s.field) + "), capacity " +
                              std::to_string(RegionPatch::kMaxNodes));
    }
    local_[static_cast<std::size_t>(g)] = idx;
    scratch_.push_back(g);
  };
  for (const std::int32_t g : region_.simulated) add(g, false);
  for (const std::int32_t g : region_.ring) add(g, true);
  for (const RegionSpring& sp : region_.springs) {
    const Params& fw = mesh_.edge_params[static_cast<std::size_t>(sp.edge)];
    const Params& rt = mesh_.edge_return.empty() ? fw : mesh_.edge_return[static_cast<std::size_t>(sp.edge)];
    const core::Status s =
        p.add_spring(local_[static_cast<std::size_t>(sp.a)], local_[static_cast<std::size_t>(sp.b)], fw, rt);
    if (!s.ok()) {
      throw std::length_error("contact patch around face " + std::to_string(f) + ": spring " + std::to_string(sp.edge) +
                              ": " + core::to_string(s.code) + ", capacity " + std::to_string(RegionPatch::kMaxSprings));
    }
  }
  int local_face = -1;
  for (const std::int32_t g : region_.faces) {
    const Triangle& t = mesh_.triangles[static_cast<std::size_t>(g)];
    const double mu = mesh_.face_friction.empty() ? 0.0 : mesh_.face_friction[static_cast<std::size_t>(g)];
    const core::Status s = p.add_face(local_[static_cast<std::size_t>(t[0])], local_[static_cast<std::size_t>(t[1])],
                                      local_[static_cast<std::size_t>(t[2])], mu, g);
    if (!s.ok()) {
      throw std::length_error("contact patch around face " + std::to_string(f) + ": face " + std::to_string(g) + ": " +
                              core::to_string(s.code) + ", capacity " + std::to_string(RegionPatch::kMaxFaces));
    }
    if (g == f) local_face = p.face_count - 1;
  }
  p.finalize();
  return local_face;
}

void ContactWorld::write_back(const RegionPatch& p) {
  for (int i = 0; i < p.node_count; ++i) {
    if (!p.fixed[i]) mesh_.position[static_cast<std::size_t>(p.node_id[i])] = p.pos[i];
  }
}

void ContactWorld::release(ToolPointSession& s, PointResult& r) {
  RegionPatch& p = *s.patch_;
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i]) continue;
    if (core::norm(p.pos[i] - p.home[i]) > s.prm_.release_eps) r.released.push_back(p.node_id[i]);
  }
  s.st_.release();
  for (const std::int32_t g : s.held_global_) unhold(g);
  s.held_global_.clear();
  s.in_contact_ = false;
  s.face_ = -1;
  s.local_face_ = -1;
  r.ended = true;
  if (!r.released.empty()) notify(PropagateEvent::kReleased, r.released);  // method 300 takes over ([0106])
}

PointResult ContactWorld::tick(ToolPointSession& s, const Vec3& tool_point, const Vec3& axis_in, double dt,
                               bool cutting_tool, double cut_threshold) {
  PointResult r;
  const double an = core::norm(axis_in);
  if (!core::is_finite(tool_point) || !core::is_finite(axis_in) || !(an > 0)) {
    r.out.status = {core::StatusCode::kBadValue, core::is_finite(tool_point) ? core::Field::kToolAxis : core::Field::kToolPoint, -1};
    return r;
  }
  const Vec3 axis = axis_in / an;
  s.motion_.update(tool_point, dt);
  const bool on_current = s.prm_.technique.technique == core::Technique::kPushFace;
  RegionPatch& p = *s.patch_;

  if (!s.in_contact_) {  // blocks 520-530
    core::MotionBoxParams<double> bp = s.prm_.box;
    if (!(bp.base_half_extent > 0)) bp.base_half_extent = std::max(search_.longest_edge(), 1e-6);
    const Aabb box = core::motion_box(tool_point, s.motion_.velocity, bp);
    const ContactHit hit = search_.find(mesh_.current(), box, tool_point, axis, s.prm_.reach);
    if (!hit.hit) return r;
    s.local_face_ = build_patch(hit.face, p);
    s.ring_.assign(p.fixed, p.fixed + p.node_count);
    s.st_.release();
    s.in_contact_ = true;
    s.face_ = hit.face;
    r.started = true;
  } else {
    // Sync: the physics (or another tool) may have moved nodes, the ring included.
    for (int i = 0; i < p.node_count; ++i) p.pos[i] = mesh_.position[static_cast<std::size_t>(p.node_id[i])];
  }
  // Nodes held by other sessions are fixed here (this session's own held nodes are in held_global_).
  for (const std::int32_t g : s.held_global_) unhold(g);
  s.held_global_.clear();
  auto apply_fixed = [&] {
    for (int i = 0; i < p.node_count; ++i) {
      const auto g = static_cast<std::size_t>(p.node_id[i]);
      p.fixed[i] = s.ring_[static_cast<std::size_t>(i)] || held_by_[g] > 0 || (!mesh_.pinned.empty() && mesh_.pinned[g] != 0);
    }
  };
  apply_fixed();

  // Block 540 in the patch (home positions decide whether contact continues, [0108]).
  core::ContactTrack<double> tr = core::track_contact(p, s.local_face_, tool_point, axis, on_current, s.prm_.reach);
  if (!tr.in_contact && r.started) {
    // The tool point is inside the deformed mesh but not below its home surface (another tool
    // pushed this region down): use the face method 500 found.
    const ContactHit hit = test_face(mesh_.current(), s.face_, tool_point, axis, s.prm_.reach);
    tr.in_contact = hit.hit;
    tr.face = s.local_face_;
    for (int k = 0; k < 3; ++k) tr.bary[k] = hit.bary[k];
    tr.point = hit.point;
  }
  if (!tr.in_contact) {
    write_back(p);
    release(s, r);
    return r;
  }
  if (tr.face != s.local_face_) {
    // Face change ([0107]): centre a new patch on the new face (it frees the old constrained nodes).
    const std::int32_t g = p.face_id[tr.face];
    // [0107]: "a change in current contact face is not necessarily accompanied by a change in the
    // current contact node". Remember the constrained nodes by global id and carry them into the
    // re-centred patch, so method 600's block 610 can keep them (the sticky node stays stuck unless
    // [0104] re-selection picks another); dropping them here made the sticky node jump at every
    // face change.
    int held_g[3] = {-1, -1, -1};
    const int held_n = s.st_.held_count;
    Vec3 held_t[3]{};
    for (int k = 0; k < held_n; ++k) {
      held_g[k] = p.node_id[s.st_.held[k]];
      held_t[k] = s.st_.target[k];
    }
    write_back(p);
    s.local_face_ = build_patch(g, p);
    s.ring_.assign(p.fixed, p.fixed + p.node_count);
    apply_fixed();
    s.face_ = g;
    s.st_.release();
    bool keep = held_n > 0;
    int held_l[3] = {-1, -1, -1};
    for (int k = 0; k < held_n && keep; ++k) {
      held_l[k] = local_[static_cast<std::size_t>(held_g[k])];
      keep = held_l[k] >= 0 && !p.fixed[held_l[k]];
    }
    if (keep) {
      for (int k = 0; k < held_n; ++k) {
        s.st_.held[k] = held_l[k];
        s.st_.held_mask[held_l[k]] = true;
        s.st_.target[k] = held_t[k];
      }
      s.st_.held_count = held_n;
      core::compute_levels(p, s.st_.held_mask, s.st_.level);
      s.st_.order_count = core::compute_order(p, s.st_.held_mask, s.st_.level, s.st_.order, s.st_.level_end, &s.st_.max_level);
      s.st_.frontier = s.st_.max_level;  // the old patch had propagated already
    }
    tr = core::track_contact(p, s.local_face_, tool_point, axis, on_current, s.prm_.reach);
    if (!tr.in_contact) {
      release(s, r);
      return r;
    }
    s.local_face_ = tr.face;
    s.face_ = p.face_id[tr.face];
  }

  core::ContactInput<double> in;
  in.face = s.local_face_;
  for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
  in.tool_point = tool_point;
  in.tool_velocity = s.motion_.velocity;
  in.cutting_tool = cutting_tool;
  in.cut_threshold = cut_threshold;
  r.out = core::method600(p, s.st_, in, s.prm_.technique);
  write_back(p);
  for (int k = 0; k < s.st_.held_count; ++k) {
    const std::int32_t g = p.node_id[s.st_.held[k]];
    mesh_.position[static_cast<std::size_t>(g)] = p.pos[s.st_.held[k]];  // even if another session fixed it
    s.held_global_.push_back(g);
    hold(g);
  }
  r.in_contact = true;
  r.face = s.face_;
  r.intersection = tr.point;
  if (propagate_ || propagate_ev_) {
    std::vector<std::int32_t>& moved = r.released;  // reuse the vector, cleared below
    for (int i = 0; i < p.node_count; ++i)
      if (!p.fixed[i]) moved.push_back(p.node_id[i]);
    notify(PropagateEvent::kInContact, moved);
    moved.clear();
  }
  return r;
}

}  // namespace hapticsim::contact
