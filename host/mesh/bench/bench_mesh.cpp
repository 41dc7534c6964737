// Mesh build with adjacency for 10k / 100k / 1M-node grids and level-n ring queries, each next to a
// baseline measured in the same run:
//  - build: the textbook half-edge construction that pairs return springs through a
//    std::map<(a, b), half-edge> (no validation at all), against build_mesh (full validation + CSR pairing);
//  - rings: a breadth-first search that clears an O(N) visited array per query, against RingFinder
//    (stamped marks, O(ring) per query).
// A tiny harness rather than Google Benchmark so the table can carry the ratio column. Times are this
// process's CPU time (the build machines are shared; on an idle machine it equals wall time, the code
// being single-threaded).
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <map>
#include <queue>
#include <vector>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/rings.hpp"
#include "hapticsim/cli.hpp"

namespace hm = hapticsim::mesh;
using hm::Index;

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

template <typename Fn>
double median_seconds(int reps, Fn&& fn) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const double a = cpu_seconds();
    fn();
    t.push_back(cpu_seconds() - a);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Baseline: the usual map-based half-edge build (origin, twin, next, face per half-edge).
struct NaiveHalfEdges {
  std::vector<Index> origin, twin, next, face;
};
NaiveHalfEdges naive_build(const hm::Surface& s) {
  NaiveHalfEdges h;
  const std::size_t n = 3 * s.faces.size();
  h.origin.assign(n, 0);
  h.twin.assign(n, hm::kNone);
  h.next.assign(n, 0);
  h.face.assign(n, 0);
  std::map<std::pair<Index, Index>, Index> by_ends;
  for (std::size_t f = 0; f < s.faces.size(); ++f)
    for (std::size_t c = 0; c < 3; ++c) {
      const auto i = static_cast<Index>(3 * f + c);
      h.origin[i] = s.faces[f][c];
      h.next[i] = static_cast<Index>(3 * f + (c + 1) % 3);
      h.face[i] = static_cast<Index>(f);
      by_ends[{s.faces[f][c], s.faces[f][(c + 1) % 3]}] = i;
    }
  for (const auto& [ends, i] : by_ends) {
    const auto it = by_ends.find({ends.second, ends.first});
    if (it != by_ends.end()) h.twin[i] = it->second;
  }
  return h;
}

std::size_t naive_bytes(const NaiveHalfEdges& h, const hm::Surface& s) {
  // What the baseline keeps per mesh (half-edges plus the node array it was given), without the map.
  return (h.origin.capacity() + h.twin.capacity() + h.next.capacity() + h.face.capacity()) * sizeof(Index) +
         s.nodes.capacity() * sizeof(hm::Vec3d);
}

void bfs_baseline(const hm::Mesh& m, Index seed, std::uint32_t levels, std::vector<Index>& out) {
  std::vector<char> seen(m.node_count(), 0);  // the O(N) per query the stamps avoid
  out.clear();
  out.push_back(seed);
  seen[seed] = 1;
  std::size_t b = 0;
  for (std::uint32_t l = 0; l < levels; ++l) {
    const std::size_t e = out.size();
    for (std::size_t i = b; i < e; ++i)
      hm::for_each_outgoing(m, out[i], [&](Index h) {
        const Index t = hm::terminal_node(m, h);
        if (seen[t] == 0) {
          seen[t] = 1;
          out.push_back(t);
        }
      });
    b = e;
  }
}

}  // namespace

int main(int argc, char** argv) {
  hapticsim::cli::no_options(argc, argv, "hapticsim-mesh-bench",
                             "usage: hapticsim-mesh-bench\n"
                             "Mesh build with adjacency (10k / 100k / 1M-node grids, validation included) and level-n\n"
                             "ring queries, each next to a baseline measured in the same run; median CPU time (ms, ns\n"
                             "per node). Prints a table on stdout. No options.\n"
                             "exit status: 0 done, 2 bad command line (one line on stderr).\n");
  std::printf("mesh build with adjacency (grid, validation included, median CPU time)\n");
  std::printf("%-10s %10s %12s %12s %11s %13s %13s %8s\n", "case", "nodes", "build ms", "ns/node", "bytes/node",
              "baseline ms", "base ns/node", "ratio");
  hm::Mesh big;
  for (unsigned side : {99u, 316u, 999u}) {
    const hm::Surface s = hm::make_grid(side, side, 1.0, 1.0);
    const int reps = side > 500 ? 3 : 7;
    hm::Mesh m;
    const double t_build = median_seconds(reps, [&] { m = hm::build_mesh(s.nodes, s.faces, {}); });
    NaiveHalfEdges nh;
    const double t_naive = median_seconds(reps, [&] { nh = naive_build(s); });
    const double nodes = static_cast<double>(m.node_count());
    char name[32];
    std::snprintf(name, sizeof name, "grid %uk", static_cast<unsigned>((m.node_count() + 500) / 1000));
    std::printf("%-10s %10zu %12.2f %12.1f %11.1f %13.2f %13.1f %7.2fx\n", name, m.node_count(), t_build * 1e3,
                t_build * 1e9 / nodes, static_cast<double>(m.memory_bytes()) / nodes, t_naive * 1e3, t_naive * 1e9 / nodes,
                t_naive / t_build);
    std::printf("%-10s %10s %12s %12s %11.1f   (baseline bytes/node, without its map)\n", "", "", "", "",
                static_cast<double>(naive_bytes(nh, s)) / nodes);
    if (side == 999u) big = std::move(m);
  }

  std::printf("\nlevel-n ring queries on the %zu-node grid, centre seed (median CPU time per query)\n", big.node_count());
  std::printf("%-8s %10s %14s %16s %8s\n", "levels", "ring nodes", "RingFinder us", "O(N) BFS us", "ratio");
  const Index centre = static_cast<Index>(big.node_count() / 2);
  hm::RingFinder finder;
  hm::Rings rings;
  std::vector<Index> tmp;
  const std::vector<Index> seeds{centre};
  for (std::uint32_t levels : {1u, 2u, 4u, 8u, 32u}) {
    // Batches of queries per sample: one query can be shorter than the clock read itself.
    constexpr int kBatch = 200;
    const double t_ring = median_seconds(21, [&] {
      for (int i = 0; i < kBatch; ++i) finder.find(big, seeds, levels, rings);
    }) / kBatch;
    const double t_bfs = median_seconds(11, [&] {
      for (int i = 0; i < kBatch / 10; ++i) bfs_baseline(big, centre, levels, tmp);
    }) / (kBatch / 10);
    if (tmp.size() != rings.nodes.size()) {
      std::fprintf(stderr, "mismatch: %zu vs %zu nodes\n", tmp.size(), rings.nodes.size());
      return 1;
    }
    std::printf("%-8u %10zu %14.3f %16.3f %7.1fx\n", levels, rings.nodes.size(), t_ring * 1e6, t_bfs * 1e6, t_bfs / t_ring);
  }
  return 0;
}
