#include "hapticsim/app/force_error_meter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/closest_point.hpp"
#include "core/haptic_force.hpp"
#include "core/line_triangle.hpp"
#include "hapticsim/app/session_error.hpp"
#include "hapticsim/physics/forces.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;

namespace {

// What the core's block 610 reads of a patch: its home positions.
struct HomeView {
  using Scalar = double;
  const mesh::Vec3d* home;
};

double magnitude(const std::array<double, 3>& f) { return std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]); }

}  // namespace

ForceErrorMeter::ForceErrorMeter(mesh::Scene& scene, const Requirements& req, const physics::PropagationConfig& physics,
                                 const std::string& force_log, RunStats& st)
    : scene_(scene), req_(req), st_(st), config_(physics) {
  // Converged further than the host's propagation, over the whole mesh: the scene's force threshold and
  // level cap are choices of the host's propagation that the reference measures, not shares.
  config_.groups[0].min_displacement = kMinDisplacement;
  config_.groups[0].min_force = -1.0;
  config_.groups[0].max_level = physics::kNoLevelCap;
  if (req_.contact) ref_ = std::make_unique<MeshPhysics>(scene_, config_);
  if (!force_log.empty()) {
    log_.open(force_log);
    if (!log_) throw SessionError("--force-log " + force_log + ": cannot write the file");
    log_ << "t_s,tick,patch_id,face,board_fx,board_fy,board_fz,board_fn,ref_fx,ref_fy,ref_fz,ref_fn,event,"
            "tool_x,tool_y,tool_z\n";
  }
}

void ForceErrorMeter::rebuild(std::size_t o, std::span<const mesh::Index> changed) {
  if (ref_ && o < ref_->object_count()) ref_->rebuild(o, {}, changed);
  ref_held_ = {};
  event_ = "cut";
}

void ForceErrorMeter::rebuild_full(std::size_t o) {
  if (ref_ && o < ref_->object_count()) ref_->rebuild_full(o, {});
  ref_held_ = {};
  event_ = "cut";
}

void ForceErrorMeter::on_download(DownloadKind kind, std::uint8_t patch_id) {
  pending_ = false;
  event_ = to_string(kind);
  if (kind == DownloadKind::kHandoff) {
    handoff_pending_ = true;
    handoff_running_ = false;
    handoff_patch_ = patch_id;
    force_before_ = magnitude(last_force_);
  }
}

void ForceErrorMeter::on_face_changed() {
  if (event_[0] == '\0') event_ = "face";
}

void ForceErrorMeter::on_patch_state_of(std::uint8_t patch_id) {
  if (handoff_pending_ && patch_id == handoff_patch_) handoff_running_ = true;
}

void ForceErrorMeter::on_force(const hp::ForceReport& fr, bool have_patch, const mesh::Vec3d& tool_point) {
  ++st_.force_reports;
  for (std::size_t i = 0; i < 3; ++i) last_force_[i] = fr.force[i];
  st_.peak_normal_n = std::max(st_.peak_normal_n, static_cast<double>(fr.normal));
  if (handoff_pending_ && handoff_running_) {
    st_.handoff_step_n.add(std::abs(magnitude(last_force_) - force_before_));
    handoff_pending_ = handoff_running_ = false;
  }
  if (have_patch && (fr.flags & hp::tool_flags::kInContact) != 0) {
    if (pending_) ++st_.force_unaligned;
    pending_ = true;
    pending_tick_ = fr.tick;
    pending_flags_ = fr.flags;
    pending_limited_ = false;
    for (std::size_t i = 0; i < 3; ++i) pending_limited_ |= std::abs(fr.force[i] - fr.requested[i]) > 2e-3f;  // 2 LSB
    pending_fn_ = fr.normal;
    pending_f_ = last_force_;
    pending_point_ = tool_point;
  }
}

ForceErrorMeter::Held ForceErrorMeter::held_set(const mesh::Mesh& m, mesh::Index face, const mesh::Vec3d& tool_point,
                                                const mesh::Vec3d& tool_axis) const {
  Held h;
  if (face == mesh::kNone || face >= m.face_count()) return h;
  const double len = core::norm(tool_axis);
  if (!(len > 0)) return h;
  const auto& f = m.face_nodes[face];
  // The board tracks the tool line on home positions ([0108]); leaving the patch it renders at the face's point
  // nearest the tool (core BoardTick).
  const auto hit = core::intersect_line_triangle(tool_point, tool_axis * (-1.0 / len), m.home[f[0]], m.home[f[1]],
                                                 m.home[f[2]], -1.0, 1.0, core::FaceSide::kEither);
  double b[3] = {1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0};
  if (hit.hit) {
    for (int k = 0; k < 3; ++k) b[k] = std::max(hit.bary[k], 0.0);
  } else {
    core::closest_point_weights(tool_point, m.home[f[0]], m.home[f[1]], m.home[f[2]], b);
  }
  if (req_.technique == core::Technique::kStickyNode) {
    const int fn[3] = {static_cast<int>(f[0]), static_cast<int>(f[1]), static_cast<int>(f[2])};
    const int current = ref_held_.count == 1 ? static_cast<int>(ref_held_.node[0]) : -1;
    h.node[0] = static_cast<std::uint32_t>(core::detail::select_sticky(HomeView{m.home.data()}, fn, b, current, 0.0));
    h.bary = {1.0, 0.0, 0.0};
    h.count = 1;
    return h;
  }
  for (std::size_t k = 0; k < 3; ++k) {
    h.node[k] = f[k];
    h.bary[k] = b[k];
  }
  h.count = 3;
  return h;
}

