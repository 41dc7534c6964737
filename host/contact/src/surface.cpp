#include "hapticsim/contact/surface.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hapticsim::contact {

void validate_surface(const SurfaceView& s, const std::string& source) {
  for (std::size_t i = 0; i < s.positions.size(); ++i) {
    if (!core::is_finite(s.positions[i])) {
      std::ostringstream m;
      m << source << ": positions[" << i << "] = (" << s.positions[i].x << ", " << s.positions[i].y << ", "
        << s.positions[i].z << "): expected finite coordinates";
      throw std::invalid_argument(m.str());
    }
  }
  const auto n = static_cast<std::int64_t>(s.positions.size());
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    const Triangle& t = s.triangles[f];
    for (int k = 0; k < 3; ++k) {
      if (t[static_cast<std::size_t>(k)] < 0 || t[static_cast<std::size_t>(k)] >= n) {
        std::ostringstream m;
        m << source << ": triangles[" << f << "][" << k << "] = " << t[static_cast<std::size_t>(k)]
          << ": expected a node index in [0, " << n << ")";
        throw std::invalid_argument(m.str());
      }
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      std::ostringstream m;
      m << source << ": triangles[" << f << "] = (" << t[0] << ", " << t[1] << ", " << t[2]
        << "): expected three distinct nodes";
      throw std::invalid_argument(m.str());
    }
  }
}

}  // namespace hapticsim::contact
