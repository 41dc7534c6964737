#include "hapticsim/mesh/obj_io.hpp"

#include <tiny_obj_loader.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <tuple>

namespace hapticsim::mesh {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw MeshError({file, {}}, {{IssueKind::kFileError, "", kNoIndex, what, "a readable Wavefront OBJ file with v and f records"}});
}

// Two vertices at exactly the same position are legal (a cut's lips start that way and write_obj keeps
// them), but in a file they usually mean an unwelded export: faces on the two copies share no spring,
// so the surface comes apart along them. One warning line on stderr per file: the first vertex that
// repeats an earlier one (OBJ numbers, 1-based) and how many more do. tools/hapticsim/scene_check.py
// prints the same line. O(N log N).
void warn_duplicate_vertices(const std::vector<Vec3d>& nodes, const std::string& name) {
  std::vector<std::size_t> order;
  order.reserve(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (std::isfinite(nodes[i].x) && std::isfinite(nodes[i].y) && std::isfinite(nodes[i].z)) order.push_back(i);
  const auto key = [&](std::size_t i) { return std::tie(nodes[i].x, nodes[i].y, nodes[i].z); };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
  std::size_t count = 0, dup = nodes.size(), same_as = 0;
  for (std::size_t k = 1, run = 0; k < order.size(); ++k) {
    if (key(order[k]) != key(order[run])) {
      run = k;
      continue;
    }
    ++count;  // order[run] is the lowest-numbered vertex at this position (stable sort)
    if (order[k] < dup) {
      dup = order[k];
      same_as = order[run];
    }
  }
  if (count == 0) return;
  const Vec3d& p = nodes[dup];
  std::fprintf(stderr,
               "warning: %s: vertex %zu = (%.17g, %.17g, %.17g): duplicate vertex; expected each vertex at its own position "
               "(vertex %zu is there too: faces on the two are not joined)%s\n",
               name.c_str(), dup + 1, p.x, p.y, p.z, same_as + 1,
               count > 1 ? (" (and " + std::to_string(count - 1) + " more)").c_str() : "");
}

Surface from_reader(const tinyobj::ObjReader& reader, const std::string& name) {
  if (!reader.Valid()) {
    std::string err = reader.Error();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    fail(name, err.empty() ? std::string("tinyobjloader could not parse the file") : err);
  }
  Surface s;
  const std::vector<tinyobj::real_t>& v = reader.GetAttrib().vertices;
  s.nodes.reserve(v.size() / 3);
  for (std::size_t i = 0; i + 2 < v.size(); i += 3)
    s.nodes.push_back({static_cast<double>(v[i]), static_cast<double>(v[i + 1]), static_cast<double>(v[i + 2])});
  // Faces go through the -1 delimited form of [0035]: one code path for polygons and their errors.
  std::vector<std::int64_t> delimited;
  std::vector<Issue> issues;
  std::size_t face_no = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    std::size_t at = 0;
    for (const unsigned int count : shape.mesh.num_face_vertices) {
      for (std::size_t k = 0; k < count; ++k) {
        const int vi = shape.mesh.indices[at + k].vertex_index;
        if (vi < 0 || static_cast<std::size_t>(vi) >= s.nodes.size()) {
          if (issues.size() < kMaxIssues)
            issues.push_back({IssueKind::kIndexOutOfRange, "face", face_no, std::string("vertex ") + std::to_string(vi + 1),
                              std::string("a vertex number between 1 and ") + std::to_string(s.nodes.size())});
        }
        delimited.push_back(vi);
      }
      delimited.push_back(-1);
      at += count;
      ++face_no;
    }
  }
  if (!issues.empty()) throw MeshError({name, {}}, std::move(issues));
  s.faces = triangles_from_delimited(delimited, issues);
  if (!issues.empty()) throw MeshError({name, {}}, std::move(issues));
  warn_duplicate_vertices(s.nodes, name);
  return s;
}

tinyobj::ObjReaderConfig config() {
  tinyobj::ObjReaderConfig c;
  c.triangulate = false;  // polygons are split by triangles_from_delimited, like any index array
  c.vertex_color = false;
  return c;
}

}  // namespace

Surface read_obj(const std::filesystem::path& file) {
  std::ifstream probe(file);
  if (!probe) fail(file.string(), "cannot open the file");
  tinyobj::ObjReader reader;
  tinyobj::ObjReaderConfig c = config();
  c.mtl_search_path = file.parent_path().string();
  reader.ParseFromFile(file.string(), c);
  return from_reader(reader, file.string());
}

Surface parse_obj(const std::string& text, const std::string& name) {
  tinyobj::ObjReader reader;
  reader.ParseFromString(text, "", config());
  return from_reader(reader, name);
}

std::string to_obj_text(const Surface& s) {
  std::string out;
  out.reserve(s.nodes.size() * 60 + s.faces.size() * 24);
  out += "# written by hapticsim_mesh\n";
  char buf[128];
  for (const Vec3d& p : s.nodes) {
    std::snprintf(buf, sizeof buf, "v %.17g %.17g %.17g\n", p.x, p.y, p.z);
    out += buf;
  }
  for (const Triangle& t : s.faces) {
    std::snprintf(buf, sizeof buf, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
    out += buf;
  }
  return out;
}

void write_obj(const std::filesystem::path& file, const Surface& s) {
  std::ofstream os(file, std::ios::binary | std::ios::trunc);
  if (!os) throw MeshError({file.string(), {}}, {{IssueKind::kFileError, "", kNoIndex, "cannot open for writing", "a writable path"}});
  os << to_obj_text(s);
  if (!os.flush()) throw MeshError({file.string(), {}}, {{IssueKind::kFileError, "", kNoIndex, "write failed", "a writable path"}});
}

void write_obj(const std::filesystem::path& file, const Mesh& m) {
  Surface s{m.position, m.face_nodes};
  write_obj(file, s);
}

}  // namespace hapticsim::mesh
