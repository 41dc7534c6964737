// Bus time of one frame for the host's bus-load figure.
#pragma once
#include <cstddef>

namespace hapticsim::app {

// Seconds the bus is held by a frame of `len` data bytes (CAN FD with bit-rate switch when `fd`), at the
// profile's rates, worst-case bit stuffing: the one frame-time model, protocol/frame_timing.hpp.
[[nodiscard]] double frame_bus_time_s(std::size_t len, bool fd);

}  // namespace hapticsim::app
