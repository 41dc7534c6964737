// Random cut strokes over several surfaces, with the mesh invariants checked after every begin(), advance() and
// end(): the property test's and the stress target's one generator. A stroke starts inside a face, on a node or on
// an edge, then moves by long moves across many faces, tiny moves, reversals (back to where it came from), moves
// onto nodes and edge midpoints, and moves off an open boundary. Eight strokes share one mesh, so later strokes
// cross earlier cuts and re-enter them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "core/closest_point.hpp"
#include "hapticsim/cutting/path_distance.hpp"
#include "hapticsim/cutting/session.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/invariants.hpp"
#include "hapticsim/mesh/obj_io.hpp"

namespace hapticsim::cutting::stress {

enum class Shape { kGrid, kDisc, kSphere, kLayeredOrgan, kObjOrgan, kSceneOrgan };

inline const char* to_string(Shape s) {
  switch (s) {
    case Shape::kGrid: return "grid";
    case Shape::kDisc: return "disc";
    case Shape::kSphere: return "icosphere";
    case Shape::kLayeredOrgan: return "layered organ (outer surface)";
    case Shape::kObjOrgan: return "OBJ organ (written and read back)";
    case Shape::kSceneOrgan: return "OBJ organ (scenes/meshes/organ_cm.obj)";
  }
  return "?";
}

constexpr double kOrganRadii[3] = {0.06, 0.04, 0.03};

inline Mesh make_shape(Shape s) {
  mesh::Material mat;
  mat.kr = 0.9;
  mesh::Surface sf;
  switch (s) {
    case Shape::kGrid: sf = mesh::make_grid(8, 6, 0.08, 0.06); break;
    case Shape::kDisc: sf = mesh::make_disc(0.05, 5); break;
    case Shape::kSphere: sf = mesh::make_icosphere(0.05, 2); break;
    case Shape::kLayeredOrgan:
      sf = mesh::make_layered_organ({kOrganRadii[0], kOrganRadii[1], kOrganRadii[2]}, 0.7, 2).outer;
      break;
    case Shape::kObjOrgan: {
      // An organ as an OBJ file from another tool: through the writer and the loader the scenes use.
      const auto org = mesh::make_layered_organ({0.05, 0.035, 0.025}, 0.7, 2).outer;
      const Mesh tmp = mesh::build_mesh(org.nodes, org.faces, mat);
      const auto file = std::filesystem::temp_directory_path() /
                        ("hapticsim-stress-organ-" + std::to_string(static_cast<unsigned long>(::getpid())) + ".obj");
      mesh::write_obj(file, tmp);
      sf = mesh::read_obj(file);
      std::filesystem::remove(file);
      break;
    }
    case Shape::kSceneOrgan: {
      // The example scenes' imported organ (cm, 40 cm off-centre): in metres, centred on the origin.
      sf = mesh::read_obj(std::filesystem::path(__FILE__).parent_path() / ".." / ".." / "scenes" / "meshes" / "organ_cm.obj");
      Vec3d c{};
      for (const Vec3d& p : sf.nodes) c = c + p * (1.0 / static_cast<double>(sf.nodes.size()));
      for (Vec3d& p : sf.nodes) p = (p - c) * 0.01;
      break;
    }
  }
  return mesh::build_mesh(sf.nodes, sf.faces, mat);
}

// The smallest corner sine over all faces (0: a zero-area face).
inline double min_corner_sine(const Mesh& m) {
  double worst = 1;
  for (const auto& f : m.face_nodes)
    for (std::size_t c = 0; c < 3; ++c) {
      const Vec3d p = m.position[f[c]];
      const Vec3d e1 = m.position[f[(c + 1) % 3]] - p, e2 = m.position[f[(c + 2) % 3]] - p;
      worst = std::fmin(worst, norm(cross(e1, e2)) / (norm(e1) * norm(e2)));
    }
  return worst;
}

// Faces by their smallest corner angle, in degrees: [0, 1), [1, 2), [2, 5), [5, 10), [10, 20), [20, 60].
struct AngleHistogram {
  static constexpr double kEdgesDeg[6] = {1, 2, 5, 10, 20, 1e9};
  std::uint64_t count[6] = {};
  void add(const Mesh& m) {
    constexpr double kDeg = 180.0 / 3.14159265358979323846;
    for (const auto& f : m.face_nodes) {
      double worst = 1;
      for (std::size_t c = 0; c < 3; ++c) {
        const Vec3d p = m.position[f[c]];
        const Vec3d e1 = m.position[f[(c + 1) % 3]] - p, e2 = m.position[f[(c + 2) % 3]] - p;
        worst = std::fmin(worst, norm(cross(e1, e2)) / (norm(e1) * norm(e2)));
      }
      const double deg = std::asin(std::fmin(1.0, worst)) * kDeg;
      std::size_t b = 0;
      while (deg >= kEdgesDeg[b]) ++b;
      ++count[b];
    }
  }
};

inline std::string invariant_report(const Mesh& m) {
  std::string s;
  for (const auto& is : mesh::check_invariants(m)) s += mesh::format_issue(is, {}) + "\n";
  return s;
}

class Walker {
 public:
  Walker(Shape shape, std::uint32_t seed) : rng_(seed), shape_(shape) {
    if (shape == Shape::kSceneOrgan) surface_ = make_shape(shape);
  }
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  Index pick(std::size_t n) { return std::uniform_int_distribution<Index>(0, static_cast<Index>(n - 1))(rng_); }
  int steps() { return std::uniform_int_distribution<int>(1, 25)(rng_); }

