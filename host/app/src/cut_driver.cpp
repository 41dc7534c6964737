#include "hapticsim/app/cut_driver.hpp"

#include "core/closest_point.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <array>

namespace hapticsim::app {

namespace {
void log(const std::string& line) { std::cerr << "hapticsim: " << line << "\n"; }
}  // namespace

CutDriver::CutDriver(mesh::Scene& scene, MeshPhysics& physics, const Requirements& req, RunStats& st)
    : scene_(scene), physics_(physics), st_(st) {
  cut_.resize(scene_.objects.size());
  for (std::size_t o = 0; o < scene_.objects.size(); ++o) {
    const auto& m = scene_.objects[o].mesh;
    nodes_before_.push_back(m.node_count());
    // [0112]: only a cuttable material under a cutting tool gets the cutting subsystem.
    if (req.cutting && scene_.objects[o].material.cut_force_threshold > 0) {
      cutting::CutConfig cfg;
      cfg.home_on_surface = scene_.objects[o].material.cut_home_on_surface;
      cut_[o] = std::make_unique<cutting::CutSession>(scene_.objects[o].mesh, cfg);
      // The undeformed surface before any cut: where the incision should come back to.
      auto& tris = home_surface_.emplace_back();
      for (const auto& f : m.face_nodes) tris.push_back({m.home[f[0]], m.home[f[1]], m.home[f[2]]});
    } else {
      home_surface_.emplace_back();
    }
  }
}

bool CutDriver::changed(std::size_t o, std::size_t faces_before, std::size_t nodes_before, std::size_t transitions) const {
  const auto& m = scene_.objects[o].mesh;
  const bool c = transitions > 0 || m.face_count() != faces_before || m.node_count() != nodes_before || physics_.stale(o);
  return c;
}

bool CutDriver::begin(std::size_t o, mesh::Index face, const mesh::Vec3d& tool_point, double t) {
  if (!cuttable(o) || cut_[o]->active()) return false;  // a re-downloaded patch restarts the board's decision
  if (t - last_end_ < kRestartGrace && t - last_download_ < kRestartGrace) {
    // The patch sent because a cut just ended restarts the board's decision: the same stroke, not a new cut.
    ++st_.cut_restarts_ignored;
    return false;
  }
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
  not_cutting_since_ = -1;
  transitions_at_begin_ = st_.cut_transitions;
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
    not_cutting_since_ = -1;
  } else {
    // The board's flag is off without its cut_stop (that came right after a download, or not at all): nothing is
    // cut meanwhile, and the stroke goes on where the tool is when the flag returns. It ends once the flag has
    // stayed off for kStopGrace or the tool has moved kStopReach from where it went off.
    if (not_cutting_since_ < 0) {
      not_cutting_since_ = t;
      not_cutting_at_ = tool_point;
    }
    if (t - not_cutting_since_ >= kStopGrace || core::norm(tool_point - not_cutting_at_) > kStopReach)
      return end(o, "the board stopped reporting cutting");
    return false;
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
    return end(o, "its advance failed") || changed(o, faces, nodes, 0);
  }
  st_.cut_transitions += n;
  const bool c = changed(o, faces, nodes, n);
  changed_in_cut_ = changed_in_cut_ || c;
  if (cut_[o]->phase() == cutting::Phase::kOffMesh) {
    count_made();
    const auto tr = cut_[o]->transitions();
    const cutting::Transition last = tr.empty() ? cutting::Transition{} : tr.back();
    char buf[240];
    std::snprintf(buf, sizeof buf,
                  "cut left the mesh at (%+.4f, %+.4f, %+.4f) m through %s %s (an open boundary or an earlier cut; "
                  "the face left: Fig. %s)",
                  last.point.x, last.point.y, last.point.z, last.through_node ? "node" : "an edge at",
                  last.through_node ? std::to_string(last.crossing_node).c_str() : "", cutting::to_string(last.left));
    log(buf);
  }
  return c;
}

