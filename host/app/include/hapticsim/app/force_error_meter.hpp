// The force error of a run: every board force report against a full-mesh reference at the same board tick.
//
// The reference is a second copy of the scene's physics (each body: the objects that connectors join) in which only the nodes the board's technique holds
// are held, at their streamed positions; every other node (the board's level-one nodes and ring included) is
// free and relaxes under method 300, converged further than the host's own propagation (0.1 nm per step). The
// held nodes and the combination of their forces are the core's block 610 and 650 (core/contact_technique.hpp,
// core/haptic_force.hpp): the sticky node nearest the tool line's crossing of the board's contact face on home
// positions ([0104], [0108]), or the three face nodes combined by core::default_combine. A board that renders
// only the normal component is compared with the reference's normal component.
//
// The board sends its force report and then the patch state of the same tick (or one a few ticks later, on a
// board whose loop runs faster than its streams); the report waits for that state. The board's force is the
// report's commanded force (what the hand feels). A report whose commanded force differs from the technique's
// request beside it (the safety stage clamped, slewed or ramped it) would compare the safety stage, not the
// technique, with the reference: it is left out and counted (force_skipped) like those while cutting ([0112]: the
// cut's give) or saturated. The force step at each hand-off is the first report after the new patch streams
// against the last one before it was sent.
#pragma once
#include <array>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "hapticsim/app/capabilities.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/patch_manager.hpp"
#include "hapticsim/app/run_stats.hpp"
#include "protocol/spec_messages.hpp"

namespace hapticsim::app {

class ForceErrorMeter {
 public:
  static constexpr double kMinDisplacement = 1e-10;  // m per step below which a reference node stops ([0060])
  static constexpr int kSettleSteps = 64;            // reference steps when the held set changes
  static constexpr std::uint16_t kAlignTicks = 20;   // board ticks between a report and its patch state, at most

  // Builds the reference physics when the scene has contact. `force_log`: a CSV of every aligned sample
  // (empty: none; SessionError when it cannot be written).
  // `physics`: the host's decided propagation (integrator and substeps after the scene's stability policy); the
  // reference runs the same with its own displacement threshold.
  ForceErrorMeter(mesh::Scene& scene, const Requirements& req, const physics::PropagationConfig& physics,
                  const std::string& force_log, RunStats& st);

  // Object o's topology changed: the reference follows the mesh through MeshPhysics::rebuild, walking out
  // from `changed` (the host physics' last_change of o); its own state stays outside the changed nodes.
  void rebuild(std::size_t o, std::span<const mesh::Index> changed);
  // The same from the whole mesh (MeshPhysics::rebuild_full: the reference takes the mesh's state everywhere).
  void rebuild_full(std::size_t o);
  void on_download(DownloadKind kind, std::uint8_t patch_id);
  void on_face_changed();
  void on_patch_state_of(std::uint8_t patch_id);  // a patch_state of this patch arrived
  // A force report; `tool_point`: the driven tool's latest sample (m), logged with it.
  void on_force(const protocol::ForceReport& fr, bool have_patch, const mesh::Vec3d& tool_point);

  // One reference step at board tick `tick` (the patch state just propagated) and, when the board's report of
  // that tick waits, one error sample. `positions`: the host physics of the patch's object.
  void step(std::uint16_t tick, double t, const PatchManager& patches, std::span<const mesh::Vec3d> positions,
            const mesh::Vec3d& tool_point, const mesh::Vec3d& tool_axis, bool tool_in_contact);

  [[nodiscard]] const std::array<double, 3>& last_force() const { return last_force_; }

 private:
  struct Held {
    std::array<std::uint32_t, 3> node{};
    std::array<double, 3> bary{};
    int count = 0;
  };
  [[nodiscard]] Held held_set(const mesh::Mesh& m, mesh::Index face, const mesh::Vec3d& tool_point,
                              const mesh::Vec3d& tool_axis) const;

  mesh::Scene& scene_;
  Requirements req_;
  RunStats& st_;
  physics::PropagationConfig config_;
  std::unique_ptr<MeshPhysics> ref_;
  std::ofstream log_;
  const char* event_ = "";

  std::array<double, 3> last_force_{};
  bool pending_ = false;
  std::uint16_t pending_tick_ = 0;
  std::uint8_t pending_flags_ = 0;
  bool pending_limited_ = false;  // the safety stage changed the technique's request
  std::array<double, 3> pending_f_{};
  double pending_fn_ = 0;
  mesh::Vec3d pending_point_{};
  Held ref_held_{};

  bool handoff_pending_ = false, handoff_running_ = false;
  std::uint8_t handoff_patch_ = 0;
  double force_before_ = 0;
};

}  // namespace hapticsim::app