  // The first tool point of a stroke in face f: inside it, on one of its nodes, or on one of its edges.
  Vec3d start(const Mesh& m, Index f) {
    const auto& c = m.face_nodes[f];
    const double r = uni(0, 1);
    if (r < 0.15) return m.position[c[pick(3)]];
    if (r < 0.3) {
      const std::size_t k = pick(3);
      const double t = uni(0, 1);
      return m.position[c[k]] * (1 - t) + m.position[c[(k + 1) % 3]] * t;
    }
    const double a = uni(0, 1), b = uni(0, 1 - a);
    return m.position[c[0]] * a + m.position[c[1]] * b + m.position[c[2]] * (1 - a - b);
  }

  Vec3d next(const Mesh& m, const Vec3d& from, const Vec3d& before) {
    const double r = uni(0, 1);
    if (r < 0.1) return before;  // a reversal
    if (r < 0.22) return m.position[pick(m.node_count())];
    if (r < 0.32) {  // onto an edge midpoint
      const Index e = pick(m.edge_count());
      return (m.position[m.hs_origin[2 * e]] + m.position[m.hs_origin[2 * e + 1]]) * 0.5;
    }
    const double scale = 0.06;
    const double len = r < 0.45 ? scale * 1e-6 : (r < 0.62 ? scale * 0.05 : scale * uni(0.1, 0.8));
    const Vec3d d{uni(-1, 1), uni(-1, 1), uni(-1, 1)};
    return on_surface(from + d * (len / std::fmax(norm(d), 1e-12)));
  }

  // Whether p (on the surface) lies on the uncut mesh: a flat shape's outline holds it (a closed one always does).
  bool on_mesh(const Mesh& uncut, const Vec3d& p) const {
    if (shape_ != Shape::kGrid && shape_ != Shape::kDisc) return true;
    for (const auto& f : uncut.face_nodes) {
      const Vec3d a = uncut.home[f[0]], b = uncut.home[f[1]], c = uncut.home[f[2]];
      const double area = cross(b - a, c - a).z;
      const double l0 = cross(b - p, c - p).z / area, l1 = cross(c - p, a - p).z / area;
      if (l0 >= -1e-9 && l1 >= -1e-9 && 1 - l0 - l1 >= -1e-9) return true;
    }
    return false;
  }

  // The tool's straight move a -> b projected on the surface, points at most `spacing` apart, appended to `path`.
  void project_move(const Vec3d& a, const Vec3d& b, double spacing, std::vector<Vec3d>& path) const {
    const auto n = static_cast<int>(std::ceil(norm(b - a) / spacing));
    if (path.empty()) path.push_back(on_surface(a));
    for (int k = 1; k <= n; ++k) path.push_back(on_surface(a + (b - a) * (static_cast<double>(k) / n)));
  }

 private:

