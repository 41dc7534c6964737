// The board's local patch, from the host's side (DESIGN.md "Who does what"): which patch the board runs, when
// the next one goes, and the streams that belong to it.
//   - while no patch is on the board, method 500 on every tool sample: a face within `approach` ahead of the
//     tool point gets its patch downloaded before the tool touches it;
//   - in contact, once the face under the tool shares no node with the patch's contact face (the tool is one
//     face from the ring), the patch centred there is sent ahead of the edge; the board swaps at a tick
//     boundary. At most one hand-off per 100 ms: along a cut the two lips share no node and the line test
//     alternates between them;
//   - free again over a patch: a new patch when the tool is over another face far from it;
//   - the board's patch state (the board nodes' displacements) becomes the originally displaced nodes of
//     method 300 (block 310); ring positions go back as ring updates at the ring rate;
//   - flow control: downloads chosen by the tool's motion or the board's events (first, hand-off, leaving the
//     patch) are at least min_download_interval apart; one wanted sooner waits and the newest such wish is sent
//     when the interval has passed, so an event storm costs at most one download per interval; a leaving-patch
//     event whose face is the patch's own contact face sends nothing.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "hapticsim/app/board_link.hpp"
#include "hapticsim/app/capabilities.hpp"
#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/patch_builder.hpp"
#include "hapticsim/app/run_stats.hpp"
#include "hapticsim/app/scene_contact.hpp"

namespace hapticsim::app {

enum class DownloadKind : std::uint8_t { kFirst = 0, kHandoff = 1, kAgain = 2, kCut = 3 };
[[nodiscard]] const char* to_string(DownloadKind k);

struct PatchManagerConfig {
  double approach = 0.006;   // m ahead of a free tool point that gets a patch
  double reach = 0.02;       // m below the surface a free tool point still finds its face
  double ring_rate = 50.0;   // Hz of ring updates
  double handoff_window = 0.03;  // m either side of the tool point searched for the face under it in contact
  double min_handoff_interval = 0.1;  // s
  double min_download_interval = 0.05;  // s between downloads the motion or the board's events ask for
};

class PatchManager {
 public:
  using DownloadHook = std::function<void(DownloadKind kind, std::uint8_t patch_id)>;

  PatchManager(mesh::Scene& scene, MeshPhysics& physics, SceneContact& search, BoardLink& link, const Requirements& req,
               PatchManagerConfig cfg, RunStats& st);
  void on_download(DownloadHook hook) { hook_ = std::move(hook); }

  // Method 500 and the hand-off rules for one tool sample of the driven tool.
  void on_tool_sample(double t, const mesh::Vec3d& point, const mesh::Vec3d& axis, bool in_contact);
  // The board reports the tool under the surface beyond its patch: the patch around the face under it.
  void on_leaving_patch(double t, const mesh::Vec3d& point, const mesh::Vec3d& axis);
  // The board renders on patch face `face` now (contact made or face changed).
  void on_board_face(std::uint8_t patch_id, std::size_t face);
  // Sends the patch around mesh face `face` of `object`; false when it does not fit or the link refused it.
  bool download(std::size_t object, mesh::Index face, DownloadKind kind);
  // After a topology change: the old patch names nodes that no longer exist.
  void forget();
  // The patch again after a handshake (the board has none).
  void resend();

  // A patch_state slice; true when it completed an update of every board node (then displaced() holds them).
  bool on_patch_state(const protocol::PatchState& ps);
  // Ring positions to the board if the ring rate allows at t; true when sent.
  bool maybe_send_ring(double t);

  [[nodiscard]] bool has_patch() const { return have_; }
  [[nodiscard]] std::size_t object() const { return object_; }
  [[nodiscard]] const BuiltPatch& patch() const { return patch_; }
  [[nodiscard]] std::uint8_t patch_id() const { return patch_.msg.patch_id; }
  [[nodiscard]] mesh::Index board_face() const { return board_face_; }
  // Mesh face of patch face k, or kNone.
  [[nodiscard]] mesh::Index mesh_face(std::uint8_t patch_id, std::size_t k) const;
  [[nodiscard]] std::span<const std::uint32_t> displaced_ids() const { return displaced_ids_; }
  [[nodiscard]] std::span<const mesh::Vec3d> displaced() const { return displaced_; }

 private:
  [[nodiscard]] std::size_t shared_with_contact_face(mesh::Index f) const;
  // A download the motion or an event asked for, within the flow-control interval (see the file comment).
  void request(double t, std::size_t object, mesh::Index face, DownloadKind kind);

  mesh::Scene& scene_;
  MeshPhysics& physics_;
  SceneContact& search_;
  BoardLink& link_;
  Requirements req_;
  PatchManagerConfig cfg_;
  RunStats& st_;
  DownloadHook hook_;
  contact::PatchRegion region_;
  PatchBuilder builder_;
  std::string last_error_;
  std::string last_note_;  // the last trimmed patch's note (logged once while it repeats)

  bool have_ = false;
  BuiltPatch patch_;
  std::size_t object_ = 0;
  mesh::Index board_face_ = mesh::kNone;
  std::vector<mesh::Vec3d> ring_base_;  // absolute ring positions at download (ring deltas are relative to them)
  std::vector<std::uint32_t> displaced_ids_;
  std::vector<mesh::Vec3d> displaced_;  // absolute board node positions from the stream
  std::uint8_t next_patch_id_ = 1;
  std::uint8_t ring_seq_ = 0;
  double last_ring_sent_ = -1e9;
  double last_handoff_ = -1e9;
  double last_download_ = -1e9;
  struct Wanted {
    bool on = false;
    std::size_t object = 0;
    mesh::Index face = mesh::kNone;
    DownloadKind kind = DownloadKind::kFirst;
  } wanted_;
};

}  // namespace hapticsim::app
