// Continuous cutting by face subdivision ([0113]-[0127], Figs. 18A-18D and 19A-19H).
//
// The host app drives one CutSession per cuttable mesh:
//   begin(face, point)  the cut decision became positive ([0112]) with the tool at `point` on `face`;
//   advance(tool)       the tool point moved; every face transition the straight move causes is cut;
//   end()               the decision became negative ([0117]): the current face is the end-cut face.
//
// How each face is cut. The face the cut starts in (start-cut face 700) is not changed until the
// tool leaves it ([0113]); then it becomes the fan of Fig. 18A (leaving through an edge) or 18B
// (through a node) around a new node D at the start point. Every face the tool enters is first
// assumed to be the end-cut face ([0118]): it becomes Fig. 18C (entered through an edge: new nodes
// E, F on the edge, tip D at the tool) or Fig. 18D (through a node, which splits into A and A'),
// and the tip D follows the tool while it stays in the face, re-created where the tool is (its home
// and the rest lengths of its springs are reset each time, [0114], [0119]). When the tool leaves the
// face while still cutting, the assumed end-cut face is converted to an intermediate-cut face
// ([0121]-[0127]): for Figs. 19A-19C, 19E-19G the tip becomes the exit point (D, D' are the two
// sides of it), for 19D and 19H (out through the element it came in by) D stays where the tool
// turned and is collapsed to one node. The conversion is computed directly as the figure's result
// (the "equivalent that yields the same topology" of the task), through LocalRemesher.
//
// Numerics and robustness (documented choices):
//  - Tool points are projected onto the plane of the current face (its corners' current positions).
//  - Crossings closer than `snap` (fraction of the edge) to a node go through the node, so no node
//    is created within snap * edge of another on an edge: slivers are AVOIDED, never merged later.
//    Tips and the start node keep barycentric coordinates >= tip_margin for the same reason.
//  - Leaving through a node picks the face around it that contains the direction of travel.
//  - A tool that leaves through an open boundary (or an earlier cut, which is an open boundary)
//    ends the session there ("off mesh"); begin() close to a boundary edge or node starts the cut
//    from the boundary (as if entering the face from outside), so a cut can separate a piece.
//  - A move that would leave through the element the tool just came in by, without first moving
//    into the face, is clamped (no back-and-forth across one edge between non-coplanar faces);
//    at most max_transitions_per_advance transitions are made per advance().
//  - A cut that never leaves its start face changes nothing ([0113]).
// Cost: each transition is O(faces touched) = O(sum of degrees of the nodes involved), never O(mesh).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/cutting/local_remesh.hpp"

namespace hapticsim::cutting {

struct CutConfig {
  double snap = 0.1;             // 0 <= snap < 0.5, fraction of an edge
  double tip_margin = 0.05;      // 0 < margin < 1/3, minimum barycentric coordinate of a tip
  double min_angle_deg = 2.5;    // 0 <= a < 30: a tip moves toward its face's centroid rather than leave a face
                                 // around it with a smaller corner angle
  double boundary_start = 0.05;  // begin() this close (barycentric) to an open boundary starts from it
  std::uint32_t max_transitions_per_advance = 256;
  double node_mass_scale = 1.0;  // mass of a new node = scale * mean mass of the face's corners
  // Where the cut is drawn and where its new nodes rest. true: the tool's path is followed on the undeformed
  // (home) surface, the tool point projected onto each home face, and a new node's home is the home-surface
  // point at its barycentric coordinates in the face it splits, so the cut relaxes back to the surface and its
  // lips gape under the tissue's pre-tension ([0041]); the deformation under the tool does not bend the path.
  // false: the path is followed on the deformed surface and a node's home is where it is made (the literal
  // reading of [0115]: its home "may be" its creation position), so the cut stays where the tool pressed it.
  bool home_on_surface = true;
};
// Throws CutError naming the field ("cut.snap" ...), its value and the accepted range.
void validate(const CutConfig& c);

enum class Figure : std::uint8_t {
  kNoFigure = 0,
  k18A, k18B, k18C, k18D,
  k19A, k19B, k19C, k19D, k19E, k19F, k19G, k19H,
};
[[nodiscard]] const char* to_string(Figure f);

enum class Phase : std::uint8_t { kIdle = 0, kStartFace, kCutting, kOffMesh };

// One face transition (or, from begin()/end(), the entry from a boundary or the final state).
struct Transition {
  Figure left = Figure::kNoFigure;  // how the face left was cut (18A/18B, 19A-19H); kNoFigure for begin()
  Figure entered = Figure::kNoFigure;  // 18C/18D for the face entered; kNoFigure when the tool left the mesh
  bool through_node = false;
  Vec3d point{};                   // crossing point (m)
  Index crossing_node = kNone;     // the node at the crossing (one of its copies)
};

struct CutStats {
  std::uint64_t transitions = 0;
  std::uint64_t nodes_created = 0;  // new nodes, copies from splits included
  std::uint64_t faces_created = 0;  // net growth of the face count
  double length = 0;                // m, along the cut points (start, crossings, end)
};

class CutSession {
 public:
  // Keeps a reference to `m` (it must outlive the session and not be edited by others between
  // begin() and end()). Throws CutError for a bad configuration.
  explicit CutSession(Mesh& m, const CutConfig& cfg = {});

  // Throws CutError if a cut is running, `face` is not a face, or `point` is not finite.
  void begin(Index face, const Vec3d& point);
  // Returns the number of face transitions. Does nothing unless a cut is running.
  std::size_t advance(const Vec3d& tool);
  // Ends the cut; the current face stays as its assumed end-cut subdivision (18C/18D).
  void end();

