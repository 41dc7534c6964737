#include "qemu-mps2-an386/core_engine.hpp"

namespace hapticsim::board {
namespace {

using V = core::Vec3<float>;
constexpr float kSpacing = 0.005f;  // m

struct Material {
  float ks;       // N/m edge springs
  float home_ks;  // N/m home springs
  float mass;     // kg
};
constexpr Material kNormal{200.0f, 20.0f, 0.002f};
// Stiff springs and light nodes: dt^2 K / 2m = 1e-8 * 1.4e5 / 2e-5 = 70 >> 2, so the literal
// equation (3) step would diverge; the block-Newton iteration must not oscillate or overflow.
constexpr Material kStiff{20000.0f, 2000.0f, 0.00001f};

void add(core::Patch<float, 64, 224, 128>& p, core::PatchStore<core::Patch<float, 64, 224, 128>>& s, const V& x,
         bool fixed, int id, const Material& m) {
  core::NodeInit<float> n;
  n.position = x;
  n.home = x;
  n.mass = m.mass;
  n.home_spring = {m.home_ks, 0.0f, 0.0f};
  n.fixed = fixed;
  n.id = id;
  (void)s.note(p.add_node(n));
}

}  // namespace

CoreContactEngine::Store& CoreContactEngine::storage() {
  // Zero-initialised: the two 64-node patches (~35 KB) sit in .bss, not in .data.
  static Store store;
  return store;
}

void CoreContactEngine::configure(int nodes, LoopVariant variant, bool stiff) {
  stiff_ = stiff;
  const Material m = stiff ? kStiff : kNormal;
  if (!store_.begin(++generation_).ok()) return;
  P& p = store_.back();
  auto spring = [&](int a, int b) {
    (void)store_.note(p.add_spring(a, b, {m.ks, 0.0f, core::norm(p.pos[b] - p.pos[a])}));
  };
  if (nodes == 7) {
    // Node 0 and its six neighbours (fixed ring): the smallest patch, one contact face's level one.
    constexpr float kC[6] = {1.0f, 0.5f, -0.5f, -1.0f, -0.5f, 0.5f};
    constexpr float kS[6] = {0.0f, 0.8660254f, 0.8660254f, 0.0f, -0.8660254f, -0.8660254f};
    add(p, store_, V{}, false, 0, m);
    for (int k = 0; k < 6; ++k) add(p, store_, V{kSpacing * kC[k], kSpacing * kS[k], 0.0f}, true, k + 1, m);
    for (int k = 0; k < 6; ++k) {
      spring(0, k + 1);
      spring(k + 1, (k + 1) % 6 + 1);
      (void)store_.note(p.add_face(0, k + 1, (k + 1) % 6 + 1, 0.0f, k));
    }
    centre_ = (p.pos[0] + p.pos[1] + p.pos[2]) / 3.0f;
  } else {
    const int nx = nodes == 16 ? 4 : 8;
    const int ny = nodes == 16 ? 4 : (nodes == 32 ? 4 : 8);
    auto idx = [nx](int i, int j) { return j * nx + i; };
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const bool ring = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
        add(p, store_, V{kSpacing * static_cast<float>(i), kSpacing * static_cast<float>(j), 0.0f}, ring, idx(i, j),
            m);
      }
    }
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (i + 1 < nx) spring(idx(i, j), idx(i + 1, j));
        if (j + 1 < ny) spring(idx(i, j), idx(i, j + 1));
        if (i + 1 < nx && j + 1 < ny) spring(idx(i, j), idx(i + 1, j + 1));
      }
    }
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        (void)store_.note(p.add_face(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), 0.0f, p.face_count));
        (void)store_.note(p.add_face(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1), 0.0f, p.face_count));
      }
    }
    // Inside the cell left of the middle, in its lower face (away from the diagonal).
    const int ci = nx / 2 - 1, cj = ny / 2 - 1;
    centre_ = V{kSpacing * (static_cast<float>(ci) + 0.6f), kSpacing * (static_cast<float>(cj) + 0.3f), 0.0f};
  }
  (void)store_.publish();

  core::TechniqueParams<float> prm{};
  prm.technique = core::Technique::kStickyNode;
  switch (variant) {
    case LoopVariant::kFullLoopS1:
      break;
    case LoopVariant::kOnePassS1:
      prm.propagation = core::Propagation::kOnePassPerIteration;
      break;
    case LoopVariant::kOnePass1:
      prm.propagation = core::Propagation::kOnePassPerIteration;
      prm.max_iterations = 1;
      break;
    case LoopVariant::kBudget4:
      prm.propagation = core::Propagation::kOnePassPerIteration;
      prm.max_iterations = 1;
      prm.node_budget = 4;
      break;
    case LoopVariant::kReference:
      // Tight for float32 (positions ~1e-2 m, so 1e-9 m is ~10 ulp); looser would not be converged, tighter
      // is below float resolution and only spins.
      prm.max_iterations = 50;
      prm.tolerance = 1e-7f;
      prm.relax.stop_displacement = 1e-9f;
      prm.relax.max_passes = 100;
      break;
  }
  (void)loop_.configure(prm);
  reset_totals();
}

V CoreContactEngine::tip(unsigned k) const {
  const unsigned phase = k % 400u;  // 40 ms period at 10 kHz
  const unsigned tri = phase < 200u ? phase : 400u - phase;
  const float lo = stiff_ ? 0.001f : 0.0005f;
  const float span = stiff_ ? 0.004f : 0.001f;
  const float depth = lo + span * static_cast<float>(tri) / 200.0f;
  return V{centre_.x, centre_.y, -depth};
}

fw::ContactResult CoreContactEngine::step(const fw::ToolState& tool, float dt) {
  core::TickInput<float> in;
  in.tool_point = tool.point;
  in.tool_axis = tool.axis;
  in.dt = dt;
  const core::TickOutput<float> o = loop_.tick(store_, in);
  total_iterations_ += static_cast<unsigned>(o.iterations);
  total_passes_ += static_cast<unsigned>(o.passes);
  last_normal_ = o.normal;
  fw::ContactResult r;
  r.force = o.force;
  r.in_contact = o.in_contact;
  r.cut_force_n = o.normal;
  return r;
}

}  // namespace hapticsim::board
