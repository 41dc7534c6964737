#include "hapticsim/app/bus_time.hpp"

#include "protocol/frame_timing.hpp"

namespace hapticsim::app {

double frame_bus_time_s(std::size_t len, bool fd) {
  // The profiles' rates (protocol/README.md "Profiles and bus budget"): 1 Mbit/s nominal, FD data 5 Mbit/s.
  return static_cast<double>(protocol::worst_case_frame_time_ns(len, fd, fd, 1'000'000, 5'000'000)) * 1e-9;
}

}  // namespace hapticsim::app
