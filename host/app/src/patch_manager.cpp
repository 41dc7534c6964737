#include "hapticsim/app/patch_manager.hpp"

#include <algorithm>
#include <iostream>

#include "protocol/node_stream.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;

const char* to_string(DownloadKind k) {
  switch (k) {
    case DownloadKind::kFirst: return "download";
    case DownloadKind::kHandoff: return "handoff";
    case DownloadKind::kAgain: return "again";
    case DownloadKind::kCut: return "cut";
  }
  return "?";
}

PatchManager::PatchManager(mesh::Scene& scene, MeshPhysics& physics, SceneContact& search, BoardLink& link,
                           const Requirements& req, PatchManagerConfig cfg, RunStats& st)
    : scene_(scene), physics_(physics), search_(search), link_(link), req_(req), cfg_(cfg), st_(st) {}

std::size_t PatchManager::shared_with_contact_face(mesh::Index f) const {
  const auto& m = scene_.objects[object_].mesh;
  const auto& c = m.face_nodes[patch_.faces.empty() ? 0 : patch_.faces[0]];
  std::size_t shared = 0;
  for (const auto v : m.face_nodes[f]) shared += (v == c[0] || v == c[1] || v == c[2]) ? 1u : 0u;
  return shared;
}

void PatchManager::request(double t, std::size_t object, mesh::Index face, DownloadKind kind) {
  if (t - last_download_ < cfg_.min_download_interval) {
    if (!wanted_.on) ++st_.downloads_deferred;
    wanted_ = {true, object, face, kind};
    return;
  }
  if (download(object, face, kind)) {
    wanted_.on = false;
    last_download_ = t;
  } else {
    wanted_ = {true, object, face, kind};  // not sent (no room on the link): the next tool sample tries again
  }
}

void PatchManager::on_tool_sample(double t, const mesh::Vec3d& point, const mesh::Vec3d& axis, bool in_contact) {
  if (wanted_.on && t - last_download_ >= cfg_.min_download_interval) request(t, wanted_.object, wanted_.face, wanted_.kind);
  if (!have_) {
    const SceneHit h = search_.find(point, axis, cfg_.reach, cfg_.approach);
    if (h.hit) request(t, h.object, h.face, DownloadKind::kFirst);
  } else if (in_contact) {
    const SceneHit h = search_.find(point, axis, cfg_.handoff_window, cfg_.handoff_window);
    if (h.hit && h.object == object_ && h.face != patch_.faces[0] && shared_with_contact_face(h.face) == 0 &&
        t - last_handoff_ >= cfg_.min_handoff_interval) {
      last_handoff_ = t;
      request(t, h.object, h.face, DownloadKind::kHandoff);
    }
  } else {
    const SceneHit h = search_.find(point, axis, cfg_.reach, cfg_.approach);
    if (h.hit && (h.object != object_ || (h.face != patch_.faces[0] && shared_with_contact_face(h.face) == 0))) {
      request(t, h.object, h.face, DownloadKind::kFirst);
    }
  }
}

void PatchManager::on_leaving_patch(double t, const mesh::Vec3d& point, const mesh::Vec3d& axis) {
  if (!have_) return;
  const SceneHit h = search_.find(point, axis, cfg_.handoff_window, cfg_.handoff_window);
  if (!h.hit || (h.object == object_ && h.face == patch_.faces[0])) return;  // the patch is already around it
  request(t, h.object, h.face, DownloadKind::kHandoff);
}

void PatchManager::on_board_face(std::uint8_t patch_id, std::size_t face) {
  const mesh::Index f = mesh_face(patch_id, face);
  if (f != mesh::kNone) board_face_ = f;
}

mesh::Index PatchManager::mesh_face(std::uint8_t patch_id, std::size_t k) const {
  if (!have_ || patch_id != patch_.msg.patch_id || k >= patch_.faces.size()) return mesh::kNone;
  return patch_.faces[k];
}

