// The TOML scene loader (toml++). Schema and rationale: host/scenes/README.md. Every error names the
// file, the line and the key path; tools/hapticsim/scene_check.py reports the same for the same file.
#include "hapticsim/mesh/scene.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/obj_io.hpp"
#include "hapticsim/mesh/physical.hpp"
#include "hapticsim/mesh/quality.hpp"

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
                       "half_edge_springs", "areal_density", "density", "thickness", "youngs_modulus", "poisson_ratio",
                       "home_stiffness", "damping_ratio"});
  Material m;
  // Each constant in its per-node / per-edge form or its physical form (physical.hpp), exactly one of them.
  auto exclusive = [&](std::string_view a, std::string_view b) {
    if (r.opt(a) != nullptr && r.opt(b) != nullptr)
      r.fail(line_of(*r.opt(b)), b, std::string("cannot be given with ") + std::string(a) + "; expected one of " + std::string(a) + " or " +
                                         std::string(b));
  };
  exclusive("node_mass", "areal_density");
  exclusive("node_mass", "density");
  exclusive("areal_density", "density");
  exclusive("ks", "youngs_modulus");
  exclusive("home_ks", "home_stiffness");
  exclusive("kd", "damping_ratio");
  exclusive("home_kd", "damping_ratio");
  const bool needs_thickness = r.opt("density") != nullptr || r.opt("youngs_modulus") != nullptr;
  if (const toml::node* t = r.opt("thickness")) {
    if (!needs_thickness) r.fail(line_of(*t), "thickness", "is used only with density or youngs_modulus; expected one of them too");
    m.thickness = r.number_of(*t, "thickness", 0, true, 1, false, "a thickness 0 < t <= 1 m");
  } else if (needs_thickness) {
    r.fail(r.line(), "thickness", "missing required key; expected a thickness 0 < t <= 1 m (density and youngs_modulus need it)");
  }
  if (const toml::node* q = r.opt("areal_density")) {
    m.areal_density = r.number_of(*q, "areal_density", 0, true, kMax, false, "an areal density > 0 kg/m^2");
  } else if (const toml::node* d = r.opt("density")) {
    m.areal_density = m.thickness * r.number_of(*d, "density", 0, true, kMax, false, "a density > 0 kg/m^3");
  } else {
    m.node_mass = r.number("node_mass", 0, true, kMax, false, "a node mass > 0 kg (or areal_density, or density with thickness)");
  }
  if (const toml::node* e = r.opt("youngs_modulus")) {
    m.youngs_modulus = r.number_of(*e, "youngs_modulus", 0, true, kMax, false, "a Young's modulus > 0 Pa");
    m.poisson_ratio = r.number_or("poisson_ratio", 1.0 / 3.0, 0, false, 0.5, true, "a Poisson ratio 0 <= nu < 0.5");
    m.ks = 1.0;  // replaced from the geometry (apply_physical_material)
  } else {
    if (const toml::node* p = r.opt("poisson_ratio")) r.fail(line_of(*p), "poisson_ratio", "is used only with youngs_modulus; expected it too");
    m.ks = r.number("ks", 0, true, kMax, false, "an edge spring constant > 0 N/m (or youngs_modulus with thickness)");
  }
  if (const toml::node* z = r.opt("damping_ratio")) {
    m.damping_ratio = r.number_of(*z, "damping_ratio", 0, false, 100, false, "a damping ratio 0 <= z <= 100 (1: critical)");
  } else {
    m.kd = r.number("kd", 0, false, kMax, false, "an edge damping constant >= 0 N s/m (or damping_ratio)");
  }
  m.kr = r.number("kr", 0, true, 1, false, "a rest length factor 0 < kr <= 1 ([0042])");
  if (const toml::node* k = r.opt("home_stiffness")) {
    m.home_stiffness = r.number_of(*k, "home_stiffness", 0, true, kMax, false, "a home stiffness > 0 N/m per m^2");
  } else {
    m.home_ks = r.number("home_ks", 0, false, kMax, false, "a home spring constant >= 0 N/m (or home_stiffness)");
  }
  if (m.damping_ratio < 0) m.home_kd = r.number("home_kd", 0, false, kMax, false, "a home damping constant >= 0 N s/m (or damping_ratio)");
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
  std::vector<MeshQuality> quality;  // one per object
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

