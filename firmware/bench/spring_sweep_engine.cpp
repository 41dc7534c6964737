#include "bench/spring_sweep_engine.hpp"

namespace hapticsim::bench {

void SpringSweepEngine::configure(int nodes) {
  n_ = nodes < 3 ? 3 : (nodes > kMaxNodes ? kMaxNodes : nodes);
  for (int i = 0; i < n_; ++i) {
    // Nodes on a 1 cm grid, 8 per row.
    home_[i] = V{0.01f * static_cast<float>(i % 8), 0.01f * static_cast<float>(i / 8), 0.0f};
    x_[i] = home_[i];
    v_[i] = V{};
    home_len_[i] = 0.0f;
  }
  springs_ = 0;
  for (int i = 0; i < n_; ++i) {
    for (int k = 1; k <= 3; ++k) {
      a_[springs_] = static_cast<std::uint8_t>(i);
      b_[springs_] = static_cast<std::uint8_t>((i + k) % n_);
      len_[springs_] = core::norm(home_[(i + k) % n_] - home_[i]);
      ++springs_;
    }
  }
}

fw::ContactResult SpringSweepEngine::step(const fw::ToolState& tool, float dt) {
  for (int i = 0; i < n_; ++i) f_[i] = V{};
  for (int s = 0; s < springs_; ++s) {
    const int a = a_[s];
    const int b = b_[s];
    const V f = core::spring_force<float>(x_[a], x_[b], edge_, len_[s], dt, &len_[s]);
    f_[a] += f;
    f_[b] -= f;
  }
  for (int i = 0; i < n_; ++i) {
    f_[i] += core::spring_force<float>(x_[i], home_[i], home_spring_, home_len_[i], dt, &home_len_[i]);
  }
  // Node 0 is held by the tool (the sticky node); the others move under their net force (semi-implicit
  // Euler, equation (3) of the patent with the velocity updated first).
  const float k = dt / mass_;
  for (int i = 1; i < n_; ++i) {
    v_[i] += f_[i] * k;
    x_[i] += v_[i] * dt;
  }
  x_[0] = tool.point;
  fw::ContactResult r;
  r.force = f_[0];
  r.in_contact = true;
  r.cut_force_n = core::norm(f_[0]);
  return r;
}

}  // namespace hapticsim::bench
