// Compiled for the Cortex-M4F by the firmware_core_cross_compile test: includes every core header
// and instantiates the float code paths the board uses, with the board's default capacities.
#include "core/board_tick.hpp"
#include "core/closest_point.hpp"
#include "core/contact_technique.hpp"
#include "core/face_tracking.hpp"
#include "core/features.hpp"
#include "core/haptic_force.hpp"
#include "core/inlining.hpp"
#include "core/line_triangle.hpp"
#include "core/motion_box.hpp"
#include "core/patch.hpp"
#include "core/patch_store.hpp"
#include "core/patch_relaxation.hpp"
#include "core/push_face.hpp"
#include "core/scalar.hpp"
#include "core/spring_force.hpp"
#include "core/status.hpp"
#include "core/tool.hpp"
#include "core/vec3.hpp"

namespace hc = hapticsim::core;

using BoardPatch = hc::Patch<float>;
static BoardPatch g_patch;
static hc::ContactState<float, BoardPatch::kMaxNodes> g_state;
static hc::MotionHistory<float> g_motion;

extern "C" float hapticsim_core_cross_tick(float x, float y, float z) {
  hc::Tool<float, 2> tool;
  tool.kind = hc::ToolKind::kCuttingTool;
  tool.points[0] = {x, y, z};
  if (!tool.normalise().ok()) return -1.0f;
  g_motion.update(tool.points[0], 1e-4f);
  const hc::Aabb<float> box = hc::motion_box(tool.points[0], g_motion.velocity, hc::MotionBoxParams<float>{});
  if (!box.contains(tool.points[0])) return -2.0f;
  const auto tr = hc::track_face(g_patch, g_state.face < 0 ? 0 : g_state.face, tool.points[0], tool.axis, true,
                                 -1e-5f, 0.05f);
  if (!tr.hit) {
    g_state.release();
    return 0.0f;
  }
  hc::ContactInput<float> in;
  in.face = tr.face;
  for (int k = 0; k < 3; ++k) in.bary[k] = tr.h.bary[k];
  in.tool_point = tool.points[0];
  in.tool_velocity = g_motion.velocity;
  in.cutting_tool = true;
  in.cut_threshold = 2.0f;
  hc::TechniqueParams<float> prm;
  prm.technique = hc::Technique::kPushFace;
  prm.propagation = hc::Propagation::kOnePassPerIteration;
  const auto out = hc::method600(g_patch, g_state, in, prm);
  int displaced[BoardPatch::kMaxNodes];
  const int nd = hc::displaced_nodes(g_patch, 1e-6f, displaced, BoardPatch::kMaxNodes);
  return out.normal + hc::force_bar_fraction(out.normal, 5.0f) + static_cast<float>(nd);
}

// The board's one tick with a reduced feature set (sticky node only) and the lean configuration, through the
// patch store.
static hc::PatchStore<hc::Patch<float, 32, 128, 64>> g_store;
static hc::BoardTick<hc::Patch<float, 32, 128, 64>, hc::FeatureSet{false, false, false, false, false}> g_tick;

extern "C" float hapticsim_core_cross_board_tick(float x, float y, float z) {
  if (!g_store.has_active()) {
    if (!g_tick.set_params(hc::lean_sticky_params<float>(2), 1.0f).ok()) return -1.0f;
  }
  (void)g_tick.take_pending(g_store, 0);
  if (!g_store.has_active() || !hc::usable_tool_pose(hc::Vec3<float>{x, y, z}, hc::Vec3<float>{0.0f, 0.0f, 1.0f})) {
    return 0.0f;
  }
  g_tick.input().tool_point = {x, y, z};
  const auto o = g_tick.tick(g_store.active(), {0.0f, 0.0f, 1.0f});
  return o.normal + ((o.events & hc::kTickLeavingPatch) != 0 ? 1.0f : 0.0f);
}
