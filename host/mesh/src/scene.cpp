// The TOML scene loader (toml++). Schema and rationale: host/scenes/README.md. Every error names the
// file, the line and the key path; tools/hapticsim/scene_check.py reports the same for the same file.
#include "hapticsim/mesh/scene.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <fstream>
#include <sstream>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/obj_io.hpp"

namespace hapticsim::mesh {

const char* to_string(Integrator i) {
  switch (i) {
    case Integrator::kPatentEq3: return "eq3";
    case Integrator::kSymplecticEuler: return "symplectic_euler";
    case Integrator::kVelocityVerlet: return "velocity_verlet";
    case Integrator::kImplicitEuler: return "implicit_euler";
  }
  return "?";
}

const char* to_string(StabilityPolicy p) {
  switch (p) {
    case StabilityPolicy::kSubstep: return "substep";
    case StabilityPolicy::kSwitchIntegrator: return "switch_integrator";
    case StabilityPolicy::kRefuse: return "refuse";
  }
  return "?";
}

const std::vector<std::string>& known_features() {
  static const std::vector<std::string> f{"deformation", "contact", "cutting", "friction", "layers", "haptics", "viewer"};
  return f;
}

bool Scene::has_feature(std::string_view f) const { return std::find(features.begin(), features.end(), f) != features.end(); }

Index Scene::object_index(std::string_view n) const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == n) return static_cast<Index>(i);
  return kNone;
}

namespace {
std::string where(const std::string& file, unsigned line) {
  return line > 0 ? file + ":" + std::to_string(line) : file;
}
}  // namespace

SceneError::SceneError(std::string file, unsigned line, std::string key_path, const std::string& message)
    : std::runtime_error(where(file, line) + ": " + (key_path.empty() ? std::string() : key_path + ": ") + message),
      file_(std::move(file)),
      line_(line),
      key_path_(std::move(key_path)) {}

namespace {

unsigned line_of(const toml::node& n) { return static_cast<unsigned>(n.source().begin.line); }

std::string show(const toml::node& n) {
  std::ostringstream os;
  if (n.is_string()) {
    os << '"' << n.as_string()->get() << '"';
  } else if (n.is_floating_point()) {
    os.precision(17);
    os << n.as_floating_point()->get();
  } else if (n.is_integer()) {
    os << n.as_integer()->get();
  } else if (n.is_boolean()) {
    os << (n.as_boolean()->get() ? "true" : "false");
  } else if (n.is_array()) {
    os << "(an array)";
  } else if (n.is_table()) {
    os << "(a table)";
  } else {
    os << "(a date/time)";
  }
  return os.str();
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += std::string(s.empty() ? "" : ", ") + x;
  return s;
}

struct Ctx {
  std::string file;
  std::filesystem::path base;
  std::vector<std::string> features;
  [[nodiscard]] bool has(std::string_view f) const { return std::find(features.begin(), features.end(), f) != features.end(); }
};

// Reads one table: rejects unknown keys on construction, then hands out typed, range-checked values.
class TableReader {
 public:
  TableReader(const Ctx& c, const toml::table& t, std::string path, unsigned line, std::vector<std::string> allowed)
      : c_(c), t_(t), path_(std::move(path)), line_(line) {
    for (const auto& [k, v] : t) {
      const std::string key(k.str());
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
        fail(line_of(v), key, std::string("unknown key; expected one of ") + join(allowed));
    }
  }

