#include "hapticsim/app/state_feed.hpp"

#include "hapticsim/dds/state_publisher.hpp"

namespace hapticsim::app {
namespace hp = hapticsim::protocol;

namespace {
hapticsim_dds_Vec3f v3f(double x, double y, double z) {
  return {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
}
std::uint64_t ns(double t) { return static_cast<std::uint64_t>(t * 1e9); }
}  // namespace

void StateFeed::topology() {
  if (dds_ == nullptr) return;
  if (published_) ++revision_;
  published_ = true;
  for (std::size_t o = 0; o < scene_.objects.size(); ++o) {
    const auto& m = scene_.objects[o].mesh;
    std::vector<std::uint32_t> tri;
    tri.reserve(3 * m.face_count());
    for (const auto& f : m.face_nodes) tri.insert(tri.end(), f.begin(), f.end());
    // The home positions with the triangles: a cut's new nodes have homes no position stream shows.
    std::vector<float> home;
    home.reserve(3 * m.home.size());
    for (const auto& h : m.home) {
      home.insert(home.end(), {static_cast<float>(h.x), static_cast<float>(h.y), static_cast<float>(h.z)});
    }
    dds_->publish_topology(static_cast<std::uint32_t>(o), scene_.objects[o].name, revision_,
                           static_cast<std::uint32_t>(m.node_count()), tri, home);
  }
}

void StateFeed::tool(const hp::ToolState& ts, double t, bool driven, std::int32_t contact_face) {
  if (dds_ == nullptr || (driven && t - last_tool_ < 0.01)) return;
  if (driven) last_tool_ = t;
  hapticsim_dds_ToolState s{};
  s.tool_id = ts.tool;
  s.sim_time_ns = ns(t);
  s.point = v3f(ts.point[0], ts.point[1], ts.point[2]);
  s.axis = v3f(ts.axis[0], ts.axis[1], ts.axis[2]);
  s.jaw = ts.jaw;
  s.in_contact = (ts.flags & hp::tool_flags::kInContact) != 0;
  s.contact_face = contact_face;
  dds_->publish_tool(s);
}

void StateFeed::force(const hp::ForceReport& fr, double t) {
  if (dds_ == nullptr) return;
  hapticsim_dds_ForceState s{};
  s.tool_id = fr.tool;
  s.sim_time_ns = ns(t);
  s.force = v3f(fr.force[0], fr.force[1], fr.force[2]);
  s.normal = fr.normal;
  s.bar = static_cast<float>(core::norm(mesh::Vec3d{fr.force[0], fr.force[1], fr.force[2]}));
  dds_->publish_force(s);
}

void StateFeed::contact(const hp::ContactEvent& ce, double t, std::uint32_t object, std::int32_t face,
                        const mesh::Vec3d& point) {
  if (dds_ == nullptr) return;
  hapticsim_dds_ContactEvent s{};
  s.tool_id = ce.tool;
  s.sim_time_ns = ns(t);
  switch (ce.kind) {
    case hp::ContactKind::kContactMade: s.kind = hapticsim_dds_CONTACT_START; break;
    case hp::ContactKind::kFaceChanged: s.kind = hapticsim_dds_CONTACT_FACE_CHANGED; break;
    case hp::ContactKind::kLeavingPatch: s.kind = hapticsim_dds_CONTACT_LEAVING_PATCH; break;
    case hp::ContactKind::kContactLost: s.kind = hapticsim_dds_CONTACT_LOST; break;
  }
  s.object_id = object;
  s.face = face;
  s.point = v3f(point.x, point.y, point.z);
  dds_->publish_contact(s);
}

void StateFeed::cut(const hp::CutEvent& ce, double t, std::uint32_t object, std::int32_t face, const mesh::Vec3d& point) {
  if (dds_ == nullptr) return;
  hapticsim_dds_CutEvent s{};
  s.tool_id = ce.tool;
  s.sim_time_ns = ns(t);
  switch (ce.kind) {
    case hp::CutKind::kThresholdCrossed: s.kind = hapticsim_dds_CUT_THRESHOLD_CROSSED; break;
    case hp::CutKind::kCutStart: s.kind = hapticsim_dds_CUT_START; break;
    case hp::CutKind::kFaceTransition: s.kind = hapticsim_dds_CUT_FACE_TRANSITION; break;
    case hp::CutKind::kCutStop: s.kind = hapticsim_dds_CUT_STOP; break;
  }
  s.object_id = object;
  s.face = face;
  s.point = v3f(point.x, point.y, point.z);
  dds_->publish_cut(s);
}

void StateFeed::patch(const BuiltPatch& p, std::size_t object, double t) {
  if (dds_ == nullptr) return;
  dds::BoardPatchSample s;
  s.tool_id = 0;
  s.sim_time_ns = ns(t);
  s.patch_id = p.msg.patch_id;
  s.object_id = static_cast<std::uint32_t>(object);
  s.revision = revision_;
  s.contact_face = p.msg.contact_face < p.faces.size() ? static_cast<std::int32_t>(p.faces[p.msg.contact_face]) : -1;
  s.faces = p.faces;  // mesh::Index is the IDL's uint32
  s.nodes = p.board_nodes;
  s.ring_nodes = p.ring_nodes;
  dds_->publish_patch(s);
}

void StateFeed::periodic(double t, MeshPhysics& physics, const DeviceStatus& device) {
  if (dds_ == nullptr) return;
  if (t - last_positions_ >= 1.0 / 60.0) {
    last_positions_ = t;
    for (std::size_t o = 0; o < physics.object_count(); ++o) {
      const auto p = physics.positions(o);
      xyz_.resize(3 * p.size());
      for (std::size_t i = 0; i < p.size(); ++i) {
        xyz_[3 * i] = static_cast<float>(p[i].x);
        xyz_[3 * i + 1] = static_cast<float>(p[i].y);
        xyz_[3 * i + 2] = static_cast<float>(p[i].z);
      }
      dds_->publish_positions(static_cast<std::uint32_t>(o), revision_, ns(t), xyz_);
    }
  }
  if (t - last_status_ >= 0.5) {
    last_status_ = t;
    dds_->publish_device(0, ns(t), device.identity, device.state, device.faults, static_cast<float>(device.loop_hz),
                         static_cast<float>(device.stream_hz), static_cast<float>(device.bus_load), device.link_ready);
  }
}

}  // namespace hapticsim::app
