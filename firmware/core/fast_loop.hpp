// The board's fast loop on the local patch (DESIGN.md "Who does what"; issue #9 item 1), one call per tick:
//   1. a patch published by the download takes over at the tick boundary (PatchStore::take_pending);
//   2. block 540 in the patch: contact-face tracking from the tool state (core/face_tracking.hpp);
//   3. method 600 with the configured technique (core/contact_technique.hpp);
//   4. the haptic force and the events the host needs: contact begins/ends, the tool LEFT THE PATCH
//      (contact continues beyond the patch's faces, so the host must send a new patch), and a cut
//      ([0112], rising edge of the threshold crossing).
// The app turns the force into the actuator command through its safety stages. Everything the FeatureSet
// leaves out is compiled out (`if constexpr`); the second tool is a second contact state on the same patch.
// No allocation; the cost is method 600's (fw_report.py prints it per patch size).
#pragma once

#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "core/features.hpp"
#include "core/patch_store.hpp"

namespace hapticsim::core {

template <typename T>
struct TickInput {
  Vec3<T> tool_point{};
  Vec3<T> tool_axis{T(0), T(0), T(1)};  // unit, tool point -> handle
  Vec3<T> tool_velocity{};              // friction
  bool cutting_tool = false;
  T cut_threshold = T(0);               // N, 0 disables ([0112])
  T dt = T(1e-4);                       // tick (s)
};

template <typename T>
struct TickOutput {
  Status status{};
  Vec3<T> force{};       // on the hand (N), before the app's safety stages
  T normal = T(0);       // signed normal component (N), > 0 pushes the tool out
  bool in_contact = false;
  bool contact_began = false;
  bool contact_ended = false;
  bool left_patch = false;  // contact ended at a boundary face with the tool still under its surface
  bool cut = false;         // rising edge: the normal force passed the cutting threshold
  bool swapped = false;     // a new patch became active at the start of this tick
  int face = -1;            // patch index of the contact face
  int face_id = -1;         // the host's id of that face
  int iterations = 0;
  int passes = 0;
  T max_target_distance = T(0);
};

namespace detail {

// A face with an edge no other patch face shares lies on the patch boundary. O(faces).
template <class P>
inline bool boundary_face(const P& p, int f) {
  for (int e = 0; e < 3; ++e) {
    const int a = p.face_node[f][e], b = p.face_node[f][(e + 1) % 3];
    bool shared = false;
    for (int g = 0; g < p.face_count && !shared; ++g) {
      if (g == f) continue;
      int hits = 0;
      for (int k = 0; k < 3; ++k) hits += (p.face_node[g][k] == a || p.face_node[g][k] == b) ? 1 : 0;
      shared = hits == 2;
    }
    if (!shared) return true;
  }
  return false;
}

}  // namespace detail

template <class P, FeatureSet F = kAllFeatures>
class FastLoop {
 public:
  using T = typename P::Scalar;
  static constexpr int kTools = F.second_tool ? 2 : 1;

  // Technique parameters (validated; a technique the build lacks is refused) and how deep below the
  // surface along the axis a tool point may be and still count as touching it (m).
  Status configure(const TechniqueParams<T>& prm, T reach = T(0.05)) {
    Status s = validate(prm);
    if (!s.ok()) return s;
    if ((!F.push_face && prm.technique == Technique::kPushFace) ||
        (!F.shrink_face && prm.technique == Technique::kShrinkFace)) {
      return {StatusCode::kUnsupported, Field::kTechniqueParams, static_cast<int>(prm.technique)};
    }
    if (!(reach > T(0)) || !std::isfinite(reach)) return {StatusCode::kBadValue, Field::kTechniqueParams, -1};
    prm_ = prm;
    reach_ = reach;
    configured_ = true;
    for (int t = 0; t < kTools; ++t) {
      st_[t].release();
      face_[t] = -1;
      was_cut_[t] = false;
      home_cache_[t].reset();
    }
    return {};
  }

  // Step 1, once per tick before any tool: a pending patch takes over.
  SwapResult begin_tick(PatchStore<P>& store) {
    const SwapResult r = store.take_pending(st_, face_, kTools);
    if (r.swapped) {
      for (int t = 0; t < kTools; ++t) home_cache_[t].reset();  // new home positions
    }
    return r;
  }