void ForceErrorMeter::step(std::uint16_t tick, double t, const PatchManager& patches,
                           std::span<const mesh::Vec3d> positions, const mesh::Vec3d& tool_point,
                           const mesh::Vec3d& tool_axis, bool tool_in_contact) {
  const std::size_t o = patches.object();
  if (!ref_ || o >= ref_->object_count()) return;
  auto& ref = ref_->body(o);
  const std::uint32_t base = ref_->offset(o);  // o's node i is node base + i of its body
  if (!tool_in_contact) {
    if (!ref.prop->held_nodes().empty()) ref.prop->release();
    (void)ref.prop->step();
    ref_held_ = {};
    pending_ = false;
    return;
  }
  const auto& m = scene_.objects[o].mesh;
  Held h = held_set(m, patches.board_face(), tool_point, tool_axis);
  if (req_.technique == core::Technique::kPushFace) {
    // Push face: a ring corner is not moved by the board and carries no share of the tool force (block 650).
    for (int k = 0; k < h.count; ++k) {
      const auto& ring = patches.patch().ring_nodes;
      if (std::find(ring.begin(), ring.end(), h.node[static_cast<std::size_t>(k)]) != ring.end()) {
        h.bary[static_cast<std::size_t>(k)] = 0.0;
      }
    }
  }
  std::array<mesh::Vec3d, 3> at{};
  std::array<std::uint32_t, 3> held{};
  for (int k = 0; k < h.count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    at[kk] = positions[h.node[kk]];
    held[kk] = base + h.node[kk];
  }
  ref.prop->displace(std::span<const std::uint32_t>(held.data(), static_cast<std::size_t>(h.count)),
                     std::span<const mesh::Vec3d>(at.data(), static_cast<std::size_t>(h.count)));
  // When the held set changes (a face change or a re-selection) the board's patch has already settled around
  // the new nodes, while one reference step per tick would leave the reference in transient: settle it first,
  // bounded so that a measurement never stalls the host.
  const bool changed = h.count != ref_held_.count ||
                       !std::equal(h.node.begin(), h.node.begin() + h.count, ref_held_.node.begin());
  ref_held_ = h;
  int settle = changed ? kSettleSteps : 1;
  while (settle-- > 0 && ref.prop->step()) {
  }
  if (!pending_) return;
  // The board sends its force report and a patch state on the same tick, or (a board whose loop runs faster
  // than its streams) on ticks a little apart: the first complete state at or after the report's tick, within
  // kAlignTicks, is its state.
  const auto lag = static_cast<std::uint16_t>(tick - pending_tick_);
  if (lag >= 0x8000) return;  // a state from before the report: wait for the next one
  if (lag > kAlignTicks) {
    pending_ = false;
    ++st_.force_unaligned;
    return;
  }
  pending_ = false;
  if ((pending_flags_ & (hp::tool_flags::kCutting | hp::tool_flags::kSaturated)) != 0 || pending_limited_ ||
      h.count == 0) {
    ++st_.force_skipped;
    return;
  }
  // Block 650 on the reference: the held nodes' elastic forces combined as the board combines them.
  mesh::Vec3d f[3];
  for (int k = 0; k < h.count; ++k) f[k] = physics::elastic_node_force(ref.sys, held[static_cast<std::size_t>(k)]);
  const mesh::Vec3d net = core::combine_forces(f, h.bary.data(), h.count, core::default_combine(req_.technique));
  const auto& fn = m.face_nodes[patches.board_face()];
  mesh::Vec3d nrm = core::unit_face_normal(m.home[fn[0]], m.home[fn[1]], m.home[fn[2]]);
  if (core::dot(nrm, tool_axis) < 0) nrm = nrm * -1.0;  // outward, towards the handle, as the board takes it
  const double ref_n = core::dot(net, nrm);
  // A board that renders the normal component along the face normal is compared with the reference's normal
  // component; one that sends the whole net force, with the whole reference force. With friction on the patch
  // the tangential part is the board's friction on its own tool velocity, which the reference has no way to
  // know: the reference takes it from the board, and the comparison is of the normal parts (the fidelity
  // truth, which integrates the tool's path, covers friction).
  const mesh::Vec3d board{pending_f_[0], pending_f_[1], pending_f_[2]};
  const bool friction = (patches.patch().msg.features & hp::feature_bits::kFriction) != 0 && patches.patch().msg.friction > 0;
  const mesh::Vec3d tangential = board - nrm * pending_fn_;
  const bool normal_only = core::norm(tangential) < 2e-3;  // 2 LSB of the force fields
  const mesh::Vec3d r = friction ? nrm * ref_n + tangential : normal_only ? nrm * ref_n : net;
  st_.force_err_n.add(core::norm(r - board));
  st_.force_ref_n.add(core::norm(r));
  st_.force_board_n.add(core::norm(board));
  st_.force_normal_err_n.add(std::abs(ref_n - pending_fn_));
  if (log_.is_open()) {
    char buf[400];
    std::snprintf(buf, sizeof buf, "%.6f,%u,%u,%u,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.7f,%.7f,%.7f\n", t,
                  static_cast<unsigned>(pending_tick_), static_cast<unsigned>(patches.patch_id()),
                  static_cast<unsigned>(patches.board_face()), board.x, board.y, board.z, pending_fn_, r.x, r.y, r.z,
                  ref_n, event_, pending_point_.x, pending_point_.y, pending_point_.z);
    log_ << buf;
    event_ = "";
  }
}

}  // namespace hapticsim::app
