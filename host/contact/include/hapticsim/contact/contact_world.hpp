// The host side of tool contact on one mesh: method 500 while a tool point is free (broad phase +
// line test on the whole mesh), then, in contact, the same core code the board runs: a region patch
// around the contact face (face, level-one nodes, springs to the fixed level-two ring), block 540
// face tracking and method 600 with the chosen technique, written back into the mesh.
//
// The seam to the physics engine (host/physics, method 300 beyond the patch): after every tick the
// world calls `propagate(displaced, mesh)` with the global ids of the patch nodes it moved (the
// "originally displaced nodes"); the engine propagates outward and may move any node, including
// the ring, whose positions the next tick reads back as the positions "the host sets". When contact
// ends the released nodes are passed the same way and returned in the result ([0106]). Without a
// callback the rest of the mesh stays where it is (the ring is rigid), which is what the board sees
// between two patch updates. PhysicsBridge (physics_bridge.hpp) is the callback that runs host/physics'
// method 300 there; FullMeshReference (full_mesh_reference.hpp) solves the whole mesh to equilibrium.
//
// On a face change ([0107]) the patch is re-centred on the new face and the constrained nodes are
// carried over by global id when they are free in the new patch, so block 610 may keep them ("a change
// in current contact face is not necessarily accompanied by a change in the current contact node").
//
// Several tool points (a grasper's jaws, [0085]) and several tools (the grasper and cautery of
// [0014]) are several ToolPointSessions on one world; each keeps its own patch and constrained
// nodes. Cost per tick in contact: O(patch) to sync and write back plus the technique's
// iterations; while free, one grid query. No allocation in steady state except patch rebuilds on
// face changes (vectors reused).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "core/contact_technique.hpp"
#include "core/motion_box.hpp"
#include "core/tool.hpp"
#include "hapticsim/contact/contact_search.hpp"
#include "hapticsim/contact/patch_region.hpp"
#include "hapticsim/contact/spring_mesh.hpp"

namespace hapticsim::contact {

// Large enough for irregular meshes (valence up to ~12); the board's default patch is smaller.
using RegionPatch = core::Patch<double, 256, 1024, 512>;

struct SessionParams {
  core::TechniqueParams<double> technique{};
  core::MotionBoxParams<double> box{};  // base_half_extent <= 0: use the mesh's longest edge
  double reach = 0.05;                  // m: deepest tool point still in contact along the axis
  double release_eps = 1e-9;            // m: displacement below which a released node is not reported
};

struct PointResult {
  bool in_contact = false;
  bool started = false;  // contact event this tick (block 530)
  bool ended = false;    // contact ended this tick (block 540 negative)
  std::int32_t face = -1;  // global contact face
  Vec3 intersection{};
  core::ContactOutput<double> out{};
  std::vector<std::int32_t> released;  // global ids handed to method 300 when contact ended
};

class ContactWorld;

// One tool point's contact state: free or in contact with its patch.
class ToolPointSession {
 public:
  explicit ToolPointSession(SessionParams p = {}) : prm_(p) {}
  bool in_contact() const { return in_contact_; }
  std::int32_t face() const { return face_; }
  const RegionPatch& patch() const { return *patch_; }
  const SessionParams& params() const { return prm_; }
  SessionParams& params() { return prm_; }
  // Global ids of the nodes held by the technique right now.
  std::vector<std::int32_t> constrained_nodes() const;

 private:
  friend class ContactWorld;
  SessionParams prm_;
  bool in_contact_ = false;
  std::int32_t face_ = -1;         // global
  int local_face_ = -1;
  std::unique_ptr<RegionPatch> patch_ = std::make_unique<RegionPatch>();
  core::ContactState<double, RegionPatch::kMaxNodes> st_{};
  core::MotionHistory<double> motion_{};
  std::vector<bool> ring_;                // patch nodes that are level-two ring nodes
  std::vector<std::int32_t> held_global_; // global ids this session holds (for the other sessions)
};

// Why the seam is called: after a tick in contact (`nodes` = the patch's free nodes, the originally
// displaced nodes) or when contact ended (`nodes` = the released nodes, [0106]).
enum class PropagateEvent : std::uint8_t { kInContact = 0, kReleased = 1 };

class ContactWorld {
 public:
  using Propagate = std::function<void(std::span<const std::int32_t> displaced, SpringMesh& mesh)>;
  using PropagateWithEvent =
      std::function<void(PropagateEvent event, std::span<const std::int32_t> nodes, SpringMesh& mesh)>;

