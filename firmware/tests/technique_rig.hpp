// A patch, its contact state and one tick of block 540 + method 600, as the board runs them.
#pragma once

#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "patch_fixtures.hpp"

namespace hapticsim::core::testing {

template <typename T>
struct Rig {
  TestPatch<T> p;
  ContactState<T, TestPatch<T>::kMaxNodes> st;
  TechniqueParams<T> prm;
  GridSpec<T> g;
  int face = -1;
  Vec3<T> axis{T(0), T(0), T(1)};
  Vec3<T> velocity{};
  bool in_contact = false;

  explicit Rig(const GridSpec<T>& spec, Technique t = Technique::kStickyNode) : g(spec) {
    add_grid(p, g);
    p.finalize();
    prm.technique = t;
    prm.max_iterations = 400;
    prm.tolerance = std::is_same_v<T, float> ? T(1e-6) : T(1e-9);
    prm.relax.stop_displacement = std::is_same_v<T, float> ? T(1e-8) : T(1e-11);
    prm.relax.max_passes = 400;
  }

  ContactOutput<T> tick(const Vec3<T>& tip) {
    const ContactTrack<T> tr = track_contact(p, face, tip, axis, prm.technique == Technique::kPushFace, T(1));
    if (!tr.in_contact) {
      st.release();
      face = -1;
      in_contact = false;
      return {};
    }
    in_contact = true;
    face = tr.face;
    ContactInput<T> in;
    in.face = face;
    for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
    in.tool_point = tip;
    in.tool_velocity = velocity;
    return method600(p, st, in, prm);
  }

  Vec3<T> at(T i, T j, T depth) const { return {i * g.spacing, j * g.spacing, g.z - depth}; }
  int node(int i, int j) const { return j * g.n + i; }
};

}  // namespace hapticsim::core::testing