  [[nodiscard]] Phase phase() const { return phase_; }
  [[nodiscard]] bool active() const { return phase_ == Phase::kStartFace || phase_ == Phase::kCutting; }
  // Transitions made by the last begin()/advance()/end() call.
  [[nodiscard]] std::span<const Transition> transitions() const { return transitions_; }
  // Nodes created or moved by the last call: the originally displaced nodes of method 300 ([0115]).
  [[nodiscard]] std::span<const Index> displaced_nodes() const { return displaced_; }
  // Faces moved by compaction in the last call (old id, new id), for callers holding face ids.
  [[nodiscard]] std::span<const NodePair> moved_faces() const { return moved_faces_; }
  // The face the tool is in: the start face, or the faces of the current assumed end-cut face.
  [[nodiscard]] std::span<const Index> current_faces() const { return region_; }
  [[nodiscard]] Index tip() const { return phase_ == Phase::kCutting ? ring_[0] : kNone; }
  [[nodiscard]] const CutStats& stats() const { return stats_; }
  // The cut polyline of the running or last cut, in the geometry it follows (homes, see
  // CutConfig::home_on_surface): the start node, every crossing, every turning point that stays a node (19D, 19H)
  // and the end point, in order; the points the cut's new edges join.
  [[nodiscard]] std::span<const Vec3d> path() const { return path_; }
  [[nodiscard]] const CutConfig& config() const { return cfg_; }

 private:
  enum class Entry : std::uint8_t { kStart, kEdge, kNode };
  struct Exit {
    bool node = false;
    int ring_index = -1;  // ring position of the node, or of the edge's first node
    double s = 0;         // parameter along the ring edge
    Vec3d pos{};   // current position
    Vec3d home{};  // home position (the same barycentric coordinates)
    Vec3d dir{};   // direction of travel, in the geometry the cut follows
  };

  using Bary = std::array<double, 3>;

  [[nodiscard]] std::array<Index, 3> frame() const;
  bool step_exit(const Vec3d& tool, Exit& ex);
  // The exit through edge k of frame() (or its node `corner`), at parameter s along it, in ring terms.
  [[nodiscard]] Exit exit_at(int k, bool node, int corner, double s, bool at_entry_point, const Vec3d& pos,
                             const Vec3d& home, const Vec3d& dir) const;
  // The smallest corner sine of the faces the left face is cut into by exit `ex` (start face: the fan around the
  // start node where start_point() puts it).
  [[nodiscard]] double exit_quality(const Exit& ex);
  // Where the start node goes when the tool leaves the start face by `ex` (ring position ri): the start point, or
  // toward the centroid when its fan would have a corner under min_angle; `quality` gets the fan's smallest sine.
  [[nodiscard]] Bary start_point(const Exit& ex, int ri, double* quality);
  [[nodiscard]] double want_sine() const;
  void transition(const Exit& ex);
  void place_tip(const std::array<double, 3>& bary);
  // The smallest corner sine of the faces around the tip (the current face's region).
  [[nodiscard]] double tip_quality() const;
  // A new node at `pos` whose home is `home` (or `pos`, see CutConfig::home_on_surface); the corners give its
  // mass and home spring.
  Index make_node(const Vec3d& pos, const Vec3d& home, const std::array<Index, 3>& corners);
  // The point the cut's geometry uses for node v: its home or its current position (CutConfig::home_on_surface).
  [[nodiscard]] const Vec3d& geo(Index v) const { return cfg_.home_on_surface ? m_.home[v] : m_.position[v]; }
  // Moves node v to `pos` with home `home` (or `pos`), at rest.
  void put(Index v, const Vec3d& pos, const Vec3d& home);
  EdgeMaterial face_material(Index f) const;
  void read_ring(Index tip, std::span<const Index> faces, std::size_t expect);
  bool choose_face_at_node(int ring_index, const Vec3d& dir, Index& face, int& chosen_index) const;
  void enter_from_boundary(Index face, int corner_or_edge, bool node, double s, const Vec3d& pos, const Vec3d& home);
  void note_point(const Vec3d& p);

  Mesh& m_;
  CutConfig cfg_;
  LocalRemesher remesher_;
  RemeshResult rr_;
  Phase phase_ = Phase::kIdle;
  Entry entry_ = Entry::kStart;
  std::vector<Index> region_;           // faces of the current face
  std::vector<Index> ring_;             // [D, r1..rn] (cutting) or the start face's corners
  std::array<double, 3> last_{};        // barycentric of the last tool point in frame()
  std::array<double, 3> start_bary_{};  // start point in the start face
  double t_entry_ = 0;                  // entry point along u->v (edge entry)
  bool moved_in_ = false;               // the tool has been inside the face off its entry element
  EdgeMaterial mat_{};
  bool have_point_ = false;
  Vec3d last_point_{};
  std::vector<Index> spare_nodes_;      // tips freed by a node exit at the boundary, reused later
  std::vector<Transition> transitions_;
  std::vector<Index> displaced_;
  std::vector<NodePair> moved_faces_;
  std::vector<Tri> tris_;
  std::vector<EdgeMaterial> mats_;
  std::vector<NodePair> cuts_;
  std::vector<Index> remove_;
  std::vector<Index> poly_;
  std::vector<Index> bnd_;
  std::vector<Vec3d> path_;
  std::vector<Vec3d> poly_geo_, start_geo_;  // polygon points for the fan and start-node quality
  CutStats stats_;
};

}  // namespace hapticsim::cutting