  // Validates the mesh (std::invalid_argument naming `source`) and builds the broad phase.
  explicit ContactWorld(SpringMesh& mesh, const std::string& source = "mesh", double cell_size = 0);
  // The same on the host's one mesh: the face neighbourhoods (block 540) and node -> edge lists
  // (the region patch) come from host/mesh's half-spring navigation. `mesh` must be
  // spring_mesh_from(topology) (same nodes, faces and edge ids; checked).
  ContactWorld(SpringMesh& mesh, const mesh::Mesh& topology, const std::string& source = "mesh", double cell_size = 0);

  void set_propagate(Propagate p) { propagate_ = std::move(p); propagate_ev_ = {}; }
  // The seam with the reason of each call (a physics bridge holds the displaced nodes while in
  // contact and lets the released ones relax). Replaces a callback set by set_propagate.
  void set_propagate(PropagateWithEvent p) { propagate_ev_ = std::move(p); propagate_ = {}; }
  // Global ids of every node some session holds right now (the constrained nodes of all tool
  // points), in no particular order. O(1).
  std::span<const std::int32_t> held_nodes() const { return held_list_; }
  // The positions moved a lot (by the physics): rebuild the grid. O(N).
  void refit() { search_.refit(mesh_.current()); }

  // One tick for one tool point: tool point position, unit axis (tool point -> handle), tick dt.
  PointResult tick(ToolPointSession& s, const Vec3& tool_point, const Vec3& axis, double dt,
                   bool cutting_tool = false, double cut_threshold = 0);

  // All points of a tool (sessions.size() >= tool.point_count): the tool's force is the sum.
  struct ToolResult {
    Vec3 force{};
    double normal = 0;
    bool any_contact = false;
    bool cut = false;
    std::vector<PointResult> points;
  };
  template <int N>
  ToolResult tick_tool(std::span<ToolPointSession> sessions, const core::Tool<double, N>& tool, double dt) {
    ToolResult r;
    const bool cutting = tool.kind == core::ToolKind::kCuttingTool;
    for (int i = 0; i < tool.point_count && static_cast<std::size_t>(i) < sessions.size(); ++i) {
      PointResult p = tick(sessions[static_cast<std::size_t>(i)], tool.points[i], tool.axis, dt, cutting,
                           tool.cut_threshold);
      r.force += p.out.force;
      r.normal += p.out.normal;
      r.any_contact = r.any_contact || p.in_contact;
      r.cut = r.cut || p.out.cut;
      r.points.push_back(std::move(p));
    }
    return r;
  }

  const SpringMesh& mesh() const { return mesh_; }
  const ContactSearch& search() const { return search_; }

  // Builds `patch` around global face f from the one patch selection (patch_region.hpp): f's nodes and their
  // level-one nodes free, their other neighbours fixed (the ring), the springs touching a free node, the faces
  // among these nodes.
  // Returns the patch index of f. Throws std::length_error when the patch capacity is too small.
  int build_patch(std::int32_t f, RegionPatch& patch);

 private:
  void write_back(const RegionPatch& p);
  void release(ToolPointSession& s, PointResult& r);
  void init_common(const std::string& source);
  void hold(std::int32_t g);
  void unhold(std::int32_t g);
  void notify(PropagateEvent ev, std::span<const std::int32_t> nodes);

  SpringMesh& mesh_;
  ContactSearch search_;
  Propagate propagate_;
  PropagateWithEvent propagate_ev_;
  std::vector<std::int32_t> held_list_;
  PatchRegionFinder region_finder_;
  PatchRegion region_;
  std::vector<std::int32_t> local_;                   // global -> patch index, -1 outside
  std::vector<std::int32_t> scratch_;
  // How many sessions hold each node: a node another tool point holds is fixed in this patch, so
  // two points (a grasper's jaws, two tools) never drag each other's constrained nodes.
  std::vector<std::uint8_t> held_by_;
};

}  // namespace hapticsim::contact