bool CutDriver::stop(std::size_t o, double t) {
  if (t - last_download_ < kRestartGrace) {
    ++st_.cut_stops_ignored;
    return false;
  }
  if (active(o)) last_end_ = t;
  return end(o, "the board's cut_stop ([0117])");
}

bool CutDriver::end(std::size_t o, const char* why) {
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
  count_made();
  std::size_t faces_now = 0, nodes_now = 0;
  for (const auto& ob : scene_.objects) {
    faces_now += ob.mesh.face_count();
    nodes_now += ob.mesh.node_count();
  }
  char buf[300];
  std::snprintf(buf, sizeof buf, "cut ended (%s): %llu face transitions so far, faces %zu -> %zu, nodes %zu -> %zu", why,
                static_cast<unsigned long long>(st_.cut_transitions), st_.faces_start, faces_now, st_.nodes_start,
                nodes_now);
  log(buf);
  return c;
}

void CutDriver::count_made() {
  // [0113]: a cut that never left its start face changed nothing; it is not counted as a cut.
  if (st_.cut_transitions > transitions_at_begin_) ++st_.cuts_made;
  transitions_at_begin_ = st_.cut_transitions;
}

void CutDriver::measure_incision() {
  double gap_sum = 0, off_sum = 0;
  st_.cut_lips = st_.cut_new_nodes = 0;
  st_.cut_gap_max_m = st_.cut_off_surface_max_m = 0;
  for (std::size_t o = 0; o < cut_.size(); ++o) {
    if (!cuttable(o)) continue;
    if (active(o)) count_made();  // a cut running at the end
    physics_.sync_mesh(o);
    const auto& m = scene_.objects[o].mesh;
    const std::size_t n = m.node_count();
    if (n <= nodes_before_[o]) continue;
    for (std::size_t v = nodes_before_[o]; v < n; ++v) {
      if (m.node_spring[v] == mesh::kNone) continue;  // a freed tip, not in the mesh
      double d = 1e300;
      for (const auto& t : home_surface_[o]) {
        double w[3];
        core::closest_point_weights(m.position[v], t[0], t[1], t[2], w);
        d = std::min(d, core::norm(m.position[v] - (t[0] * w[0] + t[1] * w[1] + t[2] * w[2])));
      }
      off_sum += d;
      st_.cut_off_surface_max_m = std::max(st_.cut_off_surface_max_m, d);
      ++st_.cut_new_nodes;
    }
    // Lips: nodes in the mesh whose homes coincide (a cut's copies share their original's home).
    std::vector<mesh::Index> order;
    for (std::size_t v = 0; v < n; ++v)
      if (m.node_spring[v] != mesh::kNone) order.push_back(static_cast<mesh::Index>(v));
    const auto key = [&](mesh::Index v) { return std::array<double, 3>{m.home[v].x, m.home[v].y, m.home[v].z}; };
    std::sort(order.begin(), order.end(), [&](mesh::Index a, mesh::Index b) { return key(a) < key(b); });
    for (std::size_t i = 0; i < order.size();) {
      std::size_t j = i + 1;
      while (j < order.size() && key(order[j]) == key(order[i])) ++j;
      if (j - i >= 2) {
        double gap = 0;
        for (std::size_t a = i; a < j; ++a)
          for (std::size_t b = a + 1; b < j; ++b)
            gap = std::max(gap, core::norm(m.position[order[a]] - m.position[order[b]]));
        gap_sum += gap;
        st_.cut_gap_max_m = std::max(st_.cut_gap_max_m, gap);
        ++st_.cut_lips;
      }
      i = j;
    }
  }
  st_.cut_gap_mean_m = st_.cut_lips ? gap_sum / static_cast<double>(st_.cut_lips) : 0.0;
  st_.cut_off_surface_mean_m = st_.cut_new_nodes ? off_sum / static_cast<double>(st_.cut_new_nodes) : 0.0;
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
