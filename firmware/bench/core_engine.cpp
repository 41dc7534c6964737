#include "bench/core_engine.hpp"

namespace hapticsim::bench {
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

// The test sheet into any patch type: `note` collects the Status of every add (the store's error latch, or
// nothing). With `free_first` the simulated nodes come first and the ring after them, the layout of a downloaded
// board patch (app/patch_download.cpp); otherwise raster order. Returns the press point (tip(k)'s x, y).
template <class PatchT, class Note>
V build_sheet(PatchT& p, Note note, int nodes, const Material& m, bool free_first) {
  auto add = [&](const V& x, bool fixed, int id) {
    core::NodeInit<float> n;
    n.position = x;
    n.home = x;
    // (A downloaded ring node has mass 1 and no home spring; the core cases keep home springs on the ring.)
    const bool ring_node = fixed && free_first;
    n.mass = ring_node ? 1.0f : m.mass;
    n.home_spring = {ring_node ? 0.0f : m.home_ks, 0.0f, 0.0f};
    n.fixed = fixed;
    n.id = free_first ? -1 : id;
    note(p.add_node(n));
  };
  auto spring = [&](int a, int b) { note(p.add_spring(a, b, {m.ks, 0.0f, core::norm(p.pos[b] - p.pos[a])})); };
  if (nodes == 7) {
    // Node 0 and its six neighbours (fixed ring): the smallest patch, one contact face's level one.
    constexpr float kC[6] = {1.0f, 0.5f, -0.5f, -1.0f, -0.5f, 0.5f};
    constexpr float kS[6] = {0.0f, 0.8660254f, 0.8660254f, 0.0f, -0.8660254f, -0.8660254f};
    add(V{}, false, 0);
    for (int k = 0; k < 6; ++k) add(V{kSpacing * kC[k], kSpacing * kS[k], 0.0f}, true, k + 1);
    for (int k = 0; k < 6; ++k) {
      spring(0, k + 1);
      spring(k + 1, (k + 1) % 6 + 1);
      note(p.add_face(0, k + 1, (k + 1) % 6 + 1, 0.0f, k));
    }
    // Nearer node 0 than the face's centroid: the centroid of this equilateral face is equidistant from its three
    // nodes, so the sticky node there is decided by rounding (with and without fused multiply-adds the tie broke
    // towards a different node, one of them a fixed ring node).
    return p.pos[0] * 0.5f + (p.pos[1] + p.pos[2]) * 0.25f;
  }
  const int nx = nodes == 16 ? 4 : 8;
  const int ny = nodes == 16 ? 4 : (nodes == 32 ? 4 : 8);
  auto ring = [&](int i, int j) { return i == 0 || j == 0 || i == nx - 1 || j == ny - 1; };
  int index[8][8] = {};
  int next = 0;
  for (int pass = 0; pass < (free_first ? 2 : 1); ++pass) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (free_first && ring(i, j) != (pass == 1)) continue;
        index[j][i] = next++;
        add(V{kSpacing * static_cast<float>(i), kSpacing * static_cast<float>(j), 0.0f}, ring(i, j), j * nx + i);
      }
    }
  }
  auto idx = [&](int i, int j) { return index[j][i]; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // (A spring starts at a simulated node, as the download requires: ring-ring springs are left out of the
      // board layout, they never act on the patch.)
      auto edge = [&](int i2, int j2) {
        if (free_first && ring(i, j) && ring(i2, j2)) return;
        if (free_first && ring(i, j)) spring(idx(i2, j2), idx(i, j));
        else spring(idx(i, j), idx(i2, j2));
      };
      if (i + 1 < nx) edge(i + 1, j);
      if (j + 1 < ny) edge(i, j + 1);
      if (i + 1 < nx && j + 1 < ny) edge(i + 1, j + 1);
    }
  }
  int faces = 0;
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      note(p.add_face(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), 0.0f, faces++));
      note(p.add_face(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1), 0.0f, faces++));
    }
  }
  // Inside the cell left of the middle, in its lower face (away from the diagonal).
  const int ci = nx / 2 - 1, cj = ny / 2 - 1;
  return V{kSpacing * (static_cast<float>(ci) + 0.6f), kSpacing * (static_cast<float>(cj) + 0.3f), 0.0f};
}

}  // namespace

