// Block-scaled node displacements: error bounds, shift choice, saturation and the 32-node update in two frames.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "protocol/node_stream.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

TEST(NodeStream, SmallDisplacementsUseTheFinestScale) {
  const std::vector<std::array<float, 3>> in{{0.0001f, -0.0002f, 0.00127f}, {0.0f, 0.0f, -0.001f}};
  std::array<hp::NodeDelta, 2> out{};
  const std::uint8_t scale = hp::pack_node_deltas(in, out);
  EXPECT_EQ(scale, 0);
  EXPECT_EQ(out[0].d[2], 127);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const auto back = hp::unpack_node_delta(out[i], scale);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(back[k], in[i][k], 0.5e-5f + 1e-9f);
  }
}

TEST(NodeStream, ErrorIsBelowHalfAnLsbOfTheChosenScale) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> mag(-6.0f, -1.5f);  // 1 um .. 3 cm, stiff and soft tissue
  for (int it = 0; it < 500; ++it) {
    const float span = std::pow(10.0f, mag(rng));
    std::uniform_real_distribution<float> u(-span, span);
    std::vector<std::array<float, 3>> in(19);
    for (auto& d : in) d = {u(rng), u(rng), u(rng)};
    std::array<hp::NodeDelta, 19> out{};
    const std::uint8_t scale = hp::pack_node_deltas(in, out);
    ASSERT_EQ(scale & hp::kNodeDeltaSaturated, 0) << span;
    const float res = hp::node_delta_resolution(scale);
    float largest = 0.0f;
    for (std::size_t i = 0; i < in.size(); ++i) {
      const auto back = hp::unpack_node_delta(out[i], scale);
      for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_LE(std::fabs(back[k] - in[i][k]), 0.5f * res * 1.0001f);
        largest = std::max(largest, std::fabs(in[i][k]));
        ASSERT_NE(out[i].d[k], -128);
      }
    }
    // The scale is the finest that holds the largest component: one step finer would not.
    if ((scale & 0x0F) > 0) {
      EXPECT_GT(largest / (res * 0.5f), 127.0f);
    }
  }
}

TEST(NodeStream, HugeAndNonFiniteDisplacementsSaturate) {
  const std::vector<std::array<float, 3>> in{{100.0f, 0.0f, 0.0f}, {std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f}};
  std::array<hp::NodeDelta, 2> out{};
  const std::uint8_t scale = hp::pack_node_deltas(in, out);
  EXPECT_NE(scale & hp::kNodeDeltaSaturated, 0);
  EXPECT_EQ(scale & 0x0F, hp::kNodeDeltaMaxShift);
  EXPECT_EQ(out[0].d[0], 127);
  EXPECT_EQ(out[1].d[0], 0);
}

TEST(NodeStream, ThirtyTwoNodesTakeTwoFdFrames) {
  std::vector<std::array<float, 3>> disp(32, {0.002f, -0.001f, 0.0005f});
  std::size_t frames = 0;
  std::size_t bytes = 0;
  for (std::size_t first = 0; first < disp.size(); first += hp::kMaxStreamNodes) {
    hp::PatchState ps{};
    ps.first_node = static_cast<std::uint8_t>(first);
    ps.count = static_cast<std::uint8_t>(std::min(hp::kMaxStreamNodes, disp.size() - first));
    ps.scale = hp::pack_node_deltas(std::span(disp).subspan(first, ps.count), ps.nodes);
    std::uint8_t tid = 0;
    (void)hp::send(ps, hp::Profile::kFd, tid, [&](const hp::Frame& f) {
      ++frames;
      bytes += f.len;
    });
  }
  EXPECT_EQ(frames, 2u);
  EXPECT_EQ(bytes, 64u + 48u);
}
