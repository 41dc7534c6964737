// A tool trajectory as CSV: a header naming the columns t,x,y,z,ax,ay,az (any order, other columns
// ignored), then one sample per line: time (s, strictly increasing), tool point (m) and tool axis
// (tool point -> handle, any non-zero length; normalised here). Blank lines and lines starting
// with '#' are skipped. Errors throw std::invalid_argument "<file>:<line>: column <name> = <value>:
// expected <what>".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hapticsim/contact/surface.hpp"

namespace hapticsim::contact {

struct TrajectorySample {
  double t = 0;
  Vec3 point{};
  Vec3 axis{0, 0, 1};
};

std::vector<TrajectorySample> read_trajectory_csv(const std::filesystem::path& file);
std::vector<TrajectorySample> parse_trajectory_csv(std::string_view text, const std::string& file);

}  // namespace hapticsim::contact
