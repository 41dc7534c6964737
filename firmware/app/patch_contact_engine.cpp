#include "app/patch_contact_engine.hpp"

#include <cmath>

namespace hapticsim::fw {
namespace {

using V = core::Vec3<float>;

// The core's events are the bus's contact_event kinds, bit for bit: the engine passes them on as they are.
static_assert(+kEventContactMade == +core::kTickContactMade && +kEventFaceChanged == +core::kTickFaceChanged &&
                  +kEventLeavingPatch == +core::kTickLeavingPatch && +kEventContactLost == +core::kTickContactLost,
              "contact event bits");

}  // namespace

PatchContactEngine::PatchT& PatchContactEngine::begin_load() {
  // A published patch no tick has taken yet is superseded by this download: take it now (the caller runs
  // between ticks, with the tick masked), so the store's back buffer is free again.
  if (b_.store.pending()) swap_in();
  // Generation 0 means "none" to the store.
  generation_ = generation_ == 0xFFFFFFFFu ? 1u : generation_ + 1u;
  (void)b_.store.begin(generation_);
  return b_.store.back();
}

void PatchContactEngine::abandon_load() { b_.store.abandon(); }

core::Status PatchContactEngine::commit(const PatchMeta& m) {
  PatchT& p = b_.store.back();
  if (m.board_nodes < 1 || m.ring_nodes < 0 || m.ring_nodes > kPatchMaxRing ||
      m.board_nodes + m.ring_nodes != p.node_count) {
    b_.store.abandon();
    return {core::StatusCode::kBadValue, core::Field::kPatch, -1};
  }
  if (m.contact_face < 0 || m.contact_face >= p.face_count) {
    b_.store.abandon();
    return {core::StatusCode::kBadIndex, core::Field::kFaceNodes, m.contact_face};
  }
  const core::Status s = b_.store.publish();
  if (!s.ok()) return s;
  for (int k = 0; k < m.ring_nodes; ++k) b_.ring_home[1][k] = p.pos[m.board_nodes + k];
  meta_[1] = m;
  return s;
}

void PatchContactEngine::clear() {
  if (b_.store.pending()) swap_in();
  active_ = false;
  tick_.reset();
  reset_velocity();
}

bool PatchContactEngine::set_ring(int first, int count, const float (*delta)[3]) {
  if (!active_) return false;
  const PatchMeta& m = meta_[0];
  if (first < 0 || count < 0 || first + count > m.ring_nodes) return false;
  PatchT& p = b_.store.active();
  for (int k = 0; k < count; ++k) {
    const V d{delta[k][0], delta[k][1], delta[k][2]};
    p.pos[m.board_nodes + first + k] = b_.ring_home[0][first + k] + d;
  }
  return true;
}

void PatchContactEngine::set_technique(core::Technique t) {
  core::TechniqueParams<float> prm = tick_.params();
  prm.technique = t;
  prm.combine = core::default_combine(t);
  (void)tick_.set_params(prm, kReachM);  // refused parameters render no force (BoardTick)
  params_changed();
}

bool PatchContactEngine::set_force_rendering(core::ForceRendering r) {
  if (static_cast<unsigned>(r) > static_cast<unsigned>(core::ForceRendering::kVector)) return false;
  core::TechniqueParams<float> prm = tick_.params();
  prm.rendering = r;
  (void)tick_.set_params(prm, kReachM);  // refused parameters render no force (BoardTick)
  return true;
}

void PatchContactEngine::params_changed() {
  // The velocity filter's per-tick weights for this tick period (exp once here, not per tick).
  const float dt = tick_.params().dt;
  velocity_keep_ = dt > 0.0f ? std::exp(-dt / kVelocityTauS) : 0.0f;
  velocity_gain_ = dt > 0.0f ? (1.0f - velocity_keep_) / dt : 0.0f;
}

void PatchContactEngine::retime(float dt) {
  (void)tick_.set_dt(dt);
  params_changed();
}

void PatchContactEngine::swap_in() {
  // The store maps the contact state by host ids; a tool in contact continues on the face the host built the new
  // patch around.
  // Positions are relative to each patch's origin: a carried node moves by the difference into the new frame.
  (void)tick_.take_pending(b_.store, meta_[1].contact_face, meta_[0].origin - meta_[1].origin);
  patch_ = &b_.store.active();
  meta_[0] = meta_[1];
  const core::FeedbackSource fb =
      meta_[0].return_feedback ? core::FeedbackSource::kReturnHalfSprings : core::FeedbackSource::kNetSpringForce;
  if (tick_.params().feedback != fb) {
    core::TechniqueParams<float> prm = tick_.params();
    prm.feedback = fb;
    (void)tick_.set_params(prm, kReachM);  // refused parameters render no force (BoardTick)
  }
  bool friction = false;
  for (int f = 0; f < patch_->face_count; ++f) friction = friction || patch_->face_friction[f] > 0.0f;
  if (!friction || !friction_patch_) reset_velocity();
  friction_patch_ = friction;
  for (int k = 0; k < meta_[0].ring_nodes; ++k) b_.ring_home[0][k] = b_.ring_home[1][k];
  active_ = true;
}

V PatchContactEngine::displacement(int i) const {
  if (!active_ || i < 0 || i >= meta_[0].board_nodes) return V{};
  const PatchT& p = b_.store.active();
  return p.pos[i] - p.home[i];
}

ContactResult PatchContactEngine::step(const ToolState& tool, float dt) {
  if (b_.store.pending()) swap_in();
  if (!active_) {
    reset_velocity();  // no estimate across ticks the engine did not follow
    return no_contact();
  }
  // No usable tool pose (no sample yet, a broken sensor): nothing touches, the contact state stays.
  if (!core::usable_tool_pose(tool.point, tool.axis)) {
    reset_velocity();
    return no_contact();
  }
  // The parameters are validated when they change (the tick period is the only one that can change here), not
  // every tick.
  if (!(dt == tick_.params().dt)) retime(dt);
  core::ContactInput<float>& in = tick_.input();
  if constexpr (kBoardFeatures.friction) {
    // Block 650's friction needs the tool velocity ([0130]): the tool point's difference per tick, low-passed
    // (time constant kVelocityTauS) so that poses arriving slower than the tick (QEMU's 1 kHz samples) or an
    // encoder count do not make the friction force chatter. The workspace frame: a new patch origin is no motion.
    // Only on a patch with a friction coefficient (none: no friction to render); the estimate starts afresh when
    // such a patch follows one without, and after a jump of more than kVelocityJumpM in one tick (10 m/s: not a
    // hand's motion but ticks the engine did not see, such as a fault, whose displacement is no velocity).
    if (friction_patch_) {
      const V moved = tool.point - last_point_;
      if (velocity_primed_ && core::norm_squared(moved) <= kVelocityJumpM * kVelocityJumpM) {
        in.tool_velocity = in.tool_velocity * velocity_keep_ + moved * velocity_gain_;
      } else {
        in.tool_velocity = V{};
      }
      last_point_ = tool.point;
      velocity_primed_ = true;
    }
  }
  const PatchMeta& m = meta_[0];
  in.tool_point = tool.point - m.origin;
  // Every member given: a ContactResult built member by member after its default construction is zero-filled
  // first.
  return tick_.tick(*patch_, tool.axis, [&](const core::TickResult<float>& r) {
    return ContactResult{r.force * stiffness_gain_, r.in_contact, r.normal * stiffness_gain_, r.events, r.face,
                         m.cut_threshold_n, in.tool_point, m.cut_release, m.cut_keep};
  });
}

}  // namespace hapticsim::fw