  // The point of the shape's surface nearest p along its projection (flat: z = 0; sphere and ellipsoids radially).
  Vec3d on_surface(Vec3d p) const {
    switch (shape_) {
      case Shape::kSphere: return p * (0.05 / norm(p));
      case Shape::kLayeredOrgan:
      case Shape::kObjOrgan: {
        const double s = shape_ == Shape::kObjOrgan ? 0.05 / kOrganRadii[0] : 1.0;
        const double a = kOrganRadii[0] * s, b = kOrganRadii[1] * s, c = kOrganRadii[2] * s;
        const double q = std::sqrt(p.x * p.x / (a * a) + p.y * p.y / (b * b) + p.z * p.z / (c * c));
        return q > 0 ? p * (1 / q) : Vec3d{a, 0, 0};
      }
      case Shape::kSceneOrgan: {  // the nearest point of the uncut mesh (no closed form for an imported organ)
        Vec3d best = p;
        double bd = 1e300;
        for (const auto& f : surface_.face_nodes) {
          const Vec3d a = surface_.home[f[0]], b = surface_.home[f[1]], c = surface_.home[f[2]];
          double wt[3];
          core::closest_point_weights(p, a, b, c, wt);
          const Vec3d q = a * wt[0] + b * wt[1] + c * wt[2];
          const double d = norm_squared(q - p);
          if (d < bd) {
            bd = d;
            best = q;
          }
        }
        return best;
      }
      default: p.z = 0; return p;
    }
  }
  std::mt19937 rng_;
  Shape shape_;
  Mesh surface_;  // kSceneOrgan: the uncut mesh on_surface() projects onto
};

struct StrokeReport {
  int strokes = 0;
  int failures = 0;
  std::uint64_t transitions = 0;
  double min_sine_one_cut = 1;  // over meshes cut by one stroke
  double min_sine_any = 1;      // over meshes cut again and again
  std::string first_failure;    // where and what
  AngleHistogram before;        // the uncut meshes' faces
  AngleHistogram after_one;     // the faces of each mesh after its first stroke
  // Per stroke that ended inside the mesh: the Hausdorff distance between its cut polyline (homes) and the tool's
  // path projected on the surface, in mean edge lengths of the uncut mesh.
  std::vector<double> hausdorff;
  // Its two directed parts: how far the cut strays from the tool's path, and how far the tool's path goes from the cut
  // (where the cut did not follow the tool).
  std::vector<double> cut_to_tool, tool_to_cut;
  // The stroke with the largest Hausdorff distance: its tool points (begin, then each advance) and its cut.
  struct Worst {
    double distance = -1, cut_to_tool = 0, tool_to_cut = 0;
    std::vector<Vec3d> tools, cut;
    std::vector<int> transitions;  // per advance
  } worst;
};

// Runs `strokes` random strokes on `shape` from `seed`; stops at the first invariant failure or exception.
// samples: each move is fed as points on the surface at most 0.25 mean edges apart (as the host's tool samples
// arrive) instead of one advance() to its end.
inline StrokeReport run_strokes(Shape shape, int strokes, std::uint32_t seed, bool samples = false) {
  Walker w(shape, seed);
  StrokeReport out;
  Mesh m = make_shape(shape);
  const Mesh uncut = m;  // every eighth stroke starts again on this mesh
  for (int p = 0; p < strokes && out.failures == 0; ++p) {
    if (p % 8 == 0) {
      m = make_shape(shape);
      out.before.add(m);
    }
    CutSession s(m);
    const Index f = w.pick(m.face_count());
    Vec3d tool = w.start(m, f), before = tool;
    const double edge = mean_home_edge_length(m);
    std::vector<Vec3d> tool_path, tools{tool};
    std::vector<int> per_advance;
    std::vector<Vec3d> sub;
    w.project_move(tool, tool, 0.25 * edge, tool_path);
    std::string where = std::string(to_string(shape)) + " stroke " + std::to_string(p) + " seed " + std::to_string(seed);
    try {
      s.begin(f, tool);
      std::string rep = invariant_report(m);
      const int steps = w.steps();
      for (int k = 0; k < steps && rep.empty(); ++k) {
        const Vec3d to = w.next(m, tool, before);
        before = tool;
        tool = to;
        w.project_move(before, tool, 0.25 * edge, tool_path);
        std::size_t nt = 0;
        if (samples) {  // the move as the host's tool samples arrive: on the surface, at most 0.25 mean edges apart
          sub.clear();
          w.project_move(before, tool, 0.25 * edge, sub);
          for (std::size_t q = 1; q < sub.size(); ++q) nt += s.advance(sub[q]);
        } else {
          nt = s.advance(tool);
        }
        out.transitions += nt;
        tools.push_back(tool);
        per_advance.push_back(static_cast<int>(nt));
        rep = invariant_report(m);
        if (!rep.empty()) where += " step " + std::to_string(k);
      }
      if (rep.empty()) {
        const bool inside = s.active();
        s.end();
        rep = invariant_report(m);
        // Measured where the projected path is a path on the mesh: the stroke never left a flat mesh's outline.
        const bool on = std::all_of(tool_path.begin(), tool_path.end(), [&](const Vec3d& q) { return w.on_mesh(uncut, q); });
        if (inside && on && s.path().size() > 1)
        {
          const double ct = directed_distance(s.path(), tool_path, 0.02 * edge) / edge;
          const double tc = directed_distance(tool_path, s.path(), 0.02 * edge) / edge;
          const double hd = std::fmax(ct, tc);
          out.hausdorff.push_back(hd);
          out.cut_to_tool.push_back(ct);
          out.tool_to_cut.push_back(tc);
          if (hd > out.worst.distance) out.worst = {hd, ct, tc, tools, {s.path().begin(), s.path().end()}, per_advance};
        }
      }
      if (!rep.empty()) {
        ++out.failures;
        out.first_failure = where + ":\n" + rep;
      }
    } catch (const std::exception& e) {
      ++out.failures;
      out.first_failure = where + ": " + e.what();
    }
    ++out.strokes;
    if (out.failures == 0) {
      const double sine = min_corner_sine(m);
      if (p % 8 == 0) {
        out.min_sine_one_cut = std::fmin(out.min_sine_one_cut, sine);
        out.after_one.add(m);
      }
      out.min_sine_any = std::fmin(out.min_sine_any, sine);
    }
  }
  return out;
}

}  // namespace hapticsim::cutting::stress
