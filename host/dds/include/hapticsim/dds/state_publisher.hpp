// Publishes the simulator's state on Cyclone DDS: mesh topology (on change), mesh positions (display rate),
// tool state, force, contact and cut events, device status, the board's current patch. Topic types: protocol/dds/hapticsim_topics.idl.
//
// Configuration: the loopback-only XML compiled in from host/dds/config/cyclonedds-loopback.xml unless the
// caller passes another configuration (XML text or file://URI), e.g. the documented lab-network one.
// QoS: topology reliable + transient-local keep-last 1 (a late viewer still gets it); positions best effort
// keep-last 1 (only the newest frame matters); events reliable keep-last 64; tool, force and status best effort;
// the board patch as the topology (a late viewer still gets the current one).
//
// Cost: each publish_* call serialises one sample (O(size)); no allocation by this class after creation other
// than Cyclone's own serialisation buffers.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "hapticsim_topics.h"

namespace hapticsim::dds {

struct PublisherOptions {
  uint32_t domain_id = 0;
  std::string config;  // empty: the compiled-in loopback configuration; else XML text or file://path
  // Topics to create: leave out what a scene does not use.
  bool mesh = true;
  bool tools = true;
  bool events = true;
  bool device = true;
};

// Topic names, shared with the Python side (tools/hapticsim/dds/topics.py).
inline constexpr const char* kTopicMeshTopology = "hapticsim_mesh_topology";
inline constexpr const char* kTopicMeshPositions = "hapticsim_mesh_positions";
inline constexpr const char* kTopicToolState = "hapticsim_tool_state";
inline constexpr const char* kTopicForce = "hapticsim_force";
inline constexpr const char* kTopicContactEvent = "hapticsim_contact_event";
inline constexpr const char* kTopicCutEvent = "hapticsim_cut_event";
inline constexpr const char* kTopicDeviceStatus = "hapticsim_device_status";
inline constexpr const char* kTopicBoardPatch = "hapticsim_board_patch";

// The board's patch as mesh indices (BoardPatch in the IDL).
struct BoardPatchSample {
  uint8_t tool_id = 0;
  uint64_t sim_time_ns = 0;
  uint8_t patch_id = 0;
  uint32_t object_id = 0;
  uint32_t revision = 0;
  int32_t contact_face = -1;
  std::span<const uint32_t> faces, nodes, ring_nodes;
};

class StatePublisher {
 public:
  // Creates the domain (if this process has not yet), the participant, the topics and writers.
  // Returns null and sets *error (naming the DDS call and its return code) on failure.
  static std::unique_ptr<StatePublisher> create(const PublisherOptions& options, std::string* error);
  ~StatePublisher();
  StatePublisher(const StatePublisher&) = delete;
  StatePublisher& operator=(const StatePublisher&) = delete;

  // Each returns false when the topic was not enabled or the write failed.
  // home_xyz: node_count * 3 home positions (m), or empty.
  bool publish_topology(uint32_t object_id, const std::string& name, uint32_t revision, uint32_t node_count,
                        std::span<const uint32_t> triangles, std::span<const float> home_xyz = {});
  bool publish_positions(uint32_t object_id, uint32_t revision, uint64_t sim_time_ns, std::span<const float> xyz);
  bool publish_tool(const hapticsim_dds_ToolState& sample);
  bool publish_force(const hapticsim_dds_ForceState& sample);
  bool publish_contact(const hapticsim_dds_ContactEvent& sample);
  bool publish_cut(const hapticsim_dds_CutEvent& sample);
  bool publish_patch(const BoardPatchSample& sample);  // topic enabled with `mesh`
  bool publish_device(uint8_t device_id, uint64_t sim_time_ns, const std::string& identity, uint8_t state,
                      uint32_t faults, float loop_hz, float stream_hz, float bus_load, bool link_up);

  int32_t participant() const { return participant_; }
  // Number of matched subscriptions of the positions writer (for tests and the status line).
  int matched_position_readers() const;

 private:
  StatePublisher() = default;
  int32_t participant_ = 0;
  int32_t w_topology_ = 0, w_positions_ = 0, w_tool_ = 0, w_force_ = 0, w_contact_ = 0, w_cut_ = 0, w_device_ = 0, w_patch_ = 0;
};

}  // namespace hapticsim::dds
