// The board's fast-loop tick on its local patch (DESIGN.md "Who does what", "One path"): the one body that the
// boards' engine (fw::PatchContactEngine), the cycle bench, the emulator cross-check replay and the tests run.
// Per tick, after the caller has taken a pending patch (take_pending, at the tick boundary only) and written
// block 605's tool data into input():
//   1. block 540 in the patch ([0108]-[0110], core/face_tracking.hpp): contact continues while the tool point is
//      under the home surface of the current face or a neighbour (interior fast path on the current face with the
//      lean configuration); a first contact is searched from the face the host built the patch around;
//   2. the events the host needs: contact made, face changed ([0107]), leaving the patch, contact lost ([0106]:
//      the constrained nodes are released). Leaving the patch: no face of the patch is under the tool point but
//      the point is still below the last face's home plane, so the tool presses on mesh beyond the patch; the
//      tick keeps rendering on that face and reports it once, and the host answers with the next patch;
//   3. method 600 (core/contact_technique.hpp) on the contact face: the lean sticky-node policy where the
//      parameters are that configuration (lean_sticky_applies, a Hooke patch, no cutting tool), the general
//      validated policy otherwise: two instantiations of the one body, chosen per tick by flags derived when the
//      parameters change;
//   4. the force on the hand (block 655, TechniqueParams::rendering: by default the normal component of the spring
//      force along the contact face's outward home normal, [0095], or the whole vector; plus friction) and, for a
//      cutting tool in a cutting build, the rising edge of the [0112] threshold.
// The caller turns the force into the actuator command (gain, safety stages). No allocation; the cost is method
// 600's plus O(1) for block 540 on the fast path (O(patch faces) near edges).
#pragma once

#include <cstdint>

#include "core/closest_point.hpp"
#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "core/features.hpp"
#include "core/inlining.hpp"
#include "core/patch_store.hpp"

namespace hapticsim::core {

// Contact changes of one tick, as bits (one tick can report several).
enum TickEvent : std::uint8_t {
  kTickContactMade = 1u << 0,
  kTickFaceChanged = 1u << 1,
  kTickLeavingPatch = 1u << 2,  // under the surface beyond every face of the patch: the host sends the next one
  kTickContactLost = 1u << 3,
};

template <typename T>
struct TickResult {
  Vec3<T> force{};          // on the hand (N), before the caller's gain and safety stages; zero unless rendered
  T normal{};               // signed normal component of the spring force (N), > 0 pushes the tool out
  std::uint8_t events = 0;  // TickEvent bits
  bool in_contact = false;  // touching: also while leaving the patch and on a tick method 600 refused
  bool cut = false;         // rising edge: the normal force passed the cutting threshold ([0112])
  int face = -1;            // patch index of the contact face, -1 when not touching
  int iterations = 0;       // method 600 iterations run this tick
  int passes = 0;           // block 640 passes completed this tick
  Status status{};          // why method 600 did not run (parameters, technique, input), else ok
};

// A tool pose the tick can use: a finite point and an axis of length in (0.5, 2) (squared: no square root; NaN
// fails). Anything else (no sensor sample yet, a broken sensor) touches nothing. The point's test: 0 * c is 0 for
// a finite c and NaN for an infinite or NaN one, so the sum is 0 iff all three are finite (three multiplies and
// a compare; IEEE semantics keep the compiler from folding 0 * c).
template <typename T>
constexpr bool usable_tool_pose(const Vec3<T>& point, const Vec3<T>& axis) {
  const T axis_len2 = norm_squared(axis);
  return axis_len2 > T(0.25) && axis_len2 < T(4) && T(0) * point.x + T(0) * point.y + T(0) * point.z == T(0);
}

// One tool's contact on a PatchStore's active patch. P the patch type, F the build's features (everything F
// leaves out is compiled out).
template <class P, FeatureSet F = kAllFeatures>
class BoardTick {
 public:
  using T = typename P::Scalar;

  BoardTick() { (void)derive(); }
  // Copies keep their own face cache.
  BoardTick(const BoardTick& o) { *this = o; }
  BoardTick& operator=(const BoardTick& o) {
    if (this == &o) return *this;
    st_ = o.st_;
    home_cache_ = o.home_cache_;
    in_ = o.in_;
    prm_ = o.prm_;
    reach_ = o.reach_;
    start_face_ = o.start_face_;
    face_ = o.face_;
    in_contact_ = o.in_contact_;
    leaving_ = o.leaving_;
    was_cut_ = o.was_cut_;
    push_on_current_ = o.push_on_current_;
    (void)derive();
    return *this;
  }

