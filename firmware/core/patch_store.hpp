// The board's double-buffered patch store: the fast loop (core/board_tick.hpp) runs on the active patch while
// the download from the host fills the back buffer; a validated back buffer takes over at the start of a
// tick, never in the middle of one, and without a step in the force.
//
// Why the swap carries state over. The host builds a patch from the positions the board streamed some
// milliseconds earlier; the board has moved its free nodes since. Taking the host's copy would jump those
// nodes back and the force with them. So a node present in both patches (same host id) that the board
// owned (free in the old patch) keeps the board's current position; ring nodes (fixed, host-owned) take the
// host's; while no tool is in contact the host's copy is the newer one for every node (the host runs
// method 300 then), so nothing is carried. Spring previous lengths are recomputed from the resulting positions (no damping impulse), and
// the contact state's constrained nodes and face are remapped by host id; if a constrained node is missing
// from the new patch, the contact state is released and the technique re-selects on the next tick.
//
// Memory: two patches and a few words; a default (zero) PatchStore is all zero bytes, so a static one is
// placed in .bss. Concurrency: one producer (download: begin/back/publish/abandon, never the tick) and one
// consumer (the tick: take_pending/active). `pending_` is the only shared word (release/acquire).
// Costs: publish() is O(springs + nodes^2 + faces^2) (the squares are the unique-id checks: 64^2 / 2 compares
// at most on the board); take_pending() is O(nodes^2) for the id matching, and runs only on the tick of a swap.
#pragma once

#include <atomic>
#include <cstdint>

#include "core/contact_technique.hpp"
#include "core/patch.hpp"
#include "core/status.hpp"

namespace hapticsim::core {

struct SwapResult {
  bool swapped = false;       // a new patch became active this call
  bool contact_kept = false;  // the constrained nodes exist in the new patch (no re-selection)
  int face = -1;              // the tracked contact face remapped into the new patch (-1: not present)
  int carried_nodes = 0;      // free nodes whose board position was kept
};

// Whole-patch checks beyond the per-element ones of add_node/add_spring/add_face. Finalizes the patch.
template <class P>
inline Status validate_patch(P& p) {
  using T = typename P::Scalar;
  if (p.node_count < 3 || p.face_count < 1) return {StatusCode::kBadValue, Field::kPatch, -1};
  if (p.law == ForceLaw::kPower && !(std::isfinite(p.power) && p.power >= T(1))) {
    return {StatusCode::kBadValue, Field::kForceLaw, -1};
  }
  int free_nodes = 0;
  for (int i = 0; i < p.node_count; ++i) {
    if (!p.fixed[i]) ++free_nodes;
    if (p.node_id[i] < 0) continue;
    for (int j = 0; j < i; ++j) {
      if (p.node_id[j] == p.node_id[i]) return {StatusCode::kBadIndex, Field::kNodeId, i};
    }
  }
  if (free_nodes == 0) return {StatusCode::kBadValue, Field::kPatch, -1};
  for (int f = 0; f < p.face_count; ++f) {
    const Vec3<T> n = cross(p.home[p.face_node[f][1]] - p.home[p.face_node[f][0]],
                            p.home[p.face_node[f][2]] - p.home[p.face_node[f][0]]);
    if (!(norm_squared(n) > T(0)) || !is_finite(n)) return {StatusCode::kDegenerate, Field::kFaceNodes, f};
    if (p.face_id[f] < 0) continue;
    for (int g = 0; g < f; ++g) {
      if (p.face_id[g] == p.face_id[f]) return {StatusCode::kBadIndex, Field::kFaceId, f};
    }
  }
  p.finalize();
  // A free node with neither an edge spring nor a stiff home spring has no equilibrium to relax to.
  for (int i = 0; i < p.node_count; ++i) {
    if (p.fixed[i]) continue;
    if (p.inc_begin[i + 1] == p.inc_begin[i] && !(p.home_spring[i].ks > T(0))) {
      return {StatusCode::kBadValue, Field::kHomeSpring, i};
    }
  }
  return {};
}

template <class P>
class PatchStore {
 public:
  using Patch = P;
  using T = typename P::Scalar;

  // --- download side --------------------------------------------------------------------------------------
  // Starts filling the back buffer for patch `generation` (the host's download id, > 0). Refused with kBusy
  // while a published patch has not been taken by the tick.
  Status begin(std::uint32_t generation) {
    if (pending_.load(std::memory_order_acquire) != 0u) return {StatusCode::kBusy, Field::kPatch, -1};
    P& b = buf_[1 - front_];
    b.clear();
    b.law = ForceLaw::kHooke;
    b.power = T(0);
    back_generation_ = generation;
    err_code_ = StatusCode::kOk;
    filling_ = true;
    return {};
  }
  // The buffer being filled (valid between begin() and publish()/abandon()).
  P& back() { return buf_[1 - front_]; }

  // Records the first per-element error of the download (callers pass every add_* result here), so
  // publish() refuses a patch any element of which was refused.
  Status note(Status s) {
    if (!s.ok() && err_code_ == StatusCode::kOk) {
      err_code_ = s.code;
      err_field_ = s.field;
      err_index_ = s.index;
    }
    return s;
  }

