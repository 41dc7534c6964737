#include "hapticsim/physics/poke_metrics.hpp"

#include <algorithm>
#include <cmath>

namespace hapticsim::physics {

DisplacementError displacement_error(std::span<const Vec3d> simulated, std::span<const Vec3d> reference,
                                     std::span<const Vec3d> home, double depth, double significance) {
  if (simulated.size() != reference.size() || simulated.size() != home.size()) {
    throw PhysicsError("displacement_error: " + std::to_string(simulated.size()) + " simulated, " +
                       std::to_string(reference.size()) + " reference and " + std::to_string(home.size()) +
                       " home positions: expected the same count");
  }
  DisplacementError e;
  const double floor = significance * std::fabs(depth);
  double sum = 0.0;
  for (std::size_t i = 0; i < simulated.size(); ++i) {
    const double err = core::norm(simulated[i] - reference[i]);
    e.max = std::max(e.max, err);
    if (core::norm(reference[i] - home[i]) >= floor || core::norm(simulated[i] - home[i]) >= floor) {
      sum += err * err;
      ++e.counted;
    }
  }
  e.rms = e.counted > 0 ? std::sqrt(sum / static_cast<double>(e.counted)) : 0.0;
  return e;
}

}  // namespace hapticsim::physics