  [[nodiscard]] std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  [[nodiscard]] unsigned line() const { return line_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const Ctx& c() const { return c_; }

  [[noreturn]] void fail(unsigned line, std::string_view key, const std::string& msg) const {
    throw SceneError(c_.file, line, key.empty() ? path_ : key_path(key), msg);
  }

  [[nodiscard]] const toml::node* opt(std::string_view key) const { return t_.get(key); }
  [[nodiscard]] const toml::node& req(std::string_view key, const std::string& expected) const {
    const toml::node* n = t_.get(key);
    if (n == nullptr) fail(line_, key, std::string("missing required key; expected ") + expected);
    return *n;
  }

  // A number (integer or float) in [lo, hi] or (lo, hi] etc.; NaN and Inf never pass.
  [[nodiscard]] double number_of(const toml::node& n, std::string_view key, double lo, bool lo_open, double hi, bool hi_open,
                                 const std::string& expected) const {
    double v = 0;
    if (n.is_floating_point()) {
      v = n.as_floating_point()->get();
    } else if (n.is_integer()) {
      v = static_cast<double>(n.as_integer()->get());
    } else {
      fail(line_of(n), key, std::string("value ") + show(n) + " is not a number; expected " + expected);
    }
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) fail(line_of(n), key, std::string("value ") + show(n) + " is out of range; expected " + expected);
    return v;
  }
  [[nodiscard]] double number(std::string_view key, double lo, bool lo_open, double hi, bool hi_open, const std::string& expected) const {
    return number_of(req(key, expected), key, lo, lo_open, hi, hi_open, expected);
  }
  [[nodiscard]] double number_or(std::string_view key, double dflt, double lo, bool lo_open, double hi, bool hi_open,
                                 const std::string& expected) const {
    const toml::node* n = opt(key);
    return n == nullptr ? dflt : number_of(*n, key, lo, lo_open, hi, hi_open, expected);
  }
  [[nodiscard]] long long integer_of(const toml::node& n, std::string_view key, long long lo, long long hi, const std::string& expected) const {
    if (!n.is_integer()) fail(line_of(n), key, std::string("value ") + show(n) + " is not an integer; expected " + expected);
    const long long v = n.as_integer()->get();
    if (v < lo || v > hi) fail(line_of(n), key, std::string("value ") + show(n) + " is out of range; expected " + expected);
    return v;
  }
  [[nodiscard]] long long integer(std::string_view key, long long lo, long long hi, const std::string& expected) const {
    return integer_of(req(key, expected), key, lo, hi, expected);
  }
  [[nodiscard]] long long integer_or(std::string_view key, long long dflt, long long lo, long long hi, const std::string& expected) const {
    const toml::node* n = opt(key);
    return n == nullptr ? dflt : integer_of(*n, key, lo, hi, expected);
  }
  [[nodiscard]] std::string string_of(const toml::node& n, std::string_view key, const std::vector<std::string>& choices,
                                      const std::string& expected) const {
    if (!n.is_string()) fail(line_of(n), key, std::string("value ") + show(n) + " is not a string; expected " + expected);
    std::string s = n.as_string()->get();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), s) == choices.end())
      fail(line_of(n), key, std::string("value ") + show(n) + " is not allowed; expected one of " + join(choices));
    if (choices.empty() && s.empty()) fail(line_of(n), key, std::string("value \"\" is empty; expected ") + expected);
    return s;
  }
  [[nodiscard]] std::string string(std::string_view key, const std::vector<std::string>& choices, const std::string& expected) const {
    return string_of(req(key, expected), key, choices, expected);
  }
  [[nodiscard]] std::string string_or(std::string_view key, std::string dflt, const std::vector<std::string>& choices,
                                      const std::string& expected) const {
    const toml::node* n = opt(key);
    return n == nullptr ? dflt : string_of(*n, key, choices, expected);
  }
  [[nodiscard]] Vec3d vec3_of(const toml::node& n, std::string_view key, bool positive, const std::string& expected) const {
    const toml::array* a = n.as_array();
    if (a == nullptr || a->size() != 3) fail(line_of(n), key, std::string("value ") + show(n) + " is not an array of 3 numbers; expected " + expected);
    double x[3]{};
    for (std::size_t i = 0; i < 3; ++i) {
      const toml::node& e = *a->get(i);
      const std::string k = std::string(key) + "[" + std::to_string(i) + "]";
      x[i] = positive ? number_of(e, k, 0, true, std::numeric_limits<double>::max(), false, expected)
                      : number_of(e, k, -std::numeric_limits<double>::max(), false, std::numeric_limits<double>::max(), false, expected);
    }
    return {x[0], x[1], x[2]};
  }
  void require_feature(std::string_view key, const toml::node& n, const char* feature) const {
    if (!c_.has(feature))
      fail(line_of(n), key, std::string("requires feature '") + feature + "'; expected \"" + feature + "\" in scene.features");
  }

 private:
  const Ctx& c_;
  const toml::table& t_;
  std::string path_;
  unsigned line_;
};