bool PatchManager::download(std::size_t object, mesh::Index face, DownloadKind kind) {
  physics_.sync_mesh(object);
  PatchSpec spec;
  spec.patch_id = next_patch_id_;
  spec.features = req_.features;
  const auto& mat = scene_.objects[object].material;
  if (req_.cutting && mat.cut_force_threshold > 0) {
    spec.cut_threshold = mat.cut_force_threshold;
    spec.cut_hysteresis = mat.cut_hysteresis;
    spec.cut_give = mat.cut_give;
  } else spec.features = static_cast<std::uint16_t>(spec.features & ~hp::feature_bits::kCutting);
  spec.spring_power = mat.spring_power;
  spec.return_scale = mat.return_scale;
  if (req_.friction && mat.friction > 0) spec.friction = mat.friction;
  else spec.features = static_cast<std::uint16_t>(spec.features & ~hp::feature_bits::kFriction);
  spec.connector_ks = physics_.connector_load(object).ks;
  spec.connector_kd = physics_.connector_load(object).kd;
  BuiltPatch bp;
  try {
    search_.region(object, face, region_);
    bp = builder_.build(scene_.objects[object].mesh, region_, spec);
  } catch (const std::exception& e) {
    if (last_error_ != e.what()) std::cerr << "hapticsim: patch not sent: " << e.what() << "\n";
    last_error_ = e.what();
    return false;
  }
  if (!link_.send(bp.msg, TransferChannel::kDownload)) {
    const std::string why = "patch download not sent (link down or no transmit room for all its frames); retrying";
    if (last_error_ != why) std::cerr << "hapticsim: " << why << "\n";
    last_error_ = why;
    return false;
  }
  last_error_.clear();
  if (bp.held_level_one + bp.dropped_ring > 0) {
    const std::string note = "patch for face " + std::to_string(face) + " trimmed to the protocol's capacities: " +
                             std::to_string(bp.held_level_one) + " level-one node(s) held, " +
                             std::to_string(bp.dropped_ring) + " ring node(s) dropped (springs folded into home springs)";
    if (last_note_ != note) std::cerr << "hapticsim: " << note << "\n";
    last_note_ = note;
  }
  if (have_) physics_.release(object_);
  patch_ = std::move(bp);
  object_ = object;
  const auto& m = scene_.objects[object].mesh;
  ring_base_.clear();
  for (const auto v : patch_.ring_nodes) ring_base_.push_back(m.position[v]);
  displaced_ids_.assign(patch_.board_nodes.begin(), patch_.board_nodes.end());
  displaced_.resize(displaced_ids_.size());
  const auto pos = physics_.positions(object);
  for (std::size_t k = 0; k < displaced_ids_.size(); ++k) displaced_[k] = pos[displaced_ids_[k]];
  have_ = true;
  board_face_ = patch_.faces.empty() ? mesh::kNone : patch_.faces[0];
  ++st_.downloads;
  if (kind == DownloadKind::kHandoff) ++st_.handoffs;
  if (kind == DownloadKind::kCut) ++st_.cut_downloads;
  link_.patch_sent();
  if (hook_) hook_(kind, next_patch_id_);
  next_patch_id_ = static_cast<std::uint8_t>(next_patch_id_ == 255 ? 1 : next_patch_id_ + 1);
  return true;
}

void PatchManager::forget() {
  have_ = false;
  wanted_.on = false;  // a wish about the old topology
}

void PatchManager::resend() {
  if (!have_) return;
  const auto face = patch_.faces[0];
  have_ = false;
  (void)download(object_, face, DownloadKind::kAgain);
}

bool PatchManager::on_patch_state(const hp::PatchState& ps) {
  if (!have_ || ps.patch_id != patch_.msg.patch_id) return false;  // stale: a patch before the hand-off
  const std::size_t n = patch_.board_nodes.size();
  for (std::size_t i = 0; i < ps.count; ++i) {
    const std::size_t k = ps.first_node + i;
    if (k >= n) {
      ++st_.decode_errors;
      return false;
    }
    const auto d = hp::unpack_node_delta(ps.nodes[i], ps.scale);
    const auto& home = patch_.homes[k];  // as sent: the board's displacements are relative to it
    displaced_[k] = {home.x + static_cast<double>(d[0]), home.y + static_cast<double>(d[1]),
                     home.z + static_cast<double>(d[2])};
    st_.peak_patch_displacement_m = std::max(st_.peak_patch_displacement_m, core::norm(displaced_[k] - home));
  }
  // One update ends with the slice that holds the last node (slices arrive in order).
  return ps.first_node + ps.count >= n;
}

bool PatchManager::maybe_send_ring(double t) {
  if (!have_ || t - last_ring_sent_ < 1.0 / cfg_.ring_rate) return false;
  last_ring_sent_ = t;
  const auto pos = physics_.positions(object_);
  const std::size_t r = patch_.ring_nodes.size();
  std::array<std::array<float, 3>, 19> d{};
  for (std::size_t first = 0; first < r; first += d.size()) {
    const std::size_t cnt = std::min<std::size_t>(d.size(), r - first);
    for (std::size_t i = 0; i < cnt; ++i) {
      const auto& p = pos[patch_.ring_nodes[first + i]];
      const auto& b = ring_base_[first + i];
      d[i] = {static_cast<float>(p.x - b.x), static_cast<float>(p.y - b.y), static_cast<float>(p.z - b.z)};
    }
    hp::RingUpdate u{};
    u.patch_id = patch_.msg.patch_id;
    u.seq = ring_seq_;
    u.first_node = static_cast<std::uint8_t>(first);
    u.count = static_cast<std::uint8_t>(cnt);
    u.scale = hp::pack_node_deltas(std::span<const std::array<float, 3>>(d.data(), cnt),
                                   std::span<hp::NodeDelta>(u.nodes.data(), cnt));
    if (!link_.send(u)) return false;
  }
  ++ring_seq_;
  ++st_.ring_updates;
  return true;
}

}  // namespace hapticsim::app