// Where a mesh goes (host/scenes/README.md "Placing a mesh"): scaled (OBJ units and scale), its bounding box
// centred on the origin (center = true), turned (up, then euler_deg about x, y, z, then axis_angle), then
// translated. Applied node by node in that order (the Python checker does the same operations).
struct Placement {
  double scale = 1.0;
  bool center = false;
  int up = 2;  // 0: +x is up, 1: +y, 2: +z (no turn)
  bool euler = false;
  Vec3d euler_deg{};
  bool axis_angle = false;
  Vec3d axis{};
  double angle_deg = 0;
  Vec3d translate{};
};

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

Vec3d turn_about(int axis, double deg, const Vec3d& v) {
  const double a = deg * kDegToRad, c = std::cos(a), sn = std::sin(a);
  if (axis == 0) return {v.x, c * v.y - sn * v.z, sn * v.y + c * v.z};
  if (axis == 1) return {c * v.x + sn * v.z, v.y, -sn * v.x + c * v.z};
  return {c * v.x - sn * v.y, sn * v.x + c * v.y, v.z};
}

void place(const Placement& pl, std::vector<Vec3d>& nodes, const std::vector<Vec3d>* box_of = nullptr) {
  for (Vec3d& v : nodes) v = v * pl.scale;
  if (pl.center) {
    const std::vector<Vec3d>& b = box_of != nullptr ? *box_of : nodes;
    Vec3d lo{kMax, kMax, kMax}, hi{-kMax, -kMax, -kMax};
    for (const Vec3d& v0 : b) {
      const Vec3d v = box_of != nullptr ? v0 * pl.scale : v0;
      lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
      hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
    }
    const Vec3d mid{0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), 0.5 * (lo.z + hi.z)};
    for (Vec3d& v : nodes) v = v - mid;
  }
  for (Vec3d& v : nodes) {
    if (pl.up == 1) v = {v.x, -v.z, v.y};  // +y to +z: a quarter turn about x
    if (pl.up == 0) v = {-v.z, v.y, v.x};  // +x to +z: a quarter turn about y
    if (pl.euler) v = turn_about(2, pl.euler_deg.z, turn_about(1, pl.euler_deg.y, turn_about(0, pl.euler_deg.x, v)));
    if (pl.axis_angle) {
      const double a = pl.angle_deg * kDegToRad, c = std::cos(a), sn = std::sin(a);
      v = v * c + cross(pl.axis, v) * sn + pl.axis * (dot(pl.axis, v) * (1.0 - c));
    }
    v += pl.translate;
  }
}

// The keys every mesh source takes: translate, center, up, euler_deg, axis_angle.
const std::vector<std::string> kPlacementKeys{"translate", "center", "up", "euler_deg", "axis_angle"};

std::vector<std::string> with_placement(std::vector<std::string> keys) {
  keys.insert(keys.end(), kPlacementKeys.begin(), kPlacementKeys.end());
  return keys;
}

Placement read_placement(const TableReader& r) {
  Placement pl;
  if (const toml::node* tr = r.opt("translate")) pl.translate = r.vec3_of(*tr, "translate", false, "[x, y, z] in m");
  if (const toml::node* c = r.opt("center")) {
    if (!c->is_boolean()) r.fail(line_of(*c), "center", "value " + show(*c) + " is not true or false");
    pl.center = c->as_boolean()->get();
  }
  if (r.opt("up") != nullptr) {
    const std::string u = r.string("up", {"x", "y", "z"}, "the mesh's up axis");
    pl.up = u == "x" ? 0 : u == "y" ? 1 : 2;
  }
  if (const toml::node* e = r.opt("euler_deg")) {
    pl.euler = true;
    pl.euler_deg = r.vec3_of(*e, "euler_deg", false, "[about x, about y, about z] in degrees");
  }
  if (const toml::node* n = r.opt("axis_angle")) {
    const toml::array* a = n->as_array();
    const std::string expected = "[axis x, axis y, axis z, angle in degrees]";
    if (a == nullptr || a->size() != 4) r.fail(line_of(*n), "axis_angle", "value " + show(*n) + " is not an array of 4 numbers; expected " + expected);
    double x[4]{};
    for (std::size_t i = 0; i < 4; ++i)
      x[i] = r.number_of(*a->get(i), "axis_angle[" + std::to_string(i) + "]", -kMax, false, kMax, false, expected);
    const double len = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    if (!(len > 0)) r.fail(line_of(*n), "axis_angle", "the axis is zero; expected " + expected + " with a non-zero axis");
    pl.axis_angle = true;
    pl.axis = {x[0] / len, x[1] / len, x[2] / len};
    pl.angle_deg = x[3];
  }
  return pl;
}