const toml::table& as_table(const TableReader& parent, std::string_view key, const toml::node& n) {
  if (!n.is_table()) parent.fail(line_of(n), key, std::string("value ") + show(n) + " is not a table; expected a table");
  return *n.as_table();
}

// [[name]] entries: an array of tables (empty if absent).
std::vector<const toml::table*> table_array(const TableReader& root, std::string_view key) {
  std::vector<const toml::table*> out;
  const toml::node* n = root.opt(key);
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr) root.fail(line_of(*n), key, std::string("value ") + show(*n) + " is not an array of tables; expected [[" + std::string(key) + "]] sections");
  for (const toml::node& e : *a) {
    if (!e.is_table()) root.fail(line_of(e), key, std::string("an element is ") + show(e) + "; expected [[" + std::string(key) + "]] sections");
    out.push_back(e.as_table());
  }
  return out;
}

constexpr double kMax = std::numeric_limits<double>::max();

Material read_material(const TableReader& obj) {
  const toml::node& n = obj.req("material", "an [object.material] table");
  const TableReader r(obj.c(), as_table(obj, "material", n), obj.key_path("material"), line_of(n),
                      {"node_mass", "ks", "kd", "kr", "home_ks", "home_kd", "cut_force_threshold", "cut_hysteresis",
                       "cut_give", "cut_new_node_home", "friction", "spring_law", "spring_power", "return_scale",
                       "half_edge_springs"});
  Material m;
  m.node_mass = r.number("node_mass", 0, true, kMax, false, "a node mass > 0 kg");
  m.ks = r.number("ks", 0, true, kMax, false, "an edge spring constant > 0 N/m");
  m.kd = r.number("kd", 0, false, kMax, false, "an edge damping constant >= 0 N s/m");
  m.kr = r.number("kr", 0, true, 1, false, "a rest length factor 0 < kr <= 1 ([0042])");
  m.home_ks = r.number("home_ks", 0, false, kMax, false, "a home spring constant >= 0 N/m");
  m.home_kd = r.number("home_kd", 0, false, kMax, false, "a home damping constant >= 0 N s/m");
  if (const toml::node* c = r.opt("cut_force_threshold")) {
    r.require_feature("cut_force_threshold", *c, "cutting");
    m.cut_force_threshold = r.number_of(*c, "cut_force_threshold", 0, true, kMax, false, "a cutting force threshold > 0 N");
  }
  if (const toml::node* c = r.opt("cut_hysteresis")) {
    r.require_feature("cut_hysteresis", *c, "cutting");
    m.cut_hysteresis = r.number_of(*c, "cut_hysteresis", 0, false, 0.99, false, "a share 0 <= h <= 0.99 ([0117])");
  }
  if (const toml::node* c = r.opt("cut_give")) {
    r.require_feature("cut_give", *c, "cutting");
    m.cut_give = r.number_of(*c, "cut_give", 0, false, 1, false, "a share 0 <= g <= 1 ([0112])");
  }
  if (const toml::node* c = r.opt("cut_new_node_home")) {
    r.require_feature("cut_new_node_home", *c, "cutting");
    m.cut_home_on_surface = r.string_of(*c, "cut_new_node_home", {"surface", "where_made"},
                                        "where a cut's new node rests ([0115])") == "surface";
  }
  const std::string law = r.string_or("spring_law", "hooke", {"hooke", "power"}, "a spring law ([0130])");
  if (const toml::node* p = r.opt("spring_power")) {
    if (law != "power")
      r.fail(line_of(*p), "spring_power", "value " + show(*p) + " needs spring_law = \"power\" (spring_law is \"" + law + "\")");
    m.spring_power = r.number_of(*p, "spring_power", 1, false, 10, false, "an exponent 1 <= p <= 10 ([0130])");
  } else if (law == "power") {
    m.spring_power = 2.0;  // [0130]: "the distance between the nodes squared"
  }
  if (const toml::node* q = r.opt("return_scale"))
    m.return_scale = r.number_of(*q, "return_scale", 0, true, 1000, false,
                                 "a return half-spring scale 0 < s <= 1000 (claims 10-12, 40-44)");
  if (const toml::node* h = r.opt("half_edge_springs")) {
    if (!h->is_boolean()) r.fail(line_of(*h), "half_edge_springs", "value " + show(*h) + " is not true or false ([0067])");
    m.half_edge_springs = h->as_boolean()->get();
  }
  if (const toml::node* f = r.opt("friction")) {
    r.require_feature("friction", *f, "friction");
    m.friction = r.number_of(*f, "friction", 0, false, kMax, false, "a friction coefficient >= 0");
  }
  return m;
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}

