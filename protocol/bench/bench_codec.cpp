// Encode and decode cost per CAN frame, against a baseline measured in the same run: copying the frame's bytes
// (what any codec must at least do). Prints one table; ratios are what to compare across machines.
//
//   protocol_bench [iterations-scale]
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "protocol/node_stream.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/spec_testing.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

namespace {

volatile std::uint64_t g_sink = 0;

// Folds all 64 bytes of a frame buffer into one word (8 independent loads and xors, a few ns): the sink that
// stops the compiler from dropping the parts of an encoding nobody reads. The baseline pays the same.
std::uint64_t fold(const std::array<std::uint8_t, 64>& b) {
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < 64; i += 8) {
    std::uint64_t w = 0;
    std::memcpy(&w, b.data() + i, 8);
    acc ^= w;
  }
  return acc;
}

// Best of 5 runs of `iters` calls of fn(); fn returns how many frames it handled.
template <typename F>
double ns_per_frame(std::size_t iters, F&& fn) {
  double best = 1e300;
  for (int run = 0; run < 5; ++run) {
    std::uint64_t frames = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < iters; ++i) frames += fn();
    const auto t1 = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
    best = std::min(best, ns / static_cast<double>(frames));
  }
  return best;
}

template <typename Msg>
std::vector<hp::Frame> frames_of(const Msg& m, hp::Profile p) {
  std::vector<hp::Frame> out;
  std::uint8_t tid = 0;
  (void)hp::send(m, p, tid, [&](const hp::Frame& f) { out.push_back(f); });
  return out;
}

struct Row {
  const char* name;
  double ns;
};

}  // namespace

int main(int argc, char** argv) {
  const std::size_t scale = argc > 1 ? static_cast<std::size_t>(std::strtoul(argv[1], nullptr, 10)) : 1;
  const std::size_t n = 200000 * (scale == 0 ? 1 : scale);
  std::mt19937 rng(1);

  hp::ToolState ts{};
  ts.tick = 123456;
  ts.point = {0.01f, -0.02f, 0.1f};
  ts.axis = {0.0f, 0.6f, -0.8f};
  hp::PatchState ps{};
  {
    std::array<std::array<float, 3>, 19> d{};
    for (auto& v : d) v = {0.001f, -0.0005f, 0.0002f};
    ps.count = 19;
    ps.scale = hp::pack_node_deltas(d, ps.nodes);
  }
  hp::PatchDownload pd{};
  hp::testing::randomize(pd, rng);
  pd.node_count = 32;
  pd.spring_count = 128;
  pd.face_count = 64;
  pd.ring_count = 32;
  for (auto& x : pd.nodes) hp::testing::randomize(x, rng);
  for (auto& x : pd.springs) hp::testing::randomize(x, rng);

  const auto ts_frames = frames_of(ts, hp::Profile::kFd);
  const auto ps_frames = frames_of(ps, hp::Profile::kFd);
  const auto pd_frames = frames_of(pd, hp::Profile::kFd);
  const auto pd_classic = frames_of(pd, hp::Profile::kClassic);

  std::array<std::uint8_t, 64> scratch{};
  std::vector<Row> rows;
  rows.push_back({"baseline: copy + checksum one 64-byte frame", ns_per_frame(n, [&] {
                    std::memcpy(scratch.data(), ps_frames[0].data.data(), 64);
                    scratch[0] = static_cast<std::uint8_t>(scratch[0] + 1);
                    g_sink = g_sink + fold(scratch);
                    return 1u;
                  })});
  rows.push_back({"encode tool_state (FD, 20 B)", ns_per_frame(n, [&] {
                    std::uint8_t tid = 0;
                    ts.tick++;
                    (void)hp::send(ts, hp::Profile::kFd, tid, [](const hp::Frame& f) { g_sink = g_sink + fold(f.data); });
                    return 1u;
                  })});
  rows.push_back({"decode tool_state (FD, 20 B)", ns_per_frame(n, [&] {
                    hp::ToolState out{};
                    (void)hp::decode(ts_frames[0].bytes(), out);
                    float f = out.jaw;
                    for (int k = 0; k < 3; ++k) f += out.point[k] + out.axis[k];
                    g_sink = g_sink + out.tick + out.flags + static_cast<std::uint64_t>(f * 1e6f);
                    return 1u;
                  })});
  rows.push_back({"encode patch_state 19 nodes (FD, 64 B)", ns_per_frame(n, [&] {
                    std::uint8_t tid = 0;
                    ps.seq++;
                    (void)hp::send(ps, hp::Profile::kFd, tid, [](const hp::Frame& f) { g_sink = g_sink + fold(f.data); });
                    return 1u;
                  })});
  rows.push_back({"reassemble+decode patch_state (FD, 64 B)", ns_per_frame(n, [&] {
                    static hp::Reassembler<1, 64> rx(hp::Profile::kFd, 1000);
                    const hp::FeedResult r = rx.feed(ps_frames[0].id, ps_frames[0].bytes(), 0);
                    hp::PatchState out{};
                    (void)hp::decode(r.payload, out);
                    int acc = out.count;
                    for (std::size_t k = 0; k < out.count; ++k) acc += out.nodes[k].d[0] + out.nodes[k].d[1] + out.nodes[k].d[2];
                    g_sink = g_sink + static_cast<std::uint64_t>(acc);
                    return 1u;
                  })});
  const std::size_t np = n / pd_frames.size() + 1;
  rows.push_back({"encode patch_download 2489 B (FD, per frame)", ns_per_frame(np, [&] {
                    std::uint8_t tid = 0;
                    pd.patch_id++;
                    (void)hp::send(pd, hp::Profile::kFd, tid, [](const hp::Frame& f) { g_sink = g_sink + fold(f.data); });
                    return static_cast<unsigned>(pd_frames.size());
                  })});
  hp::Reassembler<1, hp::PatchDownload::kMaxSize> rx_pd(hp::Profile::kFd, 1000000);
  std::uint64_t t = 0;
  rows.push_back({"reassemble+decode patch_download (FD, per frame)", ns_per_frame(np, [&] {
                    hp::FeedResult r{};
                    t += 2000000;  // past the duplicate window: the same transfer id is a new transfer
                    for (const auto& f : pd_frames) r = rx_pd.feed(f.id, f.bytes(), t);
                    hp::PatchDownload out{};
                    (void)hp::decode(r.payload, out);
                    g_sink = g_sink + out.node_count + static_cast<std::uint64_t>(out.springs[127].k_s);
                    return static_cast<unsigned>(pd_frames.size());
                  })});
  hp::Reassembler<1, hp::PatchDownload::kMaxSize> rx_cl(hp::Profile::kClassic, 1000000);
  rows.push_back({"reassemble+decode patch_download (classic, per frame)", ns_per_frame(np / 8 + 1, [&] {
                    hp::FeedResult r{};
                    t += 2000000;
                    for (const auto& f : pd_classic) r = rx_cl.feed(f.id, f.bytes(), t);
                    hp::PatchDownload out{};
                    (void)hp::decode(r.payload, out);
                    g_sink = g_sink + out.node_count + static_cast<std::uint64_t>(out.springs[127].k_s);
                    return static_cast<unsigned>(pd_classic.size());
                  })});

  const double base = rows[0].ns;
  std::printf("%-56s %12s %10s\n", "case", "ns/frame", "x baseline");
  for (const Row& r : rows) std::printf("%-56s %12.1f %10.1f\n", r.name, r.ns, r.ns / base);
  std::printf("(best of 5 runs, %zu iterations; sink %llu)\n", n, static_cast<unsigned long long>(g_sink % 10));
  return 0;
}
