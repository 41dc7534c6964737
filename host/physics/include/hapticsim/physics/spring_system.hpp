// The flat, data-oriented spring system the deformation engine works on: structure-of-arrays node
// data ([0043]-[0044]: position, home position, mass, per-node home spring constants), spring arrays
// ([0041]: the two nodes, k_s, k_d, rest length) and a CSR node -> spring adjacency so that the
// level-one-connected nodes of any node ([0052]) are one contiguous slice.
//
// Memory: O(nodes + springs), allocated once by build_spring_system(); nothing in the engine's hot
// loops allocates. Springs are sorted by (i, j) so a full sweep walks the node arrays almost in order.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "core/spring_force.hpp"
#include "core/vec3.hpp"

namespace hapticsim::physics {

using Vec3d = core::Vec3<double>;
using core::ForceLaw;
using Triangle = std::array<std::uint32_t, 3>;

// Every error the physics library reports on bad input or an impossible configuration. The message
// names the source, the field and element, the value and what was expected.
class PhysicsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Constants applied to every node and edge spring of a mesh (the "global" option of [0044]).
// Per-node home constants can be edited afterwards in SpringSystem::home_ks / home_kd.
struct Material {
  double node_mass = 1e-4;  // kg
  double edge_ks = 100.0;   // N/m (N/m^p for the power law)
  double edge_kd = 0.05;    // N s/m
  double home_ks = 20.0;    // N/m, home springs have rest length 0 ([0037], [0055])
  // N s/m: about critical damping of the slowest (home-spring) mode, 2 sqrt(k_home m); with the edge
  // dampers the response is overdamped (claim 9) and a poke settles in a few milliseconds.
  double home_kd = 0.09;
  // k_r of [0042]: edge rest length = k_r * |home_i - home_j|; below 1 the surface is under tension.
  double rest_ratio = 1.0;
  ForceLaw law = ForceLaw::kHooke;  // kPower selects the [0130] higher-power law
  double power = 2.0;               // exponent p of the power law
};

// A spring that is not a mesh edge: a mesh-connecting spring of [0130] (non-zero rest length),
// e.g. between the nested surfaces of a layered organ.
struct ExtraSpring {
  std::uint32_t i = 0;
  std::uint32_t j = 0;
  double ks = 0.0;
  double kd = 0.0;
  double rest = 0.0;
};

struct SpringSystem {
  // ---- nodes (structure of arrays, all of size node_count())
  std::vector<Vec3d> position;
  std::vector<Vec3d> prev_position;  // p(n-1): gives L(n-1) of equation (1)
  std::vector<Vec3d> velocity;
  std::vector<Vec3d> home;
  std::vector<double> mass;
  std::vector<double> inv_mass;
  std::vector<double> home_ks;
  std::vector<double> home_kd;
  // ---- springs (all of size spring_count())
  std::vector<std::uint32_t> spring_i;
  std::vector<std::uint32_t> spring_j;
  std::vector<double> ks;
  std::vector<double> kd;
  std::vector<double> rest;
  std::size_t edge_spring_count = 0;  // springs [edge_spring_count, end) are mesh-connecting springs
  // ---- adjacency: the springs of node n are adj_spring[adj_begin[n] .. adj_end[n]), adj_node holds the node
  // at the other end of each. Built as a CSR (adj_end[n] == adj_begin[n + 1]); a topology edit (add_spring,
  // retire_spring) changes only the lists of the spring's two ends: a list that outgrows its slot
  // (adj_capacity[n]) moves to the end of the arrays, so an edit never shifts the other nodes' lists.
  std::vector<std::uint32_t> adj_begin;
  std::vector<std::uint32_t> adj_end;
  std::vector<std::uint32_t> adj_capacity;
  std::vector<std::uint32_t> adj_spring;
  std::vector<std::uint32_t> adj_node;
  std::size_t adj_unused = 0;  // slots of the arrays no list holds (left by moved lists)
  // Springs retired by a topology edit: k_s = k_d = rest = 0, both ends the same node, in no list; reused
  // first by add_spring. Every loop over the spring arrays may count them (they add no force or energy).
  std::vector<std::uint32_t> retired;
  // ---- force law for every spring
  ForceLaw law = ForceLaw::kHooke;
  double power = 2.0;

  [[nodiscard]] std::size_t node_count() const { return position.size(); }
  [[nodiscard]] std::size_t spring_count() const { return spring_i.size(); }
  [[nodiscard]] std::uint32_t degree(std::uint32_t n) const { return adj_end[n] - adj_begin[n]; }
  [[nodiscard]] bool is_retired(std::uint32_t s) const { return spring_i[s] == spring_j[s]; }
  [[nodiscard]] core::SpringParams<double> spring_params(std::uint32_t s) const { return {ks[s], kd[s], rest[s]}; }
  [[nodiscard]] core::SpringParams<double> home_params(std::uint32_t n) const { return {home_ks[n], home_kd[n], 0.0}; }
};

// Builds the system from a node array and a triangle index array ([0039]): one edge spring per
// distinct triangle edge, one home spring per node, plus the given extra springs.
// Throws PhysicsError naming `source`, the array, the element index and the value for: non-finite
// positions, indices out of range, triangles that repeat a node, non-positive mass, negative or
// non-finite constants, extra springs that join a node to itself.
// Time O((T + E) log E), memory O(N + E).
SpringSystem build_spring_system(std::span<const Vec3d> positions, std::span<const Triangle> triangles,
                                 const Material& material, std::span<const ExtraSpring> extra = {},
                                 std::string_view source = "spring system");

// Appends `extra` to the spring arrays (after the edge springs); the caller checks them (validate)
// and rebuilds the adjacency. O(extra).
void append_springs(SpringSystem& sys, std::span<const ExtraSpring> extra);

// (Re)builds the CSR adjacency from spring_i / spring_j (retired springs left out). O(N + E). For builders
// that fill the arrays themselves (the hapticsim::mesh adapter).
void build_adjacency(SpringSystem& sys);

// ---- topology edits in place (a cut), each O(degree of the ends), never O(N) but for array growth:
// Appends `count` nodes at the origin, mass 1, no home spring, no springs; the caller sets their data.
void add_nodes(SpringSystem& sys, std::size_t count);
// A spring between distinct nodes i and j (a retired id reused, else appended), in both nodes' lists.
// Returns its id. Throws PhysicsError for i == j or an index out of range.
std::uint32_t add_spring(SpringSystem& sys, std::uint32_t i, std::uint32_t j, double ks, double kd, double rest);
// Takes spring s out of its nodes' lists and retires it (see SpringSystem::retired).
void retire_spring(SpringSystem& sys, std::uint32_t s);

// Puts every node back at home and at rest (p = p(n-1) = home, v = 0). O(N).
void reset_to_home(SpringSystem& sys);

// Checks the per-node and per-spring constants (after a caller edited them): finite, mass > 0,
// constants >= 0, power law exponent >= 1. Throws PhysicsError as build_spring_system does.
void validate(const SpringSystem& sys, std::string_view source = "spring system");

}  // namespace hapticsim::physics