// A scene object may not exceed this many nodes (about 600 MB of mesh arrays): a typo in a resolution
// must be an error, not an exhausted machine. Checked from the generator formulas before generating.
constexpr double kMaxNodesPerObject = 2'000'000;

void check_size(const TableReader& mesh_r, double nodes) {
  if (nodes > kMaxNodesPerObject)
    mesh_r.fail(mesh_r.line(), "", "would have " + fmt(nodes) + " nodes; expected at most " + fmt(kMaxNodesPerObject) +
                                       " nodes per object (lower the resolution)");
}

struct Built {
  std::vector<SceneObject> objects;
  std::vector<ConnectorSpring> links;  // object indices relative to `objects`
};

// Builds with full validation; a MeshError becomes a SceneError at the object's mesh key.
Mesh build_checked(const Ctx& c, unsigned line, const std::string& key_path, const Surface& s, const Material& mat,
                   const std::string& name, const std::string& file_for_mesh) {
  try {
    return build_mesh(s.nodes, s.faces, mat, Context{file_for_mesh, name});
  } catch (const MeshError& e) {
    throw SceneError(c.file, line, key_path, std::string("invalid mesh: ") + e.what());
  }
}

Built read_object_mesh(const TableReader& obj, const std::string& name, const Material& mat) {
  const toml::node& n = obj.req("mesh", "a mesh table {generator = ...} or {obj = \"file.obj\"}");
  const toml::table& t = as_table(obj, "mesh", n);
  const std::string path = obj.key_path("mesh");
  const Ctx& c = obj.c();
  Built b;
  const bool has_gen = t.contains("generator"), has_obj = t.contains("obj");
  if (has_gen == has_obj) obj.fail(line_of(n), "mesh", "needs exactly one of generator or obj; expected {generator = \"disc\", ...} or {obj = \"file.obj\"}");
  Surface s;
  std::string source;
  Vec3d translate{};
  if (has_obj) {
    const TableReader r(c, t, path, line_of(n), {"obj", "scale", "translate"});
    const std::string file = r.string("obj", {}, "an OBJ file path relative to the scene file");
    const double scale = r.number_or("scale", 1.0, 0, true, kMax, false, "a scale factor > 0");
    if (const toml::node* tr = r.opt("translate")) translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
    const std::filesystem::path p = c.base / file;
    try {
      s = read_obj(p);
      check_size(r, static_cast<double>(s.nodes.size()));
    } catch (const MeshError& e) {
      r.fail(line_of(*t.get("obj")), "obj", std::string("cannot use the OBJ file: ") + e.what());
    }
    for (Vec3d& v : s.nodes) v = v * scale;
    for (Vec3d& v : s.nodes) v += translate;
    source = std::string("obj ") + file;
    b.objects.push_back({name, source, mat, build_checked(c, line_of(n), path, s, mat, name, p.string())});
    return b;
  }
  const toml::node& gn = *t.get("generator");
  if (!gn.is_string()) obj.fail(line_of(gn), "mesh.generator", std::string("value ") + show(gn) + " is not a string; expected one of grid, disc, icosphere, layered_organ");
  const std::string gen = gn.as_string()->get();
  try {
    if (gen == "grid") {
      const TableReader r(c, t, path, line_of(n), {"generator", "nx", "ny", "width", "height", "translate"});
      const auto nx = static_cast<unsigned>(r.integer("nx", 1, 4096, "cells along x, 1..4096"));
      const auto ny = static_cast<unsigned>(r.integer("ny", 1, 4096, "cells along y, 1..4096"));
      const double w = r.number("width", 0, true, kMax, false, "a width > 0 m");
      const double h = r.number("height", 0, true, kMax, false, "a height > 0 m");
      if (const toml::node* tr = r.opt("translate")) translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
      check_size(r, (nx + 1.0) * (ny + 1.0));
      s = make_grid(nx, ny, w, h);
      source = std::string("grid(nx=") + std::to_string(nx) + ", ny=" + std::to_string(ny) + ", width=" + fmt(w) + ", height=" + fmt(h) + ")";
    } else if (gen == "disc") {
      const TableReader r(c, t, path, line_of(n), {"generator", "radius", "rings", "translate"});
      const double radius = r.number("radius", 0, true, kMax, false, "a radius > 0 m");
      const auto rings = static_cast<unsigned>(r.integer("rings", 1, 1024, "rings 1..1024"));
      if (const toml::node* tr = r.opt("translate")) translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
      check_size(r, 1.0 + 3.0 * rings * (rings + 1.0));
      s = make_disc(radius, rings);
      source = std::string("disc(radius=") + fmt(radius) + ", rings=" + std::to_string(rings) + ")";
    } else if (gen == "icosphere") {
      const TableReader r(c, t, path, line_of(n), {"generator", "radius", "subdivisions", "translate"});
      const double radius = r.number("radius", 0, true, kMax, false, "a radius > 0 m");
      const auto sub = static_cast<unsigned>(r.integer("subdivisions", 0, 7, "subdivisions 0..7"));
      if (const toml::node* tr = r.opt("translate")) translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
      check_size(r, 10.0 * std::pow(4.0, sub) + 2.0);
      s = make_icosphere(radius, sub);
      source = std::string("icosphere(radius=") + fmt(radius) + ", subdivisions=" + std::to_string(sub) + ")";
    } else if (gen == "layered_organ") {
      const TableReader r(c, t, path, line_of(n),
                          {"generator", "radii", "inner_scale", "subdivisions", "translate", "connector_ks", "connector_kd", "connector_kr"});
      r.require_feature("generator", gn, "layers");
      const Vec3d radii = r.vec3_of(r.req("radii", "[a, b, c] semi-axes in m"), "radii", true, "semi-axes > 0 m");
      const double inner = r.number("inner_scale", 0, true, 1, true, "0 < inner_scale < 1");
      const auto sub = static_cast<unsigned>(r.integer("subdivisions", 0, 6, "subdivisions 0..6"));
      if (const toml::node* tr = r.opt("translate")) translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
      const double cks = r.number_or("connector_ks", mat.ks, 0, true, kMax, false, "a connecting spring constant > 0 N/m");
      const double ckd = r.number_or("connector_kd", mat.kd, 0, false, kMax, false, "a connecting damping constant >= 0 N s/m");
      const double ckr = r.number_or("connector_kr", mat.kr, 0, true, 1, false, "0 < connector_kr <= 1");
      check_size(r, 2.0 * (10.0 * std::pow(4.0, sub) + 2.0));
      LayeredOrgan o = make_layered_organ(radii, inner, sub);
      for (Vec3d& v : o.outer.nodes) v += translate;
      for (Vec3d& v : o.inner.nodes) v += translate;
      const std::string src = std::string("layered_organ(radii=(") + fmt(radii.x) + ", " + fmt(radii.y) + ", " + fmt(radii.z) +
                              std::string("), inner_scale=") + fmt(inner) + ", subdivisions=" + std::to_string(sub) + ")";
      b.objects.push_back({name + "/outer", src + " outer", mat, build_checked(c, line_of(n), path, o.outer, mat, name + "/outer", c.file)});
      b.objects.push_back({name + "/inner", src + " inner", mat, build_checked(c, line_of(n), path, o.inner, mat, name + "/inner", c.file)});
      for (const auto& [a, i] : o.links)
        b.links.push_back({0, a, 1, i, ckr * norm(o.outer.nodes[a] - o.inner.nodes[i]), cks, ckd});
      return b;
    } else {
      obj.fail(line_of(gn), "mesh.generator", std::string("value ") + show(gn) + " is not allowed; expected one of grid, disc, icosphere, layered_organ");
    }
  } catch (const MeshError& e) {  // generator parameter checks beyond the schema ranges
    obj.fail(line_of(n), "mesh", std::string("bad generator parameters: ") + e.what());
  }
  for (Vec3d& v : s.nodes) v += translate;
  b.objects.push_back({name, source, mat, build_checked(c, line_of(n), path, s, mat, name, c.file)});
  return b;
}


