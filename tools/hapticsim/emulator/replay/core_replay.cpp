// Replay program for the emulator cross-check: runs the board's tick of the C++ firmware core
// (firmware/core/board_tick.hpp: the patch store, block 540 face tracking, the contact events, method 600) on a
// patch and tool trajectory read from stdin, in the text format documented in
// hapticsim/emulator/crosscheck.py, and prints one line per tick: fx fy fz fn in_contact face, f the force the
// tick renders on the tool (block 655 under the input's rendering, [0095]).
// Built on the fly by tools/tests/test_emulator_crosscheck.py (g++ -std=c++20 -I firmware); it is a test
// harness on the host, not firmware, so it may use iostreams.
#include <cstdio>
#include <iostream>
#include <string>

#include "core/board_tick.hpp"
#include "core/patch.hpp"
#include "core/patch_store.hpp"

namespace core = hapticsim::core;
using T = double;
using PatchT = core::Patch<T, 64, 256, 128>;

static bool expect(std::istream& in, const char* key, long& n) {
  std::string k;
  in >> k >> n;
  if (!in || k != key) {
    std::fprintf(stderr, "replay input: expected '%s <n>', got '%s'\n", key, k.c_str());
    return false;
  }
  return true;
}

int main() {
  static core::PatchStore<PatchT> store;  // large: keep it off the stack
  if (!store.begin(1).ok()) return 2;
  PatchT& p = store.back();
  long n = 0;
  if (!expect(std::cin, "nodes", n)) return 2;
  for (long i = 0; i < n; ++i) {
    core::NodeInit<T> ni;
    int ring = 0;
    std::cin >> ni.position.x >> ni.position.y >> ni.position.z >> ni.home.x >> ni.home.y >> ni.home.z >> ni.mass >>
        ni.home_spring.ks >> ni.home_spring.kd >> ring;
    ni.fixed = ring != 0;
    const core::Status s = p.add_node(ni);
    if (!std::cin || !s.ok()) {
      std::fprintf(stderr, "node %ld: %s (%s)\n", i, core::to_string(s.code), core::to_string(s.field));
      return 2;
    }
  }
  if (!expect(std::cin, "springs", n)) return 2;
  for (long k = 0; k < n; ++k) {
    int a = 0, b = 0;
    core::SpringParams<T> sp;
    std::cin >> a >> b >> sp.ks >> sp.kd >> sp.rest;
    const core::Status s = p.add_spring(a, b, sp);
    if (!std::cin || !s.ok()) {
      std::fprintf(stderr, "spring %ld: %s\n", k, core::to_string(s.code));
      return 2;
    }
  }
  if (!expect(std::cin, "faces", n)) return 2;
  for (long f = 0; f < n; ++f) {
    int a = 0, b = 0, c = 0;
    std::cin >> a >> b >> c;
    if (!std::cin || !p.add_face(a, b, c).ok()) {
      std::fprintf(stderr, "face %ld rejected\n", f);
      return 2;
    }
  }
  long contact_face = 0, technique = 0, combine = 0, iterations = 1, push_on_current = 1, rendering = 0, ticks = 0;
  T dt = T(1e-3);
  std::string key;
  if (!expect(std::cin, "contact_face", contact_face) || !expect(std::cin, "technique", technique) ||
      !expect(std::cin, "combine", combine) || !expect(std::cin, "iterations", iterations) ||
      !expect(std::cin, "push_on_current", push_on_current) || !expect(std::cin, "rendering", rendering) ||
      rendering < 0 || rendering > static_cast<long>(core::ForceRendering::kVector)) {
    return 2;
  }
  std::cin >> key >> dt;
  if (key != "dt" || !expect(std::cin, "ticks", ticks)) return 2;

  core::TechniqueParams<T> prm;
  prm.technique = static_cast<core::Technique>(technique);
  prm.combine = combine == 0 ? core::ForceCombine::kAverage : core::ForceCombine::kBarycentric;
  prm.dt = dt;
  prm.rendering = static_cast<core::ForceRendering>(rendering);
  prm.propagation = core::Propagation::kFullLoop;  // converged every tick: compared in holds
  static core::BoardTick<PatchT> tick;
  const core::Status ps = tick.set_params(prm, T(1));
  // Push face may choose its face on the current (deformed) positions, as the board does, or on home ([0108]
  // allows both); the other techniques always decide on home.
  tick.set_push_face_on_current(push_on_current != 0);
  const core::Status pub = store.publish();
  if (!ps.ok() || !pub.ok()) {
    std::fprintf(stderr, "replay input: %s (%s)\n", core::to_string(ps.ok() ? pub.code : ps.code),
                 core::to_string(ps.ok() ? pub.field : ps.field));
    return 2;
  }
  // A first contact is searched from the face the host built the patch around, as on the board.
  (void)tick.take_pending(store, static_cast<int>(contact_face));
  for (long t = 0; t < ticks; ++t) {
    core::Vec3<T> tool{}, axis{};
    std::cin >> tool.x >> tool.y >> tool.z >> axis.x >> axis.y >> axis.z;
    if (!std::cin) {
      std::fprintf(stderr, "tick %ld: bad tool line\n", t);
      return 2;
    }
    if (!core::usable_tool_pose(tool, axis)) {
      std::fprintf(stderr, "tick %ld: unusable tool pose\n", t);
      return 2;
    }
    tick.input().tool_point = tool;
    const core::TickResult<T> r = tick.tick(store.active(), axis);
    if (!r.in_contact) {
      std::printf("0 0 0 0 0 -1\n");
      continue;
    }
    if (!r.status.ok()) {
      std::fprintf(stderr, "tick %ld: method600 %s\n", t, core::to_string(r.status.code));
      return 3;
    }
    std::printf("%.12g %.12g %.12g %.12g 1 %d\n", r.force.x, r.force.y, r.force.z, r.normal, r.face);
  }
  return 0;
}
