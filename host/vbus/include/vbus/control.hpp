// The `vbus_*` control commands (fault injection, node error states, statistics) - documented in host/vbus/README.md.
// Kept apart from the socket code so the command language is tested without a server.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "transport/socketcand_codec.hpp"
#include "vbus/bus_channel.hpp"

namespace hapticsim::vbus {

struct ControlContext {
  std::vector<BusChannel>& channels;
  std::int64_t now;  // monotonic ns
};

// Run one control element (tokens[0] starts with "vbus_") and append exactly one reply element to `reply`:
// "< ok >", "< error WHAT: key 'K' value 'V': expected ... >" or a data element such as "< vbus_stats ... >".
void execute_control(ControlContext& ctx, const transport::socketcand::Tokens& tokens, std::string& reply);

// The stuffing mode's name as used by --stuffing and vbus_config.
[[nodiscard]] const char* to_string(Stuffing s) noexcept;
bool parse_stuffing(std::string_view s, Stuffing& out) noexcept;

}  // namespace hapticsim::vbus