CoreContactEngine::Store& CoreContactEngine::storage() {
  // Zero-initialised: the two 64-node patches (~35 KB) sit in .bss, not in .data.
  static Store store;
  return store;
}

void CoreContactEngine::configure(int nodes, LoopVariant variant, bool stiff, core::ForceRendering rendering) {
  stiff_ = stiff;
  const Material m = stiff ? kStiff : kNormal;
  if (!store_.begin(++generation_).ok()) return;
  centre_ = build_sheet(store_.back(), [&](const core::Status& st) { (void)store_.note(st); }, nodes, m, false);
  (void)store_.publish();

  core::TechniqueParams<float> prm{};
  prm.technique = core::Technique::kStickyNode;
  prm.rendering = rendering;
  switch (variant) {
    case LoopVariant::kFullLoop50:
      break;
    case LoopVariant::kOnePass50:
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
    case LoopVariant::kBudget4Lean:
    case LoopVariant::kBudget3Lean:
    case LoopVariant::kBudget2Lean:
    case LoopVariant::kBudget2Inner:
      prm.propagation = variant == LoopVariant::kBudget2Inner ? core::Propagation::kInnerFirst
                                                              : core::Propagation::kOnePassPerIteration;
      prm.max_iterations = 1;
      prm.node_budget = variant == LoopVariant::kBudget4Lean ? 4 : (variant == LoopVariant::kBudget3Lean ? 3 : 2);
      prm.snap_held = true;
      prm.relax.lean = true;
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
  tick_.reset();
  (void)tick_.set_params(prm);
  reset_totals();
}

V CoreContactEngine::tip(unsigned k) const { return press_point(k, centre_, stiff_); }

V press_point(unsigned k, const V& centre, bool stiff) {
  const unsigned phase = k % 400u;  // 40 ms period at 10 kHz
  const unsigned tri = phase < 200u ? phase : 400u - phase;
  const float lo = stiff ? 0.001f : 0.0005f;
  const float span = stiff ? 0.004f : 0.001f;
  const float depth = lo + span * static_cast<float>(tri) / 200.0f;
  return V{centre.x, centre.y, -depth};
}

bool BoardEngineBench::configure(int nodes, bool stiff, bool friction) {
  stiff_ = stiff;
  slide_ = friction;
  fw::PatchContactEngine::PatchT& p = engine_.begin_load();
  bool ok = true;
  centre_ = build_sheet(p, [&](const core::Status& st) { ok = ok && st.ok(); }, nodes, stiff ? kStiff : kNormal, true);
  if (!ok) {
    engine_.abandon_load();
    return false;
  }
  if (friction) {
    for (int f = 0; f < p.face_count; ++f) p.face_friction[f] = 0.3f;
  }
  int board = 0;
  for (int i = 0; i < p.node_count; ++i) board += p.fixed[i] ? 0 : 1;
  fw::PatchMeta meta;
  meta.patch_id = static_cast<std::uint8_t>(++generation_);
  meta.contact_face = 0;
  meta.board_nodes = board;
  meta.ring_nodes = p.node_count - board;
  // The ring flag of a downloaded patch comes from its position after the board nodes (PatchDownload sets it).
  return engine_.commit(meta).ok();
}

V BoardEngineBench::tip(unsigned k) const {
  V t = press_point(k, centre_, stiff_);
  if (slide_) {
    const unsigned phase = k % 400u;
    const unsigned tri = phase < 200u ? phase : 400u - phase;
    t.x += 0.0002f * (static_cast<float>(tri) / 100.0f - 1.0f);
  }
  return t;
}

fw::ContactResult CoreContactEngine::step(const fw::ToolState& tool, float dt) {
  (void)tick_.take_pending(store_);
  if (!store_.has_active() || !core::usable_tool_pose(tool.point, tool.axis)) return fw::no_contact();
  if (!(dt == tick_.params().dt)) (void)tick_.set_dt(dt);
  tick_.input().tool_point = tool.point;
  const core::TickResult<float> o = tick_.tick(store_.active(), tool.axis);
  total_iterations_ += static_cast<unsigned>(o.iterations);
  total_passes_ += static_cast<unsigned>(o.passes);
  last_normal_ = o.normal;
  return fw::ContactResult{o.force, o.in_contact, o.normal, o.events, o.face, 0.0f, tool.point, 1.0f, 1.0f};
}

}  // namespace hapticsim::bench