  // Technique parameters, and how deep below the surface along the axis a tool point may be and still count as
  // touching it (m). Kept even when refused (the Status says why; such a tick tracks contact but renders no
  // force). Between ticks; the contact continues (a technique change re-selects the constrained nodes).
  Status set_params(const TechniqueParams<T>& prm, T reach = T(0.05)) {
    prm_ = prm;
    reach_ = reach;
    return derive();
  }
  // A new tick period (s), in place.
  Status set_dt(T dt) {
    prm_.dt = dt;
    return derive();
  }
  // [0108] lets push face choose its face on the current (deformed) positions, as the board does (the default),
  // or on home positions like the other techniques.
  void set_push_face_on_current(bool on_current) {
    push_on_current_ = on_current;
    (void)derive();
  }
  // The tool kind for block 650's cut ([0112]): a cutting tool and its threshold (N, 0 disables).
  void set_cutting_tool(bool cutting, T threshold) {
    in_.cutting_tool = cutting;
    in_.cut_threshold = threshold;
    (void)derive();
  }

  // At the tick boundary: a patch published to `store` takes over (PatchStore::take_pending carries the board's
  // positions and the contact state over by host id). `contact_face`: the face the host built the new patch
  // around (-1: none given); a tool in contact continues on it, else on the face remapped by host id, so a
  // hand-off is not a contact lost / contact made pair. A first contact is searched from it. `shift`: the old
  // patch's origin minus the new one's (positions are relative to each patch's origin).
  SwapResult take_pending(PatchStore<P>& store, int contact_face = -1, const Vec3<T>& shift = {}) {
    int tracked = face_;
    const SwapResult r = store.take_pending(st_, tracked, shift);
    if (!r.swapped) return r;
    home_cache_.reset();  // new home positions
    leaving_ = false;
    start_face_ = contact_face;
    if (in_contact_) {
      face_ = contact_face >= 0 ? contact_face : tracked;
      if (face_ < 0) end_contact();  // nothing to continue on: the next hit is a new contact
    } else {
      face_ = -1;
    }
    return r;
  }

  // No patch runs any more (the caller dropped it): every tool is free, nothing is held.
  void reset() {
    end_contact();
    home_cache_.reset();
    start_face_ = -1;
  }

  // Block 605's input, filled in place by the caller before each tick: tool_point (patch frame) and
  // tool_velocity (friction). The tick writes face and bary.
  ContactInput<T>& input() { return in_; }

  // One tick on the active patch `p`. Preconditions: usable_tool_pose(input().tool_point, axis), `p` the patch
  // this state tracks (the store's active one since the last take_pending).
  HAPTICSIM_ALWAYS_INLINE TickResult<T> tick(P& p, const Vec3<T>& axis) {
    return tick(p, axis, [](const TickResult<T>& r) { return r; });
  }
  // The same, handing the result to `emit` at each of the tick's exits and returning what it returns, so a caller
  // that reports its own result type builds it there, not after a join of the exits.
  template <class Emit>
  HAPTICSIM_ALWAYS_INLINE auto tick(P& p, const Vec3<T>& axis, Emit&& emit) -> decltype(emit(TickResult<T>{})) {
    const ContactTrack<T> tr =
        track_contact(p, in_contact_ ? face_ : start_face_, in_.tool_point, axis, on_current_, reach_, cache_);
    std::uint8_t events = 0;
    if (tr.in_contact) {
      if (!in_contact_) {
        events |= kTickContactMade;
      } else if (tr.face != face_) {
        events |= kTickFaceChanged;
      }
      in_contact_ = true;
      leaving_ = false;
      face_ = tr.face;
      for (int k = 0; k < 3; ++k) in_.bary[k] = tr.bary[k];
    } else if (in_contact_) {
      const int(&fn)[3] = p.face_node[face_];
      const Vec3<T> n = unit_face_normal(p.home[fn[0]], p.home[fn[1]], p.home[fn[2]]);
      if (dot(n, p.home[fn[0]] - in_.tool_point) > T(0)) {
        // Under the surface beyond every face the patch holds: keep rendering on the last face, tell the host once.
        // The technique pulls its nodes to the tool point: beyond the face that would drag them sideways by
        // the tool's distance from it (a fast slide saturates the actuators), so the point rendered is the
        // tool's depth under the face's nearest point (home), where the tool crossed its border.
        if (!leaving_) events |= kTickLeavingPatch;
        leaving_ = true;
        closest_point_weights(in_.tool_point, p.home[fn[0]], p.home[fn[1]], p.home[fn[2]], in_.bary);
        const Vec3<T> q = p.home[fn[0]] * in_.bary[0] + p.home[fn[1]] * in_.bary[1] + p.home[fn[2]] * in_.bary[2];
        in_.tool_point = q + n * dot(in_.tool_point - q, n);
      } else {
        end_contact();
        return emit(TickResult<T>{{}, T(0), kTickContactLost, false, false, -1, 0, 0, {}});
      }
    } else {
      return emit(TickResult<T>{{}, T(0), 0, false, false, -1, 0, 0, {}});
    }
    // Every result below is built with all its members given (a result filled in after its default
    // construction is zero-filled first on the Cortex-M4F build).
    if (!ok_) return emit(TickResult<T>{{}, T(0), events, true, false, face_, 0, 0, status_});
    in_.face = face_;
    if (lean_ && p.law == ForceLaw::kHooke) {
      LeanStickyForce<T> lf;
      if (!method600_lean<F>(p, st_, in_, prm_, lf)) {
        return emit(TickResult<T>{{}, T(0), events, true, false, face_, 0, 0, {StatusCode::kBadIndex, Field::kFaceNodes, face_}});
      }
      // One iteration of at most one pass: the pass completed this tick unless it is still open.
      return emit(TickResult<T>{lf.force, lf.normal, events, true, false, face_, 1, st_.pass_open ? 0 : 1, {}});
    }
    const ContactOutput<T> out = method600_validated<F>(p, st_, in_, prm_);
    // A refused tick must not leave a stale force on the hand: zero is the safe request.
    if (!out.status.ok()) return emit(TickResult<T>{{}, T(0), events, true, false, face_, 0, 0, out.status});
    bool cut = false;
    if constexpr (F.cutting) {
      cut = out.cut && !was_cut_;
      was_cut_ = out.cut;
    }
    return emit(TickResult<T>{out.force, out.normal, events, true, cut, face_, out.iterations, out.passes, {}});
  }

