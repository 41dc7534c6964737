#include "app/patch_contact_engine.hpp"

#include <cmath>

#include "app/features.hpp"
#include "app/finite_guard.hpp"
#include "core/features.hpp"
#include "core/contact_technique.hpp"

namespace hapticsim::fw {
namespace {

using V = core::Vec3<float>;

// The core is compiled with exactly the image's feature switches (a switched-off technique costs no code), and
// the capabilities the board reports are the same bits.
constexpr core::FeatureSet kBoardFeatures{kFeatureCutting, kFeaturePushFace, kFeatureShrinkFace, kFeatureFriction,
                                          kFeatureSecondTool};
static_assert(core::capability_bits(kBoardFeatures) == kCapabilities, "reported capabilities = compiled features");

// Outward normal of face f on home positions (counter-clockwise seen from outside).
V home_normal(const PatchContactEngine::PatchT& p, int f) {
  const V& a = p.home[p.face_node[f][0]];
  const V n = core::cross(p.home[p.face_node[f][1]] - a, p.home[p.face_node[f][2]] - a);
  const float len = core::norm(n);
  return len > 0.0f ? n / len : V{};
}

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
  state_.release();
  home_cache_.reset();
  in_contact_ = leaving_ = false;
  face_ = -1;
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
  prm_.technique = t;
  prm_.combine = core::default_combine(t);
  params_changed();
}

void PatchContactEngine::swap_in() {
  int tracked = face_;
  (void)b_.store.take_pending(state_, tracked);
  patch_ = &b_.store.active();
  meta_[0] = meta_[1];
  bool friction = false;
  for (int f = 0; f < patch_->face_count; ++f) friction = friction || patch_->face_friction[f] > 0.0f;
  if (!friction || !friction_patch_) reset_velocity();
  friction_patch_ = friction;
  for (int k = 0; k < meta_[0].ring_nodes; ++k) b_.ring_home[0][k] = b_.ring_home[1][k];
  active_ = true;
  // Without host ids the store cannot map the contact state: the constrained nodes are chosen afresh, on the
  // face the host built the new patch around.
  state_.release();
  home_cache_.reset();
  leaving_ = false;
  if (in_contact_) face_ = meta_[0].contact_face;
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
  // No usable tool pose (no sample yet, a broken sensor): nothing touches. The axis must be a direction and the
  // point finite, or the line test has nothing to test.
  // (Squared: |axis| in (0.5, 2) is |axis|^2 in (0.25, 4), without the square root; NaN fails either way.)
  const float axis_len2 = core::norm_squared(tool.axis);
  if (!(axis_len2 > 0.25f && axis_len2 < 4.0f) || !all_finite(tool.point)) {
    reset_velocity();
    return no_contact();
  }
  // The parameters are validated when they change (the tick period is the only one that can change here;
  // board_params() sets the [0130] first-bullet propagation once), not every tick: method600_validated.
  if (!(dt == prm_.dt)) {
    prm_.dt = dt;
    params_changed();
  }
  if constexpr (kBoardFeatures.friction) {
    // Block 650's friction needs the tool velocity ([0130]): the tool point's difference per tick, low-passed
    // (time constant kVelocityTauS) so that poses arriving slower than the tick (QEMU's 1 kHz samples) or an
    // encoder count do not make the friction force chatter. The workspace frame: a new patch origin is no motion.
    // Only on a patch with a friction coefficient (none: no friction to render); the estimate starts afresh when such a patch follows one without, and after a jump of more than
    // kVelocityJumpM in one tick (10 m/s: not a hand's motion but ticks the engine did not see, such as a fault,
    // whose displacement is no velocity).
    if (friction_patch_) {
      const V moved = tool.point - last_point_;
      if (velocity_primed_ && core::norm_squared(moved) <= kVelocityJumpM * kVelocityJumpM) {
        in_.tool_velocity = in_.tool_velocity * velocity_keep_ + moved * velocity_gain_;
      } else {
        in_.tool_velocity = V{};
      }
      last_point_ = tool.point;
      velocity_primed_ = true;
    }
  }
  PatchT& p = *patch_;
  const PatchMeta& m = meta_[0];
  in_.tool_point = tool.point - m.origin;
  const V& x = in_.tool_point;
  std::uint8_t events = 0;
  // Every result of a tick with a tool pose, each member given: a ContactResult built member by member after its
  // default construction is zero-filled first.
  auto result = [&](const V& force, bool touching, float normal_n) {
    return ContactResult{force, touching, normal_n, events, touching ? face_ : -1, m.cut_threshold_n, x};
  };
  const core::ContactTrack<float> tr =
      core::track_contact(p, in_contact_ ? face_ : m.contact_face, x, tool.axis, on_current_, 1.0f, cache_);

  if (tr.in_contact) {
    if (!in_contact_) {
      events |= kEventContactMade;
    } else if (tr.face != face_) {
      events |= kEventFaceChanged;
    }
    in_contact_ = true;
    leaving_ = false;
    face_ = tr.face;
    for (int k = 0; k < 3; ++k) in_.bary[k] = tr.bary[k];
  } else if (in_contact_) {
    const V n = home_normal(p, face_);
    const float depth = core::dot(n, p.home[p.face_node[face_][0]] - x);
    if (depth > 0.0f) {
      // Under the surface beyond every face we hold: keep rendering on the last face, tell the host once.
      if (!leaving_) events |= kEventLeavingPatch;
      leaving_ = true;
      for (int k = 0; k < 3; ++k) in_.bary[k] = 1.0f / 3.0f;
    } else {
      events |= kEventContactLost;
      in_contact_ = leaving_ = false;
      face_ = -1;
      state_.release();
      return result(V{}, false, 0.0f);
    }
  } else {
    return result(V{}, false, 0.0f);
  }

  if (!prm_ok_) {
    // Parameters the core refuses (a broken tick period): as a failed method-600 tick, no force.
    last_iterations_ = 0;
    return result(V{}, true, 0.0f);
  }
  in_.face = face_;
  if (lean_ && p.law == core::ForceLaw::kHooke) {
    // The boards' configuration: method 600's body under the lean policy (the same result as below).
    core::LeanStickyForce<float> lf;
    if (!core::method600_lean<kBoardFeatures>(p, state_, in_, prm_, lf)) {
      last_iterations_ = 0;
      return result(V{}, true, 0.0f);
    }
    last_iterations_ = 1;
    return result(lf.force * stiffness_gain_, true, lf.normal * stiffness_gain_);
  }
  const core::ContactOutput<float> out = core::method600_validated<kBoardFeatures>(p, state_, in_, prm_);
  last_iterations_ = out.iterations;
  // A failed tick (bad parameters) must not leave a stale force on the hand: the output stage's finite guard
  // faults on NaN, and a zero force is the safe request.
  if (!out.status.ok()) return result(V{}, true, 0.0f);
  return result(out.force * stiffness_gain_, true, out.normal * stiffness_gain_);
}

}  // namespace hapticsim::fw