std::string g3(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

// What the wire carries (protocol/spec/messages.yaml): tool points are i16 x 10 um (+-0.32767 m about the
// workspace origin) and a patch's nodes are i16 x 10 um relative to its contact face's centre (the face and
// its level-one ring: up to two edges away). A scene with a tool must fit both; an edge under the 10 um
// resolution collapses its faces on the board.
constexpr double kWireRange = 0.32767;
constexpr double kWireResolution = 1e-5;

void check_wire_range(const TableReader& r, unsigned line, const Mesh& m, std::string_view key) {
  for (Index i = 0; i < m.node_count(); ++i) {
    const Vec3d& v = m.home[i];
    const double c[3] = {v.x, v.y, v.z};
    for (int k = 0; k < 3; ++k)
      if (std::abs(c[k]) > kWireRange)
        r.fail(line, key, "node " + std::to_string(i) + " at (" + g3(v.x) + ", " + g3(v.y) + ", " + g3(v.z) + ") m: " + "xyz"[k] +
                             " = " + g3(c[k]) + " m is outside the wire range +-0.32767 m of tool positions (tool_state.point, "
                             "i16 x 10 um); expected every node within it (set units, scale, center or translate)");
  }
  for (Index e = 0; e < m.edge_count(); ++e) {
    const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
    const double l = norm(m.home[a] - m.home[b]);
    if (l > 0.5 * kWireRange)
      r.fail(line, key, "edge " + std::to_string(e) + " (nodes " + std::to_string(a) + ", " + std::to_string(b) + ") is " + g3(l) +
                           " m long: a patch's nodes are sent relative to its face centre within +-0.32767 m (i16 x 10 um); "
                           "expected edges up to 0.164 m (refine the mesh)");
    if (l < kWireResolution)
      r.fail(line, key, "edge " + std::to_string(e) + " (nodes " + std::to_string(a) + ", " + std::to_string(b) + ") is " + g3(l) +
                           " m long, under the wire's 1e-05 m resolution (its faces collapse on the board); expected edges of "
                           "at least 1e-05 m (merge the vertices)");
  }
}

// Without units and scale, an OBJ larger than 1 m across is read in the unit that makes it closest to
// 10 cm (dm, cm or mm), with a warning: metres would not fit the wire range.
double inferred_unit(const std::vector<Vec3d>& nodes, const std::string& where) {
  Vec3d lo{kMax, kMax, kMax}, hi{-kMax, -kMax, -kMax};
  for (const Vec3d& v : nodes) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) continue;
    lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
    hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
  }
  const double d = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  if (!(d > 1.0)) return 1.0;
  const char* names[3] = {"dm", "cm", "mm"};
  const double units[3] = {0.1, 0.01, 0.001};
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(std::log10(d * units[k] / 0.1)) < std::abs(std::log10(d * units[best] / 0.1))) best = k;
  std::fprintf(stderr,
               "warning: %s: no units given and the OBJ is %s units across, too large for metres: read as %s (%s m across); "
               "expected units = \"m\", \"dm\", \"cm\" or \"mm\" in the mesh table to say which\n",
               where.c_str(), g3(d).c_str(), names[best], g3(d * units[best]).c_str());
  return units[best];
}

MeshQuality report_quality(const Surface& s, const std::string& where) {
  MeshQuality q = mesh_quality(s.nodes, s.faces);
  for (const std::string& w : quality_warnings(q, where)) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return q;
}

