// A stand-in contact engine of the cycle bench (the standin_spring_sweep rows): per tick the net spring force
// ([0055] equations (1)-(2), core/spring_force.hpp) of every spring of an n-node patch - three edge springs per
// node, as a triangle mesh has about three edges per vertex, plus one home spring per node - then an explicit
// node update, returning the reaction on the node the tool holds. The cost of sweeping every spring once,
// behind the same ContactEngine interface as the boards' engine.
#pragma once

#include <cstdint>

#include "app/contact_engine.hpp"
#include "core/spring_force.hpp"

namespace hapticsim::bench {

class SpringSweepEngine final : public fw::ContactEngine {
 public:
  static constexpr int kMaxNodes = 64;
  static constexpr int kMaxSprings = 3 * kMaxNodes;

  void configure(int nodes);
  fw::ContactResult step(const fw::ToolState& tool, float dt) override;
  int nodes() const { return n_; }

 private:
  using V = core::Vec3<float>;
  int n_ = 0;
  int springs_ = 0;
  V x_[kMaxNodes]{};
  V v_[kMaxNodes]{};
  V home_[kMaxNodes]{};
  V f_[kMaxNodes]{};
  float home_len_[kMaxNodes]{};
  std::uint8_t a_[kMaxSprings]{};
  std::uint8_t b_[kMaxSprings]{};
  float len_[kMaxSprings]{};
  // Constants, not members with initialisers: a static engine is then all zero bytes and sits in .bss.
  static constexpr core::SpringParams<float> edge_{200.0f, 0.5f, 0.01f};
  static constexpr core::SpringParams<float> home_spring_{50.0f, 0.2f, 0.0f};
  static constexpr float mass_ = 0.002f;
};

}  // namespace hapticsim::bench
