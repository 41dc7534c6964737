// The local patch the board runs, as a patch_download (DESIGN.md "Who does what"): the region of
// host/contact's one patch selection (patch_region.hpp: the contact face, its level-one-connected nodes
// ([0052]) with every spring among them and their home springs, the springs to the level-two ring, whose far
// ends the board holds where the host says) encoded for the wire. Positions travel relative to an origin at
// the contact face so they fit the protocol's +-0.327 m fixed point.
#pragma once
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "hapticsim/mesh/mesh.hpp"
#include "hapticsim/contact/patch_region.hpp"
#include "protocol/spec_messages.hpp"

namespace hapticsim::app {

class PatchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PatchSpec {
  std::uint8_t patch_id = 0;
  std::uint16_t features = 0;      // feature_bits of the patch (technique, cutting, friction)
  double cut_threshold = 0;        // N, with cutting
  double friction = 0;             // with friction
  double cut_hysteresis = 0;       // with cutting: [0117], 0..0.99 (sent in 1 % steps)
  double cut_give = 0;             // with cutting: [0112], 0..1 (sent in 1 % steps)
  double spring_power = 0;         // [0130] power-law exponent of the patch's springs; 0: Hooke
  double return_scale = 0;         // claims 10-12, 40-44: return half-spring scale of the feedback; 0: net force
  // Mesh-connecting springs ([0130]) as the node's extra home stiffness per mesh node (N/m, N s/m; empty:
  // none; MeshPhysics::connector_load). The patch has no far end for them (it lies in another object), so
  // they are folded into the node's home spring: isotropic where a connector resists along its line only.
  // The force reference, which simulates the connectors, measures what that costs.
  std::span<const double> connector_ks{};
  std::span<const double> connector_kd{};
};

// The patch and how its entries map back to the mesh.
struct BuiltPatch {
  protocol::PatchDownload msg{};
  std::vector<mesh::Index> board_nodes;  // patch node k -> mesh node
  std::vector<mesh::Index> ring_nodes;   // ring entry k -> mesh node
  std::vector<mesh::Index> faces;        // patch face k -> mesh face
  // Patch node k's home as sent (absolute, m): the mesh's, or moved by the springs folded into it. The
  // board's patch_state displacements are relative to it.
  std::vector<mesh::Vec3d> homes;
  mesh::Vec3d origin{};
  // A region beyond the protocol's capacities, trimmed to fit: level-one nodes farthest from the contact
  // face held where the host says (sent as ring nodes), and level-two ring nodes dropped (their springs
  // folded into the home springs of the patch nodes they pulled on).
  std::size_t held_level_one = 0;
  std::size_t dropped_ring = 0;
};

class PatchBuilder {
 public:
  // Every contact face gets a patch within the protocol's capacities (32 nodes, 128 springs, 64 faces, 32
  // ring nodes; a high-valence node or a cut's fan exceeds them): beyond 32 nodes the level-one nodes farthest
  // from the contact face are held (sent as ring nodes, the held boundary moves inward); beyond 32 ring nodes
  // or 128 springs the ring nodes with the fewest springs into the patch are dropped, each dropped spring
  // (a, r) folded into a's home spring as a zero-rest spring anchored at r's position, of the stiffness the
  // spring has across its line (ks (1 - L / |d|): its exact force at the current positions, its stiffness out of
  // the surface; Hooke's linearisation under the power law). The contact face's corners are never held and their springs never
  // folded, so its home normal ([0095]) is the mesh's. Throws PatchError for a bad face or a contact face of
  // zero area on the wire. O(patch) when it fits, O(patch^2) when trimmed; allocation only while the work
  // vectors grow.
  BuiltPatch build(const mesh::Mesh& m, const contact::PatchRegion& region, const PatchSpec& spec);
  // The same with the region selected here (O(N + E) set-up per call: for tests and one-off builds).
  BuiltPatch build(const mesh::Mesh& m, mesh::Index contact_face, const PatchSpec& spec);

 private:
  // The region cut to the capacities (or `region` itself when it fits).
  const contact::PatchRegion& fit(const mesh::Mesh& m, const contact::PatchRegion& region, const mesh::Vec3d& centre,
                                  BuiltPatch& out);

  std::vector<mesh::Index> faces_scratch_;
  contact::PatchRegion trimmed_;
  std::vector<contact::RegionSpring> folded_;  // the dropped springs: a patch node, the dropped ring node
  std::vector<double> home_ks_, home_kd_;      // per patch node, folded springs included
  std::vector<std::int32_t> local_;  // mesh node -> patch index (board k, ring n + k), -1 elsewhere
};

}  // namespace hapticsim::app