// The two layers of a layered object ([0130] fourth bullet): "<name>/outer" and "<name>/inner" with their
// materials, quality and wire-range checks, and one connecting spring per link (rest = kr x home distance).
void add_layers(Built& b, const Ctx& c, const TableReader& obj, unsigned line, const std::string& path, const std::string& name,
                const Material& mat, const LayeredOrgan& o, const std::string& src, const std::string& file, double cks,
                double ckd, double ckr) {
  for (const auto& [surface, suffix] : {std::pair{&o.outer, "/outer"}, std::pair{&o.inner, "/inner"}}) {
    Material m = mat;
    physical_means(*surface, m);
    b.objects.push_back({name + suffix, src + " " + (suffix + 1), m, build_checked(c, line, path, *surface, m, name + suffix, file)});
    apply_physical_material(b.objects.back().mesh, b.objects.back().material);
    b.quality.push_back(mesh_quality(surface->nodes, surface->faces));
    if (c.has("contact")) check_wire_range(obj, line, b.objects.back().mesh, "mesh");
  }
  for (const auto& [a, i] : o.links) b.links.push_back({0, a, 1, i, ckr * norm(o.outer.nodes[a] - o.inner.nodes[i]), cks, ckd});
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
  Placement pl;
  if (has_obj) {
    const TableReader r(c, t, path, line_of(n),
                        with_placement({"obj", "units", "scale", "inner_depth", "connector_ks", "connector_kd", "connector_kr"}));
    const std::string file = r.string("obj", {}, "an OBJ file path relative to the scene file");
    pl = read_placement(r);
    pl.scale = r.number_or("scale", 1.0, 0, true, kMax, false, "a scale factor > 0");
    const bool has_units = r.opt("units") != nullptr;
    if (has_units) {
      const std::string u = r.string("units", {"m", "dm", "cm", "mm"}, "the OBJ's length unit");
      pl.scale *= u == "dm" ? 0.1 : u == "cm" ? 0.01 : u == "mm" ? 0.001 : 1.0;
    }
    const std::filesystem::path p = c.base / file;
    try {
      s = read_obj(p);
      check_size(r, static_cast<double>(s.nodes.size()));
    } catch (const MeshError& e) {
      r.fail(line_of(*t.get("obj")), "obj", std::string("cannot use the OBJ file: ") + e.what());
    }
    if (!has_units && r.opt("scale") == nullptr) pl.scale = inferred_unit(s.nodes, where(c.file, line_of(n)) + ": " + path);
    place(pl, s.nodes);
    source = std::string("obj ") + file;
    if (const toml::node* id = r.opt("inner_depth")) {
      // A closed organ with an inner layer: the surface moved inwards, joined to it by one spring per node.
      r.require_feature("inner_depth", *id, "layers");
      const double depth = r.number("inner_depth", 0, true, kMax, false, "an inner layer depth > 0 m");
      const double cks = r.number_or("connector_ks", mat.ks, 0, true, kMax, false, "a connecting spring constant > 0 N/m");
      const double ckd = r.number_or("connector_kd", mat.kd, 0, false, kMax, false, "a connecting damping constant >= 0 N s/m");
      const double ckr = r.number_or("connector_kr", mat.kr, 0, true, 1, false, "0 < connector_kr <= 1");
      const MeshQuality q = mesh_quality(s.nodes, s.faces);
      if (q.boundary_loops != 0)
        r.fail(line_of(*id), "inner_depth", "the surface has " + std::to_string(q.boundary_loops) +
                                                " open boundary loop(s); expected a closed surface for an inner layer");
      LayeredOrgan o;
      try {
        o = make_inner_layer(s, depth);
      } catch (const MeshError& e) {
        r.fail(line_of(*id), "inner_depth", e.what());
      }
      (void)report_quality(s, p.string() + ": object '" + name + "/outer'");
      add_layers(b, c, r, line_of(n), path, name, mat, o, source + " inner_depth=" + fmt(depth), p.string(), cks, ckd, ckr);
      // The offset can shrink triangles where the surface curves inwards: the inner layer's quality is warned about too.
      for (const std::string& w : quality_warnings(b.quality.back(), p.string() + ": object '" + name + "/inner'"))
        std::fprintf(stderr, "warning: %s\n", w.c_str());
      return b;
    }
    for (const char* k : {"connector_ks", "connector_kd", "connector_kr"})
      if (const toml::node* x = r.opt(k)) r.fail(line_of(*x), k, "is only used with inner_depth; expected inner_depth with it or no " + std::string(k));
    Material m = mat;
    physical_means(s, m);
    b.objects.push_back({name, source, m, build_checked(c, line_of(n), path, s, m, name, p.string())});
    apply_physical_material(b.objects.back().mesh, b.objects.back().material);
    b.quality.push_back(report_quality(s, p.string() + ": object '" + name + "'"));
    if (c.has("contact")) check_wire_range(r, line_of(n), b.objects.back().mesh, "");
    return b;
  }
  const toml::node& gn = *t.get("generator");
  if (!gn.is_string()) obj.fail(line_of(gn), "mesh.generator", std::string("value ") + show(gn) + " is not a string; expected one of grid, disc, icosphere, layered_organ");
  const std::string gen = gn.as_string()->get();
  try {
    if (gen == "grid") {
      const TableReader r(c, t, path, line_of(n), with_placement({"generator", "nx", "ny", "width", "height"}));
      const auto nx = static_cast<unsigned>(r.integer("nx", 1, 4096, "cells along x, 1..4096"));
      const auto ny = static_cast<unsigned>(r.integer("ny", 1, 4096, "cells along y, 1..4096"));
      const double w = r.number("width", 0, true, kMax, false, "a width > 0 m");
      const double h = r.number("height", 0, true, kMax, false, "a height > 0 m");
      pl = read_placement(r);
      check_size(r, (nx + 1.0) * (ny + 1.0));
      s = make_grid(nx, ny, w, h);
      source = std::string("grid(nx=") + std::to_string(nx) + ", ny=" + std::to_string(ny) + ", width=" + fmt(w) + ", height=" + fmt(h) + ")";
    } else if (gen == "disc") {
      const TableReader r(c, t, path, line_of(n), with_placement({"generator", "radius", "rings"}));
      const double radius = r.number("radius", 0, true, kMax, false, "a radius > 0 m");
      const auto rings = static_cast<unsigned>(r.integer("rings", 1, 1024, "rings 1..1024"));
      pl = read_placement(r);
      check_size(r, 1.0 + 3.0 * rings * (rings + 1.0));
      s = make_disc(radius, rings);
      source = std::string("disc(radius=") + fmt(radius) + ", rings=" + std::to_string(rings) + ")";
    } else if (gen == "icosphere") {
      const TableReader r(c, t, path, line_of(n), with_placement({"generator", "radius", "subdivisions"}));
      const double radius = r.number("radius", 0, true, kMax, false, "a radius > 0 m");
      const auto sub = static_cast<unsigned>(r.integer("subdivisions", 0, 7, "subdivisions 0..7"));
      pl = read_placement(r);
      check_size(r, 10.0 * std::pow(4.0, sub) + 2.0);
      s = make_icosphere(radius, sub);
      source = std::string("icosphere(radius=") + fmt(radius) + ", subdivisions=" + std::to_string(sub) + ")";
    } else if (gen == "layered_organ") {
      const TableReader r(c, t, path, line_of(n),
                          with_placement({"generator", "radii", "inner_scale", "subdivisions", "connector_ks", "connector_kd", "connector_kr"}));
      r.require_feature("generator", gn, "layers");
      const Vec3d radii = r.vec3_of(r.req("radii", "[a, b, c] semi-axes in m"), "radii", true, "semi-axes > 0 m");
      const double inner = r.number("inner_scale", 0, true, 1, true, "0 < inner_scale < 1");
      const auto sub = static_cast<unsigned>(r.integer("subdivisions", 0, 6, "subdivisions 0..6"));
      pl = read_placement(r);
      const double cks = r.number_or("connector_ks", mat.ks, 0, true, kMax, false, "a connecting spring constant > 0 N/m");
      const double ckd = r.number_or("connector_kd", mat.kd, 0, false, kMax, false, "a connecting damping constant >= 0 N s/m");
      const double ckr = r.number_or("connector_kr", mat.kr, 0, true, 1, false, "0 < connector_kr <= 1");
      check_size(r, 2.0 * (10.0 * std::pow(4.0, sub) + 2.0));
      LayeredOrgan o = make_layered_organ(radii, inner, sub);
      const std::vector<Vec3d> outer_box = o.outer.nodes;  // center = true centres both on the outer surface
      place(pl, o.outer.nodes, &outer_box);
      place(pl, o.inner.nodes, &outer_box);
      const std::string src = std::string("layered_organ(radii=(") + fmt(radii.x) + ", " + fmt(radii.y) + ", " + fmt(radii.z) +
                              std::string("), inner_scale=") + fmt(inner) + ", subdivisions=" + std::to_string(sub) + ")";
      add_layers(b, c, obj, line_of(n), path, name, mat, o, src, c.file, cks, ckd, ckr);
      return b;
    } else {
      obj.fail(line_of(gn), "mesh.generator", std::string("value ") + show(gn) + " is not allowed; expected one of grid, disc, icosphere, layered_organ");
    }
  } catch (const MeshError& e) {  // generator parameter checks beyond the schema ranges
    obj.fail(line_of(n), "mesh", std::string("bad generator parameters: ") + e.what());
  }
  place(pl, s.nodes);
  Material m = mat;
  physical_means(s, m);
  b.objects.push_back({name, source, m, build_checked(c, line_of(n), path, s, m, name, c.file)});
  apply_physical_material(b.objects.back().mesh, b.objects.back().material);
  b.quality.push_back(mesh_quality(s.nodes, s.faces));
  if (c.has("contact")) check_wire_range(obj, line_of(n), b.objects.back().mesh, "mesh");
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

// The topmost point of any object's surface straight below (x, y): the ray along the scene's down (-z).
Vec3d place_contact(const Scene& sc, const Vec3d& xy, unsigned line) {
  double best = -kMax;
  Vec3d lo{kMax, kMax, kMax}, hi{-kMax, -kMax, -kMax};
  for (const SceneObject& o : sc.objects) {
    const Mesh& m = o.mesh;
    for (const Vec3d& v : m.home) {
      lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
      hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
    }
    for (const auto& fn : m.face_nodes) {
      const Vec3d a = m.home[fn[0]], b = m.home[fn[1]], d = m.home[fn[2]];
      // Barycentric coordinates of (x, y) in the face's projection on the xy plane.
      const double det = (b.x - a.x) * (d.y - a.y) - (d.x - a.x) * (b.y - a.y);
      if (det == 0) continue;
      const double u = ((xy.x - a.x) * (d.y - a.y) - (d.x - a.x) * (xy.y - a.y)) / det;
      const double w = ((b.x - a.x) * (xy.y - a.y) - (xy.x - a.x) * (b.y - a.y)) / det;
      if (u < 0 || w < 0 || u + w > 1) continue;
      best = std::max(best, a.z + u * (b.z - a.z) + w * (d.z - a.z));
    }
  }
  if (best == -kMax)
    throw SceneError(sc.file, line, "scene.contact_point",
                     "value [" + g3(xy.x) + ", " + g3(xy.y) + "] is over no face of any object; expected a point over the surface (x " +
                         g3(lo.x) + " .. " + g3(hi.x) + ", y " + g3(lo.y) + " .. " + g3(hi.y) + " m)");
  return {xy.x, xy.y, best};
}

Scene parse_table(const toml::table& root_table, const std::string& file, const std::filesystem::path& base) {
  Ctx c{file, base, {}};
  Scene sc;
  std::optional<Vec3d> contact_xy;
  unsigned contact_line = 0;
  sc.file = file;
  const TableReader root(c, root_table, "", 1, {"scene", "solver", "object", "tool", "connector"});

  // [scene]
  {
    const toml::node& n = root.req("scene", "a [scene] table with name and features");
    const TableReader r(c, as_table(root, "scene", n), "scene", line_of(n), {"name", "description", "features", "contact_point"});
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
    if (const toml::node* cp = r.opt("contact_point")) {
      r.require_feature("contact_point", *cp, "contact");
      const toml::array* a = cp->as_array();
      if (a == nullptr || a->size() != 2)
        r.fail(line_of(*cp), "contact_point", "value " + show(*cp) + " is not an array of 2 numbers; expected [x, y] in m");
      contact_xy = {r.number_of(*a->get(0), "contact_point[0]", -kMax, false, kMax, false, "[x, y] in m"),
                    r.number_of(*a->get(1), "contact_point[1]", -kMax, false, kMax, false, "[x, y] in m"), 0.0};
      contact_line = line_of(*cp);
    }
  }

  // [solver]
  {
    const toml::node& n = root.req("solver", "a [solver] table with dt");
    const TableReader r(c, as_table(root, "solver", n), "solver", line_of(n), {"dt", "integrator", "substeps", "policy", "min_displacement", "min_force", "max_level",
                                                                                 "settle_pretension"});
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
    if (const toml::node* st = r.opt("settle_pretension")) {
      if (!st->is_boolean()) r.fail(line_of(*st), "settle_pretension", "value " + show(*st) + " is not true or false");
      sc.solver.settle_pretension = st->as_boolean()->get();
    }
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
    sc.quality.insert(sc.quality.end(), b.quality.begin(), b.quality.end());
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
  if (contact_xy) sc.contact_point = place_contact(sc, *contact_xy, contact_line);
  // Last: the home configuration becomes the static equilibrium with the pre-tension in it (physical.hpp).
  if (sc.solver.settle_pretension) sc.settle = settle_pretension(sc);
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
