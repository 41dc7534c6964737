// hapticsim-contact-reference: the converged full-mesh reference force along a tool trajectory.
//
//   hapticsim-contact-reference (--scene SCENE.toml [--object NAME] | --patch PATCH.json)
//                               --trajectory TRAJ.csv [--technique sticky_node|shrink_face|push_face]
//                               [--reach M] [--rendering normal|vector] [--out FORCES.csv]
//
// Output CSV (stdout by default): t,fx,fy,fz,in_contact,face,fn,nx,ny,nz, one row per trajectory sample:
// the force on the tool as a board renders it (N: block 655 of the net spring force on the constrained
// node(s) of the technique, [0095]: its normal component along the face normal by default, the whole vector
// with --rendering vector; plus friction where the scene has it) once the whole mesh is in static equilibrium with the constrained nodes held
// (FullMeshReference), whether the tool point is in contact, the contact face (the scene object's
// face id / the patch's face index; -1 when free; an object that mesh-connecting springs join to others is
// solved with them, the whole body, touched on its own surface only), and the spring force's component along the contact
// face's outward home normal with that normal (block 655's feedback of [0095]). Exit 0 on success, 2 on bad input
// (the message on stderr names the file, key or column, the index and the value).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"
#include "hapticsim/contact/json_patch.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/physics_bridge.hpp"
#include "hapticsim/contact/trajectory.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;

