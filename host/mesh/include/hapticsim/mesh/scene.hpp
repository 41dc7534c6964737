// Scenes in TOML (schema: host/scenes/README.md): objects with their mesh source and material, tools,
// solver settings, mesh-connecting springs ([0130], fourth bullet) and the features the scene uses.
// tools/hapticsim/scene_check.py validates the same schema in Python; the two must agree (the tests
// run both on every scene in host/scenes/ and on the bad scenes in host/mesh/tests/bad_scenes/).
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hapticsim/mesh/material.hpp"
#include "hapticsim/mesh/mesh.hpp"
#include "hapticsim/mesh/physical.hpp"
#include "hapticsim/mesh/quality.hpp"
#include <optional>

namespace hapticsim::mesh {

// Names in scene files: "eq3", "symplectic_euler", "velocity_verlet", "implicit_euler" (as host/physics parses them).
enum class Integrator { kPatentEq3, kSymplecticEuler, kVelocityVerlet, kImplicitEuler };
// What the engine does when solver.dt / substeps fails the explicit stability bound (DESIGN.md Numerics).
// Names: "substep", "switch_integrator", "refuse".
enum class StabilityPolicy { kSubstep, kSwitchIntegrator, kRefuse };

[[nodiscard]] const char* to_string(Integrator i);
[[nodiscard]] const char* to_string(StabilityPolicy p);

struct SolverSettings {
  double dt = 1e-3;  // s, the host step
  Integrator integrator = Integrator::kSymplecticEuler;
  unsigned substeps = 1;
  StabilityPolicy policy = StabilityPolicy::kSubstep;
  // Block 360's continue rule ([0060]-[0061]): a node keeps moving while its step exceeds min_displacement
  // (m) or its net force exceeds min_force (N, negative: not used), and never beyond level max_level of
  // connectedness to the displaced set (0: no cap).
  double min_displacement = 1e-7;
  double min_force = -1.0;
  unsigned max_level = 0;
  // The pre-tension is settled at load (home anchors moved so the loaded geometry is the static equilibrium,
  // physical.hpp). Off: the homes stay the loaded geometry and a pre-tensioned surface contracts until held.
  bool settle_pretension = true;
};

struct ToolSpec {
  std::string name;
  std::string kind;       // probe | grasper | cautery | scalpel
  std::string technique;  // sticky_node | shrink_face | push_face ([0087]-[0101])
  unsigned device = 0;    // which haptic interface component drives it
  [[nodiscard]] bool cuts() const { return kind == "cautery" || kind == "scalpel"; }
};

struct SceneObject {
  std::string name;
  std::string source;  // human-readable: "disc(radius=0.05, rings=12)" or the OBJ path
  Material material;
  Mesh mesh;
};

// One mesh-connecting spring between node_a of object_a and node_b of object_b (indices into
// Scene::objects). Data only: the physics issue evaluates its force with core::spring_force.
struct ConnectorSpring {
  Index object_a = 0, node_a = 0, object_b = 0, node_b = 0;
  double rest_length = 0;  // m, k_r * home distance (not zero, unlike home springs)
  double ks = 0;           // N/m
  double kd = 0;           // N s/m
};

struct Scene {
  std::string file;  // as given to load_scene (for messages)
  std::string name;
  std::vector<std::string> features;
  SolverSettings solver;
  std::vector<SceneObject> objects;
  std::vector<ToolSpec> tools;
  std::vector<ConnectorSpring> connector_springs;
  std::vector<MeshQuality> quality;  // per object: its surface as loaded (quality.hpp)
  // [scene] contact_point = [x, y]: the point of the surface the tools start at, found straight down (-z, the
  // scene's down) from above; the topmost face of any object there.
  std::optional<Vec3d> contact_point;
  SettleReport settle;  // how the pre-tension was settled at load (physical.hpp)

  [[nodiscard]] bool has_feature(std::string_view f) const;
  // Index into objects, or kNone. O(objects).
  [[nodiscard]] Index object_index(std::string_view name) const;
};

// The features a scene may declare. Sections that belong to a feature are errors when it is not declared.
[[nodiscard]] const std::vector<std::string>& known_features();

// A scene error: "<file>:<line>: <key path>: <what>; expected <what>". key_path like
// "object[0].material.ks" (0-based array index); line 0 if unknown.
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string file, unsigned line, std::string key_path, const std::string& message);
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] unsigned line() const { return line_; }
  [[nodiscard]] const std::string& key_path() const { return key_path_; }

 private:
  std::string file_;
  unsigned line_;
  std::string key_path_;
};

// Parses, validates and builds every object (build_mesh validation included) and the connector
// springs. OBJ paths are relative to the scene file's directory. An object may have at most 2,000,000
// nodes. Throws SceneError at the first problem. O(total nodes + faces log faces), plus
// O(Na * Nb) per "nearest" connector.
[[nodiscard]] Scene load_scene(const std::filesystem::path& file);
// The same from text; `file` names it in messages, `base_dir` resolves OBJ paths.
[[nodiscard]] Scene parse_scene(std::string_view text, const std::string& file, const std::filesystem::path& base_dir);

}  // namespace hapticsim::mesh