  const ContactState<T, P::kMaxNodes>& contact() const { return st_; }
  const TechniqueParams<T>& params() const { return prm_; }
  T reach() const { return reach_; }
  bool in_contact() const { return in_contact_; }
  int face() const { return face_; }

 private:
  void end_contact() {
    st_.release();
    in_contact_ = leaving_ = was_cut_ = false;
    face_ = -1;
  }
  // What the tick reads of the parameters, derived when they change instead of every tick.
  Status derive() {
    status_ = validate(prm_);
    if (status_.ok() && ((!F.push_face && prm_.technique == Technique::kPushFace) ||
                         (!F.shrink_face && prm_.technique == Technique::kShrinkFace))) {
      status_ = {StatusCode::kUnsupported, Field::kTechniqueParams, static_cast<int>(prm_.technique)};
    }
    if (status_.ok() && !(reach_ > T(0) && std::isfinite(reach_))) status_ = {StatusCode::kBadValue, Field::kTechniqueParams, -1};
    ok_ = status_.ok();
    on_current_ = F.push_face && prm_.technique == Technique::kPushFace && push_on_current_;
    lean_ = ok_ && lean_sticky_applies(prm_) && !in_.cutting_tool;
    cache_ = prm_.relax.lean ? &home_cache_ : nullptr;
    return status_;
  }

  // The members the tick reads every time first (small offsets: one load each on the Cortex-M4F, whose
  // floating-point loads reach 1020 bytes), the large state last.
  ContactInput<T> in_{};
  T reach_ = T(0.05);
  HomeFaceCache<T>* cache_ = nullptr;  // &home_cache_ with the lean relaxation, else none (set by derive())
  int start_face_ = -1;  // where a first contact is searched from (the host's contact face of the patch)
  int face_ = -1;        // patch index of the contact face while in contact
  bool in_contact_ = false;
  bool leaving_ = false;  // the leaving-the-patch event was reported for this contact
  bool was_cut_ = false;
  bool push_on_current_ = true;
  // Set by derive() only.
  bool ok_ = false;          // the parameters are valid and the build has the technique
  bool on_current_ = false;  // block 540 chooses the face on current positions (push face)
  bool lean_ = false;        // the lean policy applies (with a Hooke patch)
  Status status_{};
  TechniqueParams<T> prm_{};
  HomeFaceCache<T> home_cache_{};  // block 540's fast path on the current face; reset with every patch
  ContactState<T, P::kMaxNodes> st_{};
};

}  // namespace hapticsim::core
