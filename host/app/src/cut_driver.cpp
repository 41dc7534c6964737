#include "hapticsim/app/cut_driver.hpp"

#include <cstdio>
#include <iostream>

namespace hapticsim::app {

namespace {
void log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }
}  // namespace

CutDriver::CutDriver(mesh::Scene& scene, MeshPhysics& physics, const Requirements& req, RunStats& st)
    : scene_(scene), physics_(physics), st_(st) {
  cut_.resize(scene_.objects.size());
  for (std::size_t o = 0; o < scene_.objects.size(); ++o) {
    // [0112]: only a cuttable material under a cutting tool gets the cutting subsystem.
    if (req.cutting && scene_.objects[o].material.cut_force_threshold > 0) {
      cut_[o] = std::make_unique<cutting::CutSession>(scene_.objects[o].mesh);
    }
  }
}

bool CutDriver::changed(std::size_t o, std::size_t faces_before, std::size_t nodes_before, std::size_t transitions) const {
  const auto& m = scene_.objects[o].mesh;
  const bool c = transitions > 0 || m.face_count() != faces_before || m.node_count() != nodes_before || physics_.stale(o);
  return c;
}

bool CutDriver::begin(std::size_t o, mesh::Index face, const mesh::Vec3d& tool_point) {
  if (!cuttable(o) || cut_[o]->active()) return false;  // a re-downloaded patch restarts the board's decision
  physics_.sync_mesh(o);
  const auto& m = scene_.objects[o].mesh;
  const std::size_t faces = m.face_count(), nodes = m.node_count();
  try {
    cut_[o]->begin(face, tool_point);
  } catch (const std::exception& e) {
    log(std::string("cut not started: ") + e.what());
    return false;
  }
  last_point_ = tool_point;
  samples_not_cutting_ = 0;
  ++st_.cuts_started;
  char buf[160];
  std::snprintf(buf, sizeof buf, "cut started on face %u at (%+.4f, %+.4f, %+.4f) m", static_cast<unsigned>(face),
                tool_point.x, tool_point.y, tool_point.z);
  log(buf);
  // begin() near an open boundary enters the face from outside at once (Figs. 18C/18D): a change.
  const bool c = changed(o, faces, nodes, 0);
  changed_in_cut_ = changed_in_cut_ || c;
  return c;
}

bool CutDriver::advance(std::size_t o, bool board_cutting, const mesh::Vec3d& tool_point, double t) {
  if (!active(o)) return false;
  if (board_cutting || t - last_download_ < kRestartGrace) {
    samples_not_cutting_ = 0;
  } else if (++samples_not_cutting_ >= 50) {
    return end(o);
  }
  if (core::norm(tool_point - last_point_) < 2e-4) return false;
  last_point_ = tool_point;
  physics_.sync_mesh(o);
  const auto& m = scene_.objects[o].mesh;
  const std::size_t faces = m.face_count(), nodes = m.node_count();
  std::size_t n = 0;
  try {
    n = cut_[o]->advance(tool_point);
  } catch (const std::exception& e) {
    log(std::string("cut advance failed, cut ended: ") + e.what());
    return end(o) || changed(o, faces, nodes, 0);
  }
  st_.cut_transitions += n;
  const bool c = changed(o, faces, nodes, n);
  changed_in_cut_ = changed_in_cut_ || c;
  return c;
}

bool CutDriver::stop(std::size_t o, double t) {
  if (t - last_download_ < kRestartGrace) {
    ++st_.cut_stops_ignored;
    return false;
  }
  return end(o);
}

bool CutDriver::end(std::size_t o) {
  if (!active(o)) return false;
  physics_.sync_mesh(o);
  const auto& m = scene_.objects[o].mesh;
  const std::size_t faces = m.face_count(), nodes = m.node_count();
  try {
    cut_[o]->end();
  } catch (const std::exception& e) {
    log(std::string("cut end failed: ") + e.what());
  }
  const bool c = changed_in_cut_ || changed(o, faces, nodes, 0);
  changed_in_cut_ = false;
  std::size_t faces_now = 0, nodes_now = 0;
  for (const auto& ob : scene_.objects) {
    faces_now += ob.mesh.face_count();
    nodes_now += ob.mesh.node_count();
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "cut ended: %llu face transitions so far, faces %zu -> %zu, nodes %zu -> %zu",
                static_cast<unsigned long long>(st_.cut_transitions), st_.faces_start, faces_now, st_.nodes_start,
                nodes_now);
  log(buf);
  return c;
}

std::span<const mesh::Index> CutDriver::displaced_nodes(std::size_t o) const {
  if (!cuttable(o)) return {};
  return cut_[o]->displaced_nodes();
}

std::span<const mesh::Index> CutDriver::current_faces(std::size_t o) const {
  if (!cuttable(o)) return {};
  return cut_[o]->current_faces();
}

}  // namespace hapticsim::app
