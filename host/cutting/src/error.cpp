#include "hapticsim/cutting/error.hpp"

namespace hapticsim::cutting {

std::string cut_message(const std::string& what, std::size_t index, const std::string& value,
                        const std::string& expected) {
  // Built with append(): GCC 12 reports a false -Wrestrict on chained operator+ of literals.
  std::string s;
  s.reserve(32 + what.size() + value.size() + expected.size());
  s.append("cutting: ").append(what);
  if (index != static_cast<std::size_t>(-1)) s.append(" ").append(std::to_string(index));
  s.append(" = ").append(value).append(": expected ").append(expected);
  return s;
}

}  // namespace hapticsim::cutting
