// Errors of the cutting library: bad configuration or bad input to a cut, reported with the element,
// its index, the offending value and what was expected (the mesh library's convention).
#pragma once

#include <stdexcept>
#include <string>

namespace hapticsim::cutting {

class CutError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "cutting: <what> <index> = <value>: expected <expected>"
[[nodiscard]] std::string cut_message(const std::string& what, std::size_t index, const std::string& value,
                                      const std::string& expected);

}  // namespace hapticsim::cutting