  // Validates and finalizes the back buffer; on success it becomes pending and the next tick takes it.
  Status publish() {
    if (!filling_) return {StatusCode::kBadValue, Field::kPatch, -1};
    filling_ = false;
    if (err_code_ != StatusCode::kOk) return {err_code_, err_field_, err_index_};
    const Status s = validate_patch(buf_[1 - front_]);
    if (!s.ok()) return s;
    pending_generation_ = back_generation_;
    pending_.store(1u, std::memory_order_release);
    return {};
  }
  void abandon() { filling_ = false; }
  bool pending() const { return pending_.load(std::memory_order_acquire) != 0u; }

  // --- tick side ------------------------------------------------------------------------------------------
  bool has_active() const { return generation_ != 0u; }
  P& active() { return buf_[front_]; }
  const P& active() const { return buf_[front_]; }
  std::uint32_t generation() const { return generation_; }

  // At the start of a tick: if a patch is pending, make it active, carrying the board's state over (see the
  // file comment). `tracked_face` is the contact face (index into the old active patch, or -1); it is
  // rewritten to the new patch's index. `shift` takes a position of the old patch's frame into the new one's
  // (old origin - new origin, for patches whose positions are relative to an origin of their own).
  // One call per tick, for the contact state of every tool.
  template <int MaxNodes>
  SwapResult take_pending(ContactState<T, MaxNodes>& st, int& tracked_face, const Vec3<T>& shift = {}) {
    return take_pending(&st, &tracked_face, 1, shift);
  }
  template <int MaxNodes>
  SwapResult take_pending(ContactState<T, MaxNodes>* states, int* tracked_faces, int tools, const Vec3<T>& shift = {}) {
    SwapResult r;
    if (pending_.load(std::memory_order_acquire) == 0u) return r;
    P& old_p = buf_[front_];
    P& new_p = buf_[1 - front_];
    const bool had_old = generation_ != 0u;
    // The board's positions are newer than the host's only while it is deforming the patch (in contact);
    // while every tool is free the host's method 300 moves the mesh and its copy is the newer one.
    bool in_contact = false;
    for (int t = 0; t < tools; ++t) in_contact = in_contact || states[t].held_count > 0;
    int map[P::kMaxNodes];  // old index -> new index, -1 when absent
    for (int i = 0; i < P::kMaxNodes; ++i) map[i] = -1;
    if (had_old) {
      for (int j = 0; j < new_p.node_count; ++j) {
        if (new_p.node_id[j] < 0) continue;
        for (int i = 0; i < old_p.node_count; ++i) {
          if (old_p.node_id[i] != new_p.node_id[j]) continue;
          map[i] = j;
          if (in_contact && !old_p.fixed[i] && !new_p.fixed[j]) {
            new_p.pos[j] = old_p.pos[i] + shift;
            ++r.carried_nodes;
          }
          break;
        }
      }
    }
    new_p.commit_lengths();
    for (int t = 0; t < tools; ++t) {
      const bool kept = remap(old_p, new_p, had_old, map, states[t], tracked_faces[t]);
      if (t == 0) {
        r.contact_kept = kept;
        r.face = tracked_faces[0];
      }
    }
    front_ = 1 - front_;
    generation_ = pending_generation_;
    pending_.store(0u, std::memory_order_release);
    r.swapped = true;
    return r;
  }

 private:
  // One tool's contact state and tracked face into the new patch, by host ids. Returns whether the
  // constrained nodes were kept (otherwise the state is released and re-selects on the next tick).
  template <int MaxNodes>
  static bool remap(const P& old_p, const P& new_p, bool had_old, const int* map, ContactState<T, MaxNodes>& st,
                    int& face) {
    int new_face = -1;
    if (had_old && face >= 0 && face < old_p.face_count && old_p.face_id[face] >= 0) {
      for (int f = 0; f < new_p.face_count; ++f) {
        if (new_p.face_id[f] == old_p.face_id[face]) {
          new_face = f;
          break;
        }
      }
    }
    face = new_face;
    bool kept = had_old && st.held_count > 0 && new_face >= 0;
    int held[3] = {-1, -1, -1};
    for (int k = 0; k < st.held_count && kept; ++k) {
      const int h = st.held[k];
      held[k] = (h >= 0 && h < P::kMaxNodes) ? map[h] : -1;
      if (held[k] < 0 || new_p.fixed[held[k]]) kept = false;
    }
    const int count = st.held_count;
    const Vec3<T> target[3] = {st.target[0], st.target[1], st.target[2]};
    st.release();
    st.lengths_committed = true;
    if (!kept) return false;
    for (int k = 0; k < count; ++k) {
      st.held[k] = held[k];
      st.held_mask[held[k]] = true;
      st.target[k] = target[k];
    }
    st.held_count = count;
    st.face = new_face;
    compute_levels(new_p, st.held_mask, st.level);
    st.order_count = compute_order(new_p, st.held_mask, st.level, st.order, st.level_end, &st.max_level);
    // Warm start: the old patch had propagated out already, so the new one relaxes every level at once.
    st.frontier = st.max_level;
    return true;
  }

  P buf_[2]{};
  int front_ = 0;
  bool filling_ = false;
  std::uint32_t generation_ = 0;          // active patch (0: none yet)
  std::uint32_t back_generation_ = 0;
  std::uint32_t pending_generation_ = 0;
  // The first refused element of the download (kept as plain zero-default fields, not a Status, whose
  // default index of -1 would move the whole store from .bss to .data).
  StatusCode err_code_ = StatusCode::kOk;
  Field err_field_ = Field::kNone;
  int err_index_ = 0;
  std::atomic<std::uint32_t> pending_{0u};
};

}  // namespace hapticsim::core
