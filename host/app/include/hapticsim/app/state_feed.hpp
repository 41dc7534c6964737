// What the running host tells viewers and recorders over Cyclone DDS (host/dds, topics in protocol/dds/): the
// topology of every object (at start and after each topology change), node positions at 60 Hz, the tool at
// up to 100 Hz, every force report, contact and cut event, the patch at every download (what the board holds:
// its nodes and ring as mesh indices, so a viewer draws the board's patch, not one rebuilt from the topology)
// and the device status at 2 Hz. Without a publisher
// (a scene without viewers) every call returns at once.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "hapticsim/app/mesh_physics.hpp"
#include "hapticsim/app/patch_builder.hpp"
#include "protocol/spec_messages.hpp"

namespace hapticsim::dds {
class StatePublisher;
}

namespace hapticsim::app {

struct DeviceStatus {
  std::string identity;
  std::uint8_t state = 0;
  std::uint16_t faults = 0;
  double loop_hz = 0, stream_hz = 0, bus_load = 0;
  bool link_ready = false;
};

class StateFeed {
 public:
  StateFeed(dds::StatePublisher* dds, const mesh::Scene& scene) : dds_(dds), scene_(scene) {}
  [[nodiscard]] bool on() const { return dds_ != nullptr; }

  void topology();  // every object's triangles, under a new revision
  void tool(const protocol::ToolState& ts, double t, bool driven, std::int32_t contact_face);
  void force(const protocol::ForceReport& fr, double t);
  void contact(const protocol::ContactEvent& ce, double t, std::uint32_t object, std::int32_t face,
               const mesh::Vec3d& point);
  void cut(const protocol::CutEvent& ce, double t, std::uint32_t object, std::int32_t face, const mesh::Vec3d& point);
  void periodic(double t, MeshPhysics& physics, const DeviceStatus& device);
  // The patch just downloaded to the board for the driven tool (tool 0), on `object` of the current topology.
  void patch(const BuiltPatch& p, std::size_t object, double t);

 private:
  dds::StatePublisher* dds_;
  const mesh::Scene& scene_;
  std::uint32_t revision_ = 0;
  bool published_ = false;
  double last_positions_ = -1e9, last_status_ = -1e9, last_tool_ = -1e9;
  std::vector<float> xyz_;
};

}  // namespace hapticsim::app
