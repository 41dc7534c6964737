// hapticsim-cut-stress: random cut strokes with the mesh invariants checked after every face transition, on the
// disc, a grid, a closed icosphere, the layered organ's outer surface, an organ written to and read from an OBJ file
// and the example scenes' imported OBJ organ (host/scenes/meshes/organ_cm.obj). Prints the
// seed it ran, the strokes and transitions per surface, the invariant failures, the smallest corner angle the
// cuts left and the faces by smallest angle before and after a stroke; exits 1 on any failure (with the first
// failure's stroke, step and report).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "hapticsim/cli.hpp"
#include "random_strokes.hpp"

namespace {

constexpr const char* kHelp =
    "usage: hapticsim-cut-stress [--strokes N] [--seed S]\n"
    "Random cut strokes (starts inside faces, on nodes and on edges; long and tiny moves, reversals, moves onto\n"
    "nodes and edges, across open boundaries, over earlier cuts) on six surfaces, with the mesh invariants checked\n"
    "after every begin, advance and end.\n"
    "  --strokes N   strokes in all, shared evenly by the six surfaces (default 10000, 6 ... 10000000)\n"
    "  --seed S      random seed (default 20261222; the seed of surface k is S + k)\n"
    "  --samples     feed each move as the host's tool samples arrive (points on the surface at most 0.25 mean\n"
    "                edges apart) instead of one advance() to its end\n"
    "  --dump-worst  print each surface's worst stroke: its tool points and its cut polyline (homes, m)\n"
    "  --help, -h    this text\n"
    "exit status: 0 no invariant failure, 1 a failure (printed), 2 a bad command line\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace hapticsim::cutting::stress;
  constexpr std::string_view prog = "hapticsim-cut-stress";
  hapticsim::cli::help_on_request(argc, argv, kHelp);
  int strokes = 10000;
  std::uint32_t seed = 20261222;
  bool dump = false, samples = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if ((a == "--strokes" || a == "--seed") && i + 1 >= argc)
      hapticsim::cli::usage_error(prog, std::string(a) + ": expected a value");
    if (a == "--dump-worst") {
      dump = true;
    } else if (a == "--samples") {
      samples = true;
    } else if (a == "--strokes") {
      strokes = static_cast<int>(hapticsim::cli::number(prog, a, argv[++i], 6, 1e7));
    } else if (a == "--seed") {
      seed = static_cast<std::uint32_t>(hapticsim::cli::number(prog, a, argv[++i], 0, 4294967295.0));
    } else {
      hapticsim::cli::usage_error(prog, "unknown option '" + std::string(a) + "'");
    }
  }
  const Shape shapes[] = {Shape::kDisc,         Shape::kGrid,     Shape::kSphere,
                          Shape::kLayeredOrgan, Shape::kObjOrgan, Shape::kSceneOrgan};
  constexpr int kShapes = static_cast<int>(std::size(shapes));
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::printf("cut stress: %d strokes, seed %u, %s\n", strokes, static_cast<unsigned>(seed),
              samples ? "each move fed as tool samples at most 0.25 mean edges apart" : "each move one advance()");
  std::printf("Hausdorff distance between the cut polyline and the tool's path projected on the surface, in mean edges, over the\n"
              "strokes that end inside the mesh and stay on a flat mesh's outline; its directed parts: the cut's distance to\n"
              "the tool path (does the cut stray?) and the tool path's distance to the cut (where did the cut not follow?)\n");
  std::printf("| surface | strokes | face transitions | invariant failures | min angle, one cut (deg) | min angle, cut again (deg) "
              "| Hausdorff max | p99 | cut to tool max | p99 | tool to cut max | p99 | strokes measured |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  AngleHistogram before, after;
  int failures = 0, total = 0;
  unsigned long long transitions = 0;
  std::string first;
  for (std::size_t k = 0; k < std::size(shapes); ++k) {
    const int n = strokes / kShapes + (static_cast<int>(k) < strokes % kShapes ? 1 : 0);
    const StrokeReport r = run_strokes(shapes[k], n, seed + static_cast<std::uint32_t>(k), samples);
    std::printf("| %s | %d | %llu | %d | %.2f | %.3f |", to_string(shapes[k]), r.strokes,
                static_cast<unsigned long long>(r.transitions), r.failures, std::asin(r.min_sine_one_cut) * kDeg,
                std::asin(r.min_sine_any) * kDeg);
    for (const auto* v : {&r.hausdorff, &r.cut_to_tool, &r.tool_to_cut}) {
      std::vector<double> hd = *v;
      std::sort(hd.begin(), hd.end());
      const double hmax = hd.empty() ? 0.0 : hd.back();
      const double h99 = hd.empty() ? 0.0 : hd[static_cast<std::size_t>(0.99 * static_cast<double>(hd.size() - 1) + 0.5)];
      std::printf(" %.3f | %.3f |", hmax, h99);
    }
    std::printf(" %zu |\n", r.hausdorff.size());
    if (dump && r.worst.distance >= 0) {
      std::printf("worst stroke: %.3f mean edges (cut to tool path %.3f, tool path to cut %.3f)\n", r.worst.distance,
                  r.worst.cut_to_tool, r.worst.tool_to_cut);
      for (std::size_t i = 0; i < r.worst.tools.size(); ++i)
        std::printf("  tool %zu: %.6f %.6f %.6f transitions %d\n", i, r.worst.tools[i].x, r.worst.tools[i].y,
                    r.worst.tools[i].z, i == 0 ? 0 : r.worst.transitions[i - 1]);
      for (const auto& q : r.worst.cut) std::printf("  cut: %.6f %.6f %.6f\n", q.x, q.y, q.z);
    }
    std::fflush(stdout);
    failures += r.failures;
    total += r.strokes;
    transitions += r.transitions;
    if (first.empty()) first = r.first_failure;
    for (std::size_t b = 0; b < 6; ++b) {
      before.count[b] += r.before.count[b];
      after.count[b] += r.after_one.count[b];
    }
  }
  std::printf("\nfaces by smallest corner angle, every surface (each mesh uncut, and after its first stroke):\n");
  std::printf("| faces | < 1 deg | 1-2 deg | 2-5 deg | 5-10 deg | 10-20 deg | >= 20 deg |\n|---|---|---|---|---|---|---|\n");
  for (const auto* h : {&before, &after}) {
    std::printf("| %s |", h == &before ? "uncut" : "after one stroke");
    for (std::size_t b = 0; b < 6; ++b) std::printf(" %llu |", static_cast<unsigned long long>(h->count[b]));
    std::printf("\n");
  }
  std::printf("total: %d strokes, %llu face transitions, %d invariant failures (seed %u)\n", total, transitions, failures,
              static_cast<unsigned>(seed));
  if (failures > 0) {
    std::fprintf(stderr, "first failure: %s\n", first.c_str());
    return 1;
  }
  return 0;
}