// Nearest node of `b` (home positions) for each node of `a`. O(Na * Nb): scenes are small; a spatial
// grid would replace this when connectors join large meshes.
std::vector<ConnectorSpring> nearest_links(const Mesh& a, const Mesh& b, double max_distance, double kr, double ks, double kd) {
  std::vector<ConnectorSpring> out;
  for (std::size_t i = 0; i < a.node_count(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    Index bj = kNone;
    for (std::size_t j = 0; j < b.node_count(); ++j) {
      const double d2 = norm_squared(a.home[i] - b.home[j]);
      if (d2 < best) {
        best = d2;
        bj = static_cast<Index>(j);
      }
    }
    const double d = std::sqrt(best);
    if (bj != kNone && d <= max_distance && d > 0) out.push_back({0, static_cast<Index>(i), 0, bj, kr * d, ks, kd});
  }
  return out;
}

Scene parse_table(const toml::table& root_table, const std::string& file, const std::filesystem::path& base) {
  Ctx c{file, base, {}};
  Scene sc;
  sc.file = file;
  const TableReader root(c, root_table, "", 1, {"scene", "solver", "object", "tool", "connector"});

  // [scene]
  {
    const toml::node& n = root.req("scene", "a [scene] table with name and features");
    const TableReader r(c, as_table(root, "scene", n), "scene", line_of(n), {"name", "description", "features"});
    sc.name = r.string("name", {}, "a non-empty scene name");
    (void)r.string_or("description", "-", {}, "a description");
    const toml::node& fn = r.req("features", std::string("an array of feature names: ") + join(known_features()));
    const toml::array* fa = fn.as_array();
    if (fa == nullptr) r.fail(line_of(fn), "features", std::string("value ") + show(fn) + " is not an array; expected an array of feature names");
    for (std::size_t i = 0; i < fa->size(); ++i) {
      const std::string key = std::string("features[") + std::to_string(i) + "]";
      const std::string f = r.string_of(*fa->get(i), key, known_features(), "a feature name");
      if (std::find(sc.features.begin(), sc.features.end(), f) != sc.features.end())
        r.fail(line_of(*fa->get(i)), key, std::string("value \"") + f + "\" is listed twice; expected each feature once");
      sc.features.push_back(f);
    }
    c.features = sc.features;
  }

  // [solver]
  {
    const toml::node& n = root.req("solver", "a [solver] table with dt");
    const TableReader r(c, as_table(root, "solver", n), "solver", line_of(n), {"dt", "integrator", "substeps", "policy", "min_displacement", "min_force", "max_level"});
    sc.solver.dt = r.number("dt", 0, true, 1.0, false, "a time step 0 < dt <= 1 s");
    const std::string integ = r.string_or("integrator", "symplectic_euler", {"eq3", "symplectic_euler", "velocity_verlet", "implicit_euler"}, "an integrator");
    sc.solver.integrator = integ == "eq3"               ? Integrator::kPatentEq3
                           : integ == "velocity_verlet" ? Integrator::kVelocityVerlet
                           : integ == "implicit_euler"  ? Integrator::kImplicitEuler
                                                        : Integrator::kSymplecticEuler;
    sc.solver.substeps = static_cast<unsigned>(r.integer_or("substeps", 1, 1, 1000, "substeps 1..1000"));
    const std::string pol = r.string_or("policy", "substep", {"substep", "switch_integrator", "refuse"}, "a stability policy");
    sc.solver.policy = pol == "refuse" ? StabilityPolicy::kRefuse
                       : pol == "switch_integrator" ? StabilityPolicy::kSwitchIntegrator
                                                    : StabilityPolicy::kSubstep;
    sc.solver.min_displacement = r.number_or("min_displacement", 1e-7, 0, false, 1.0, false, "a displacement threshold 0 <= d <= 1 m");
    sc.solver.min_force = r.number_or("min_force", -1.0, 0, false, 1e6, false, "a force threshold 0 <= F <= 1e6 N");
    sc.solver.max_level = static_cast<unsigned>(r.integer_or("max_level", 0, 1, 1000000, "a level cap 1..1000000"));
  }

  // [[object]]
  const std::vector<const toml::table*> objects = table_array(root, "object");
  if (objects.empty()) root.fail(1, "object", "missing; expected at least one [[object]] section");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string path = std::string("object[") + std::to_string(i) + "]";
    const TableReader r(c, *objects[i], path, line_of(*objects[i]), {"name", "mesh", "material"});
    const std::string name = r.string("name", {}, "a non-empty object name");
    if (name.find('/') != std::string::npos)
      r.fail(line_of(*r.opt("name")), "name", std::string("value \"") + name + "\" contains '/'; expected a name without '/' (reserved for layers)");
    for (const SceneObject& o : sc.objects)
      if (o.name == name || o.name.rfind(name + "/", 0) == 0)
        r.fail(line_of(*r.opt("name")), "name", std::string("value \"") + name + "\" is used twice; expected unique object names");
    const Material mat = read_material(r);
    if (!sc.objects.empty() && mat.spring_power != sc.objects[0].material.spring_power) {
      r.fail(line_of(*r.opt("material")), "material",
             "spring power " + fmt(mat.spring_power) + " differs from object[0]'s " + fmt(sc.objects[0].material.spring_power) +
                 "; expected one spring law in a scene ([0130]; 0: Hooke)");
    }
    Built b = read_object_mesh(r, name, mat);
    const auto first = static_cast<Index>(sc.objects.size());
    for (SceneObject& o : b.objects) sc.objects.push_back(std::move(o));
    for (ConnectorSpring l : b.links) {
      l.object_a += first;
      l.object_b += first;
      sc.connector_springs.push_back(l);
    }
  }

  // [[tool]]
  const std::vector<const toml::table*> tools = table_array(root, "tool");
  for (std::size_t i = 0; i < tools.size(); ++i) {
    const std::string path = std::string("tool[") + std::to_string(i) + "]";
    const TableReader r(c, *tools[i], path, line_of(*tools[i]), {"name", "kind", "technique", "device"});
    ToolSpec t;
    t.name = r.string("name", {}, "a non-empty tool name");
    r.require_feature("name", *r.opt("name"), "contact");
    for (const ToolSpec& o : sc.tools)
      if (o.name == t.name) r.fail(line_of(*r.opt("name")), "name", std::string("value \"") + t.name + "\" is used twice; expected unique tool names");
    t.kind = r.string("kind", {"probe", "grasper", "cautery", "scalpel"}, "a tool kind");
    if (t.cuts()) r.require_feature("kind", *r.opt("kind"), "cutting");
    t.technique = r.string_or("technique", "sticky_node", {"sticky_node", "shrink_face", "push_face"}, "a contact technique");
    t.device = static_cast<unsigned>(r.integer_or("device", static_cast<long long>(i), 0, 15, "a haptic device index 0..15"));
    sc.tools.push_back(t);
  }

  // [[connector]]
  const std::vector<const toml::table*> conns = table_array(root, "connector");
  for (std::size_t i = 0; i < conns.size(); ++i) {
    const std::string path = std::string("connector[") + std::to_string(i) + "]";
    const TableReader r(c, *conns[i], path, line_of(*conns[i]), {"a", "b", "mode", "ks", "kd", "kr", "max_distance"});
    std::vector<std::string> names;
    for (const SceneObject& o : sc.objects) names.push_back(o.name);
    const std::string an = r.string("a", {}, "the name of an object");
    r.require_feature("a", *r.opt("a"), "layers");
    const Index ia = sc.object_index(an);
    if (ia == kNone) r.fail(line_of(*r.opt("a")), "a", std::string("value \"") + an + "\" names no object; expected one of " + join(names));
    const std::string bn = r.string("b", {}, "the name of an object");
    const Index ib = sc.object_index(bn);
    if (ib == kNone) r.fail(line_of(*r.opt("b")), "b", std::string("value \"") + bn + "\" names no object; expected one of " + join(names));
    if (ia == ib) r.fail(line_of(*r.opt("b")), "b", std::string("value \"") + bn + "\" is the same object as a; expected two different objects");
    const std::string mode = r.string_or("mode", "nearest", {"nearest", "index"}, "a pairing mode");
    const double ks = r.number("ks", 0, true, kMax, false, "a connecting spring constant > 0 N/m");
    const double kd = r.number_or("kd", 0.0, 0, false, kMax, false, "a connecting damping constant >= 0 N s/m");
    const double kr = r.number_or("kr", 1.0, 0, true, 1, false, "0 < kr <= 1");
    const double maxd = r.number_or("max_distance", kMax, 0, true, kMax, false,
                                    "a distance > 0 m");
    const Mesh& ma = sc.objects[ia].mesh;
    const Mesh& mb = sc.objects[ib].mesh;
    std::vector<ConnectorSpring> links;
    if (mode == "index") {
      if (ma.node_count() != mb.node_count())
        r.fail(line_of(*r.opt("mode")), "mode", std::string("\"index\" pairs node i with node i but '") + an + "' has " + std::to_string(ma.node_count()) +
                                                    std::string(" nodes and '") + bn + "' " + std::to_string(mb.node_count()) + "; expected equal node counts");
      for (std::size_t k = 0; k < ma.node_count(); ++k) {
        const double d = norm(ma.home[k] - mb.home[k]);
        if (d > 0 && d <= maxd) links.push_back({0, static_cast<Index>(k), 0, static_cast<Index>(k), kr * d, ks, kd});
      }
    } else {
      links = nearest_links(ma, mb, maxd, kr, ks, kd);
    }
    if (links.empty()) r.fail(r.line(), "", "no node pairs within max_distance (coincident nodes are skipped); expected at least one connecting spring");
    for (ConnectorSpring& l : links) {
      l.object_a = ia;
      l.object_b = ib;
      sc.connector_springs.push_back(l);
    }
  }
  if (!sc.connector_springs.empty() && !sc.has_feature("layers")) {
    // Only the layered organ generator can get here without a [[connector]]; it checks "layers" itself.
    throw SceneError(file, 1, "scene.features", "mesh-connecting springs need feature 'layers'");
  }
  return sc;
}

}  // namespace

Scene parse_scene(std::string_view text, const std::string& file, const std::filesystem::path& base_dir) {
  toml::table t;
  try {
    t = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw SceneError(file, static_cast<unsigned>(e.source().begin.line), "", std::string("TOML syntax error: ") + std::string(e.description()));
  }
  return parse_table(t, file, base_dir);
}

Scene load_scene(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SceneError(file.string(), 0, "", "cannot open the scene file; expected a readable TOML file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_scene(ss.str(), file.string(), file.parent_path());
}

}  // namespace hapticsim::mesh
