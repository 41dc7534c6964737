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
  mesh::Vec3d origin{};
};

class PatchBuilder {
 public:
  // Throws PatchError naming the face, the capacity and the count when the patch does not fit the
  // protocol's capacities (32 nodes, 128 springs, 64 faces, 32 ring nodes). O(patch), allocation
  // only while the work vectors grow.
  BuiltPatch build(const mesh::Mesh& m, const contact::PatchRegion& region, const PatchSpec& spec);
  // The same with the region selected here (O(N + E) set-up per call: for tests and one-off builds).
  BuiltPatch build(const mesh::Mesh& m, mesh::Index contact_face, const PatchSpec& spec);

 private:
  std::vector<mesh::Index> faces_scratch_;
  std::vector<std::int32_t> local_;  // mesh node -> patch index (board k, ring n + k), -1 elsewhere
};

}  // namespace hapticsim::app