  // Steps 2-4 for tool `tool` (0, or 1 with the second tool) on the active patch.
  TickOutput<T> step_tool(PatchStore<P>& store, const TickInput<T>& in, int tool = 0) {
    TickOutput<T> o;
    if (!configured_) {
      o.status = {StatusCode::kBadValue, Field::kTechniqueParams, -1};
      return o;
    }
    if (tool < 0 || tool >= kTools) {
      o.status = {StatusCode::kUnsupported, Field::kToolPoint, tool};
      return o;
    }
    if (!is_finite(in.tool_point)) {
      o.status = {StatusCode::kBadValue, Field::kToolPoint, -1};
      return o;
    }
    const T axis_len = norm(in.tool_axis);
    if (!(axis_len > T(0)) || !std::isfinite(axis_len)) {
      o.status = {StatusCode::kBadValue, Field::kToolAxis, -1};
      return o;
    }
    if (!store.has_active()) return o;  // no patch yet: free
    P& p = store.active();
    ContactState<T, P::kMaxNodes>& st = st_[tool];
    int& face = face_[tool];
    const bool push = F.push_face && prm_.technique == Technique::kPushFace;
    const ContactTrack<T> tr =
        track_contact(p, face, in.tool_point, in.tool_axis / axis_len, push, reach_,
                      prm_.relax.lean ? &home_cache_[tool] : nullptr);  // the fast path with the lean tick
    if (!tr.in_contact) {
      if (face >= 0) {
        o.contact_ended = true;
        // Left the patch: the last face is on the patch boundary and the tool point is still below its
        // home plane, so the tool presses on mesh the board does not hold.
        const int* fn = p.face_node[face];
        const Vec3<T> n = unit_face_normal(p.home[fn[0]], p.home[fn[1]], p.home[fn[2]]);
        o.left_patch = detail::boundary_face(p, face) && dot(in.tool_point - p.home[fn[0]], n) < T(0);
      }
      st.release();
      face = -1;
      was_cut_[tool] = false;
      return o;
    }
    o.contact_began = face < 0;
    face = tr.face;
    ContactInput<T> ci;
    ci.face = face;
    for (int k = 0; k < 3; ++k) ci.bary[k] = tr.bary[k];
    ci.tool_point = in.tool_point;
    ci.tool_velocity = in.tool_velocity;
    ci.cutting_tool = in.cutting_tool;
    ci.cut_threshold = in.cut_threshold;
    if (in.dt > T(0)) prm_.dt = in.dt;  // (not a copy of the whole parameter set per tick)
    const ContactOutput<T> out = method600<F>(p, st, ci, prm_);
    o.status = out.status;
    if (!out.status.ok()) return o;
    o.in_contact = true;
    o.force = out.force;
    o.normal = out.normal;
    o.face = face;
    o.face_id = p.face_id[face];
    o.iterations = out.iterations;
    o.passes = out.passes;
    o.max_target_distance = out.max_target_distance;
    if constexpr (F.cutting) {
      o.cut = out.cut && !was_cut_[tool];
      was_cut_[tool] = out.cut;
    }
    return o;
  }

  // One tick for a single tool: begin_tick + step_tool(0).
  TickOutput<T> tick(PatchStore<P>& store, const TickInput<T>& in) {
    const SwapResult s = begin_tick(store);
    TickOutput<T> o = step_tool(store, in, 0);
    o.swapped = s.swapped;
    return o;
  }

  const ContactState<T, P::kMaxNodes>& state(int tool = 0) const { return st_[tool]; }
  int face(int tool = 0) const { return face_[tool]; }
  const TechniqueParams<T>& params() const { return prm_; }

 private:
  ContactState<T, P::kMaxNodes> st_[kTools]{};
  int face_[kTools]{};
  bool was_cut_[kTools]{};
  HomeFaceCache<T> home_cache_[kTools]{};
  bool configured_ = false;
  TechniqueParams<T> prm_{};
  T reach_ = T(0);
};

}  // namespace hapticsim::core
