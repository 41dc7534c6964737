#include "hapticsim/dds/state_publisher.hpp"

#include <dds/dds.h>

#include "hapticsim/dds/default_config.hpp"

namespace hapticsim::dds {
namespace {

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

enum class Kind { kTopology, kStream, kEvent };

QosPtr make_qos(Kind kind) {
  QosPtr q(dds_create_qos());
  switch (kind) {
    case Kind::kTopology:
      dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Kind::kStream:
      dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Kind::kEvent:
      dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 64);
      break;
  }
  return q;
}

std::string describe(const char* what, dds_return_t rc) {
  return std::string(what) + " failed: " + dds_strretcode(rc) + " (" + std::to_string(rc) + ")";
}

}  // namespace

std::unique_ptr<StatePublisher> StatePublisher::create(const PublisherOptions& options, std::string* error) {
  const std::string config = options.config.empty() ? std::string(kLoopbackConfigXml) : options.config;
  const dds_entity_t domain = dds_create_domain(options.domain_id, config.c_str());
  // PRECONDITION_NOT_MET: this process created the domain already (its configuration stays in force).
  if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET) {
    if (error) *error = describe("dds_create_domain", domain);
    return nullptr;
  }
  std::unique_ptr<StatePublisher> p(new StatePublisher());
  p->participant_ = dds_create_participant(options.domain_id, nullptr, nullptr);
  if (p->participant_ < 0) {
    if (error) *error = describe("dds_create_participant", p->participant_);
    p->participant_ = 0;
    return nullptr;
  }
  struct Spec {
    bool enabled;
    const dds_topic_descriptor_t* desc;
    const char* name;
    Kind kind;
    dds_entity_t* writer;
  };
  const Spec specs[] = {
      {options.mesh, &hapticsim_dds_MeshTopology_desc, kTopicMeshTopology, Kind::kTopology, &p->w_topology_},
      {options.mesh, &hapticsim_dds_MeshPositions_desc, kTopicMeshPositions, Kind::kStream, &p->w_positions_},
      {options.tools, &hapticsim_dds_ToolState_desc, kTopicToolState, Kind::kStream, &p->w_tool_},
      {options.tools, &hapticsim_dds_ForceState_desc, kTopicForce, Kind::kStream, &p->w_force_},
      {options.events, &hapticsim_dds_ContactEvent_desc, kTopicContactEvent, Kind::kEvent, &p->w_contact_},
      {options.events, &hapticsim_dds_CutEvent_desc, kTopicCutEvent, Kind::kEvent, &p->w_cut_},
      {options.device, &hapticsim_dds_DeviceStatus_desc, kTopicDeviceStatus, Kind::kStream, &p->w_device_},
      {options.mesh, &hapticsim_dds_BoardPatch_desc, kTopicBoardPatch, Kind::kTopology, &p->w_patch_},
  };
  for (const Spec& s : specs) {
    if (!s.enabled) continue;
    const dds_entity_t topic = dds_create_topic(p->participant_, s.desc, s.name, nullptr, nullptr);
    if (topic < 0) {
      if (error) *error = describe((std::string("dds_create_topic ") + s.name).c_str(), topic);
      return nullptr;
    }
    const QosPtr qos = make_qos(s.kind);
    const dds_entity_t w = dds_create_writer(p->participant_, topic, qos.get(), nullptr);
    if (w < 0) {
      if (error) *error = describe((std::string("dds_create_writer ") + s.name).c_str(), w);
      return nullptr;
    }
    *s.writer = w;
  }
  return p;
}

StatePublisher::~StatePublisher() {
  if (participant_ > 0) dds_delete(participant_);  // deletes topics and writers with it
}

