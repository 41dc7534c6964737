#include "hapticsim/mesh/obj_io.hpp"

#include <tiny_obj_loader.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace hapticsim::mesh {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw MeshError({file, {}}, {{IssueKind::kFileError, "", kNoIndex, what, "a readable Wavefront OBJ file with v and f records"}});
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
