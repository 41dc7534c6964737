#include "qemu-mps2-an386/core_engine.hpp"

namespace hapticsim::board {
namespace {

using V = core::Vec3<float>;
constexpr float kSpacing = 0.005f;       // m
constexpr float kKs = 200.0f;            // N/m edge springs
constexpr float kHomeKs = 20.0f;         // N/m home springs
constexpr float kMass = 0.002f;          // kg

void add(CoreContactEngine::P& p, const V& x, bool fixed, int id) {
  core::NodeInit<float> n;
  n.position = x;
  n.home = x;
  n.mass = kMass;
  n.home_spring = {kHomeKs, 0.0f, 0.0f};
  n.fixed = fixed;
  n.id = id;
  (void)p.add_node(n);
}

void spring(CoreContactEngine::P& p, int a, int b) {
  (void)p.add_spring(a, b, {kKs, 0.0f, core::norm(p.pos[b] - p.pos[a])});
}

}  // namespace

void CoreContactEngine::configure(int nodes, bool one_pass) {
  p_.clear();
  st_.release();
  face_ = -1;
  if (nodes == 7) {
    // Node 0 and its six neighbours (fixed ring): the smallest patch, one contact face's level one.
    constexpr float kC[6] = {1.0f, 0.5f, -0.5f, -1.0f, -0.5f, 0.5f};
    constexpr float kS[6] = {0.0f, 0.8660254f, 0.8660254f, 0.0f, -0.8660254f, -0.8660254f};
    add(p_, V{}, false, 0);
    for (int k = 0; k < 6; ++k) add(p_, V{kSpacing * kC[k], kSpacing * kS[k], 0.0f}, true, k + 1);
    for (int k = 0; k < 6; ++k) {
      spring(p_, 0, k + 1);
      spring(p_, k + 1, (k + 1) % 6 + 1);
      (void)p_.add_face(0, k + 1, (k + 1) % 6 + 1, 0.0f, k);
    }
    centre_ = (p_.pos[0] + p_.pos[1] + p_.pos[2]) / 3.0f;
  } else {
    const int nx = nodes == 16 ? 4 : 8;
    const int ny = nodes == 16 ? 4 : (nodes == 32 ? 4 : 8);
    auto idx = [nx](int i, int j) { return j * nx + i; };
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const bool ring = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
        add(p_, V{kSpacing * static_cast<float>(i), kSpacing * static_cast<float>(j), 0.0f}, ring, idx(i, j));
      }
    }
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (i + 1 < nx) spring(p_, idx(i, j), idx(i + 1, j));
        if (j + 1 < ny) spring(p_, idx(i, j), idx(i, j + 1));
        if (i + 1 < nx && j + 1 < ny) spring(p_, idx(i, j), idx(i + 1, j + 1));
      }
    }
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        (void)p_.add_face(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), 0.0f, p_.face_count);
        (void)p_.add_face(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1), 0.0f, p_.face_count);
      }
    }
    // Inside the cell left of the middle, in its lower face (away from the diagonal).
    const int ci = nx / 2 - 1, cj = ny / 2 - 1;
    centre_ = V{kSpacing * (static_cast<float>(ci) + 0.6f), kSpacing * (static_cast<float>(cj) + 0.3f), 0.0f};
  }
  p_.finalize();
  prm_ = core::TechniqueParams<float>{};
  prm_.technique = core::Technique::kStickyNode;
  if (one_pass) prm_.propagation = core::Propagation::kOnePassPerIteration;
}

V CoreContactEngine::tip(unsigned k) const {
  const unsigned phase = k % 400u;  // 40 ms period at 10 kHz
  const unsigned tri = phase < 200u ? phase : 400u - phase;
  const float depth = 0.0005f + 0.001f * static_cast<float>(tri) / 200.0f;
  return V{centre_.x, centre_.y, -depth};
}

fw::ContactResult CoreContactEngine::step(const fw::ToolState& tool, float dt) {
  prm_.dt = dt;
  fw::ContactResult r;
  const core::ContactTrack<float> tr = core::track_contact(p_, face_, tool.point, tool.axis, false, 1.0f);
  if (!tr.in_contact) {
    st_.release();
    face_ = -1;
    return r;
  }
  face_ = tr.face;
  core::ContactInput<float> in;
  in.face = face_;
  for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
  in.tool_point = tool.point;
  const core::ContactOutput<float> out = core::method600(p_, st_, in, prm_);
  iterations_ = out.iterations;
  total_iterations_ += static_cast<unsigned>(out.iterations);
  total_passes_ += static_cast<unsigned>(out.passes);
  r.force = out.force;
  r.in_contact = out.status.ok();
  r.cut_force_n = out.normal;
  return r;
}

}  // namespace hapticsim::board
