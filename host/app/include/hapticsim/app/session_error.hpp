// A run that cannot go on: the message names the scene or option and the problem.
#pragma once
#include <stdexcept>

namespace hapticsim::app {

class SessionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace hapticsim::app