namespace {

// Bad input: one line on stderr, exit 2.
int usage(const char* why) {
  std::fprintf(stderr, "hapticsim-contact-reference: %s (see --help)\n", why);
  return 2;
}

constexpr const char* kHelp =
    "usage: hapticsim-contact-reference (--scene SCENE.toml [--object NAME] | --patch PATCH.json)\n"
    "         --trajectory TRAJ.csv [--technique sticky_node|shrink_face|push_face] [--reach M]\n"
    "         [--rendering normal|vector] [--out FORCES.csv]\n"
    "The converged full-mesh contact force (N) along a tool trajectory, as a board renders it.\n"
    "  --scene FILE       scene (TOML); --object NAME picks the object (default the first)\n"
    "  --patch FILE       a patch (JSON) instead of a scene\n"
    "  --trajectory FILE  CSV of the tool samples (t in s, point and axis in m); required\n"
    "  --technique T      sticky_node, shrink_face or push_face (default the scene tool's)\n"
    "  --reach M          how far from the surface the tool still touches (m, > 0, default 0.05)\n"
    "  --rendering R      normal: the force's component along the face normal ([0095], default); vector\n"
    "  --out FILE         CSV t,fx,fy,fz,in_contact,face,fn,nx,ny,nz (default stdout)\n"
    "exit status: 0 written, 2 bad command line or bad input (one line on stderr naming the file, key or\n"
    "column, the index and the value).\n";

std::optional<hc::Technique> technique_named(const std::string& s) {
  if (s == "sticky_node") return hc::Technique::kStickyNode;
  if (s == "shrink_face") return hc::Technique::kShrinkFace;
  if (s == "push_face") return hc::Technique::kPushFace;
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, patch_path, traj_path, out_path, object, technique, rendering = "normal";
  double reach = 0.05;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (a == "--scene") scene_path = next();
    else if (a == "--patch") patch_path = next();
    else if (a == "--trajectory") traj_path = next();
    else if (a == "--out") out_path = next();
    else if (a == "--object") object = next();
    else if (a == "--technique") technique = next();
    else if (a == "--rendering") {
      rendering = next();
      if (rendering != "normal" && rendering != "vector")
        return usage(("--rendering '" + rendering + "': expected normal or vector").c_str());
    }
    else if (a == "--reach") {
      const std::string v = next();
      char* end = nullptr;
      reach = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(reach > 0)) return usage(("--reach " + v + ": expected a length > 0 (m)").c_str());
    } else if (a == "-h" || a == "--help") {
      std::fputs(kHelp, stdout);
      return 0;
    } else {
      return usage(("unknown argument '" + a + "'").c_str());
    }
  }
  if (scene_path.empty() == patch_path.empty()) return usage("give exactly one of --scene and --patch");
  if (traj_path.empty()) return usage("--trajectory is required");

  try {
    hcn::SpringMesh sm;
    std::unique_ptr<hcn::ContactWorld> world;
    hapticsim::physics::SpringSystem sys;
    hapticsim::mesh::Scene scene;
    if (!scene_path.empty()) {
      scene = hapticsim::mesh::load_scene(scene_path);
      if (scene.objects.empty()) return usage((scene_path + ": the scene has no objects").c_str());
      std::size_t k = 0;
      if (!object.empty()) {
        k = scene.object_index(object);
        if (k == hapticsim::mesh::kNone) return usage((scene_path + ": --object '" + object + "': no such object").c_str());
      }
      const hapticsim::mesh::SceneObject& obj = scene.objects[k];
      if (technique.empty() && !scene.tools.empty()) technique = scene.tools[0].technique;
      // The object's body: the objects its mesh-connecting springs join ([0130]), the object first.
      std::vector<std::size_t> body{k};
      for (const auto& b : hapticsim::physics::scene_bodies(scene)) {
        if (std::find(b.begin(), b.end(), k) == b.end()) continue;
        for (const std::size_t o : b)
          if (o != k) body.push_back(o);
      }
      if (body.size() == 1) {
        sm = hcn::spring_mesh_from(obj.mesh, obj.material.friction);
        world = std::make_unique<hcn::ContactWorld>(sm, obj.mesh, scene_path + ": object '" + obj.name + "'");
        sys = hapticsim::physics::from_mesh(obj.mesh, hc::ForceLaw::kHooke, 2.0, {}, scene_path);
      } else {
        sm = hcn::spring_mesh_of_body(scene, body);
        world = std::make_unique<hcn::ContactWorld>(sm, scene_path + ": object '" + obj.name + "' and its connected layers");
        sys = hapticsim::physics::body_spring_system(scene, body);
      }
    } else {
      sm = hcn::read_json_patch(patch_path);
      world = std::make_unique<hcn::ContactWorld>(sm, patch_path);
      sys = hcn::spring_system_from(sm, patch_path);
    }
    if (technique.empty()) technique = "push_face";
    const auto tech = technique_named(technique);
    if (!tech) return usage(("--technique '" + technique + "': expected sticky_node, shrink_face or push_face").c_str());
    const auto traj = hcn::read_trajectory_csv(traj_path);

    hcn::SessionParams sp;
    sp.technique.technique = *tech;
    // The technique's own combination of the held nodes' forces (shrink face: the average, as the board, the
    // emulator and the host's session render it), not TechniqueParams' general default.
    sp.technique.combine = hc::default_combine(*tech);
    sp.technique.rendering = rendering == "vector" ? hc::ForceRendering::kVector : hc::ForceRendering::kNormal;
    sp.technique.max_iterations = 400;
    sp.technique.tolerance = 1e-12;
    sp.technique.relax.stop_displacement = 1e-13;
    sp.technique.relax.max_passes = 2000;
    sp.reach = reach;
    hcn::ToolPointSession session(sp);
    hcn::FullMeshReference ref(sm, *world, std::move(sys));

    FILE* out = stdout;
    if (!out_path.empty()) {
      out = std::fopen(out_path.c_str(), "w");
      if (out == nullptr) return usage((out_path + ": cannot open for writing").c_str());
    }
    std::fprintf(out, "t,fx,fy,fz,in_contact,face,fn,nx,ny,nz\n");
    int unconverged = 0;
    for (std::size_t k = 0; k < traj.size(); ++k) {
      const double dt = k == 0 ? 0.0 : traj[k].t - traj[k - 1].t;
      const hcn::ReferenceSample s = ref.sample(session, traj[k].point, traj[k].axis, dt);
      if (!s.converged) ++unconverged;
      const auto& f = s.point.out.force;
      const bool c = s.point.in_contact;
      const auto& n = s.point.out.unit_normal;
      std::fprintf(out, "%.9g,%.12g,%.12g,%.12g,%d,%d,%.12g,%.9g,%.9g,%.9g\n", traj[k].t, c ? f.x : 0.0, c ? f.y : 0.0,
                   c ? f.z : 0.0, c ? 1 : 0, c ? s.point.face : -1, c ? s.point.out.normal : 0.0, c ? n.x : 0.0,
                   c ? n.y : 0.0, c ? n.z : 0.0);
    }
    if (out != stdout) std::fclose(out);
    if (unconverged > 0) {
      std::fprintf(stderr, "hapticsim-contact-reference: %d of %zu samples did not settle within the round limit\n",
                   unconverged, traj.size());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticsim-contact-reference: %s\n", e.what());
    return 2;
  }
  return 0;
}
