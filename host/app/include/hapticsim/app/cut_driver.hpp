// Cuts in the running host ([0112]-[0127], Figs. 18A-19H): host/cutting's face subdivision, one CutSession per
// cuttable object (a material with a cut threshold) when the driven tool cuts; nothing otherwise.
//   begin():   the board's cut_start (or face_transition) on the face under its tool point;
//   advance(): every tool sample that moved 0.2 mm while the board reports cutting (shorter steps are merged
//              with the next: the same cut path with fewer mesh syncs); while the board's cutting flag is off
//              (without its cut_stop) nothing is cut, and kStopGrace of it or kStopReach of tool motion ends the
//              cut (a re-downloaded patch restarts the board's cut decision, so a moment without the flag is
//              normal right after one, and the stroke goes on when it returns);
//   end():     contact lost, or the board's cut_stop (stop()).
// A patch download restarts the board's cut decision ([0112]: its threshold crossing is per patch), so for a grace
// time after each download the board's cut_stop and its missing cutting flag do not end the cut, and a cut_start
// on the patch sent because a cut ended does not begin another: one stroke stays one cut across re-downloads and
// hand-offs.
// Each returns whether the object's topology changed; the caller then rebuilds what depends on it.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "hapticsim/app/capabilities.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/run_stats.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::app {

class CutDriver {
 public:
  CutDriver(mesh::Scene& scene, MeshPhysics& physics, const Requirements& req, RunStats& st);

  [[nodiscard]] bool cuttable(std::size_t o) const { return o < cut_.size() && cut_[o] != nullptr; }
  [[nodiscard]] bool active(std::size_t o) const { return cuttable(o) && cut_[o]->active(); }

  // The board's cut_start at time t. Refused (and counted) right after a cut that the board's cut_stop ended,
  // while the patch sent for it restarts the board's decision.
  bool begin(std::size_t o, mesh::Index face, const mesh::Vec3d& tool_point, double t);
  bool advance(std::size_t o, bool board_cutting, const mesh::Vec3d& tool_point, double t);
  // The board's cut_stop at time t: ends the cut unless a download restarted the board's decision just before.
  bool stop(std::size_t o, double t);
  // Ends the running cut; `why` goes to the log.
  bool end(std::size_t o, const char* why);
  // A patch went to the board at time t.
  void note_download(double t) { last_download_ = t; }

  static constexpr double kRestartGrace = 0.15;  // s after a download in which the board's cut decision restarts
  static constexpr double kStopGrace = 1.0;      // s without the board's cutting flag that end the stroke
  static constexpr double kStopReach = 3e-3;     // m the tool moves without the board's cutting flag: the same

  // Measures the incision into the run's statistics (RunStats::cut_lips ...): at the end of the run.
  void measure_incision();

  // The nodes the last call created or moved: the originally displaced nodes of method 300 ([0115]).
  [[nodiscard]] std::span<const mesh::Index> displaced_nodes(std::size_t o) const;
  // The faces of the running cut's region (the patch goes there when the tool is over none).
  [[nodiscard]] std::span<const mesh::Index> current_faces(std::size_t o) const;

 private:
  // The counts the physics and search were built for differ from the mesh's, or the call made transitions.
  bool changed(std::size_t o, std::size_t faces_before, std::size_t nodes_before, std::size_t transitions) const;
  // The running cut has ended (or left the mesh): counts it as made if it made a face transition.
  void count_made();

  mesh::Scene& scene_;
  MeshPhysics& physics_;
  RunStats& st_;
  std::vector<std::unique_ptr<cutting::CutSession>> cut_;
  std::vector<std::size_t> nodes_before_;  // each object's node count before any cut
  std::vector<std::vector<std::array<mesh::Vec3d, 3>>> home_surface_;  // each cuttable object's home faces, uncut
  std::uint64_t transitions_at_begin_ = 0;
  mesh::Vec3d last_point_{};
  double not_cutting_since_ = -1;  // when the board's cutting flag went off in the running cut (-1: it is on)
  mesh::Vec3d not_cutting_at_{};   // the tool point then
  bool changed_in_cut_ = false;  // the running cut changed the topology: its end is published again
  double last_download_ = -1e9;
  double last_end_ = -1e9;  // when the board's cut_stop last ended a cut
};

}  // namespace hapticsim::app