bool StatePublisher::publish_topology(uint32_t object_id, const std::string& name, uint32_t revision,
                                      uint32_t node_count, std::span<const uint32_t> triangles,
                                      std::span<const float> home_xyz) {
  if (w_topology_ <= 0) return false;
  hapticsim_dds_MeshTopology s{};
  s.object_id = object_id;
  s.name = const_cast<char*>(name.c_str());  // the C binding's string type is char*; it is only read
  s.revision = revision;
  s.node_count = node_count;
  s.triangles._maximum = static_cast<uint32_t>(triangles.size());
  s.triangles._length = static_cast<uint32_t>(triangles.size());
  s.triangles._buffer = const_cast<uint32_t*>(triangles.data());
  s.triangles._release = false;
  s.home_xyz._maximum = static_cast<uint32_t>(home_xyz.size());
  s.home_xyz._length = static_cast<uint32_t>(home_xyz.size());
  s.home_xyz._buffer = const_cast<float*>(home_xyz.data());
  s.home_xyz._release = false;
  return dds_write(w_topology_, &s) == DDS_RETCODE_OK;
}

bool StatePublisher::publish_positions(uint32_t object_id, uint32_t revision, uint64_t sim_time_ns,
                                       std::span<const float> xyz) {
  if (w_positions_ <= 0) return false;
  hapticsim_dds_MeshPositions s{};
  s.object_id = object_id;
  s.revision = revision;
  s.sim_time_ns = sim_time_ns;
  s.xyz._maximum = static_cast<uint32_t>(xyz.size());
  s.xyz._length = static_cast<uint32_t>(xyz.size());
  s.xyz._buffer = const_cast<float*>(xyz.data());
  s.xyz._release = false;
  return dds_write(w_positions_, &s) == DDS_RETCODE_OK;
}

bool StatePublisher::publish_tool(const hapticsim_dds_ToolState& sample) {
  return w_tool_ > 0 && dds_write(w_tool_, &sample) == DDS_RETCODE_OK;
}
bool StatePublisher::publish_force(const hapticsim_dds_ForceState& sample) {
  return w_force_ > 0 && dds_write(w_force_, &sample) == DDS_RETCODE_OK;
}
bool StatePublisher::publish_contact(const hapticsim_dds_ContactEvent& sample) {
  return w_contact_ > 0 && dds_write(w_contact_, &sample) == DDS_RETCODE_OK;
}
bool StatePublisher::publish_cut(const hapticsim_dds_CutEvent& sample) {
  return w_cut_ > 0 && dds_write(w_cut_, &sample) == DDS_RETCODE_OK;
}

namespace {
// A sequence over the caller's array: the C binding's buffer type is non-const; the writer only reads it.
dds_sequence_uint32 view(std::span<const uint32_t> v) {
  dds_sequence_uint32 s{};
  s._maximum = s._length = static_cast<uint32_t>(v.size());
  s._buffer = const_cast<uint32_t*>(v.data());
  s._release = false;
  return s;
}
}  // namespace

bool StatePublisher::publish_patch(const BoardPatchSample& p) {
  if (w_patch_ <= 0) return false;
  hapticsim_dds_BoardPatch s{};
  s.tool_id = p.tool_id;
  s.sim_time_ns = p.sim_time_ns;
  s.patch_id = p.patch_id;
  s.object_id = p.object_id;
  s.revision = p.revision;
  s.contact_face = p.contact_face;
  s.faces = view(p.faces);
  s.nodes = view(p.nodes);
  s.ring_nodes = view(p.ring_nodes);
  return dds_write(w_patch_, &s) == DDS_RETCODE_OK;
}

bool StatePublisher::publish_device(uint8_t device_id, uint64_t sim_time_ns, const std::string& identity,
                                    uint8_t state, uint32_t faults, float loop_hz, float stream_hz, float bus_load,
                                    bool link_up) {
  if (w_device_ <= 0) return false;
  hapticsim_dds_DeviceStatus s{};
  s.device_id = device_id;
  s.sim_time_ns = sim_time_ns;
  s.identity = const_cast<char*>(identity.c_str());
  s.state = state;
  s.faults = faults;
  s.loop_hz = loop_hz;
  s.stream_hz = stream_hz;
  s.bus_load = bus_load;
  s.link_up = link_up;
  return dds_write(w_device_, &s) == DDS_RETCODE_OK;
}

int StatePublisher::matched_position_readers() const {
  if (w_positions_ <= 0) return 0;
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(w_positions_, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

}  // namespace hapticsim::dds
