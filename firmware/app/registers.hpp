// The board's configuration and status registers, read and written by id (the register style of actuator
// protocols such as moteus). The protocol's register table (protocol/spec/messages.yaml, `registers`; generated
// into protocol/spec_registers.hpp as kRegisters) is the one definition of the ids, types, units, ranges,
// defaults, the states in which each is writable and the features each needs; this file holds the values, in
// the table's order, and checks a write in the spec's order (unknown_register, read_only, out_of_range,
// unsupported_feature, wrong_state). A rejected write changes nothing. Each value is 32 bits: an unsigned
// integer or the bit pattern of an IEEE float, as on the wire.
//
// Memory: one u32 per register. read/write: O(registers) for the lookup by id; the typed getters take a
// constant id and fold the lookup into one load.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "app/features.hpp"
#include "app/state_machine.hpp"
#include "protocol/spec_registers.hpp"

namespace hapticsim::fw {

struct BuildInfo {
  std::uint32_t firmware_version = 0;  // major << 16 | minor << 8 | patch
  std::uint32_t build_id = 0;          // identifies the source and build options (identity.serial)
  std::uint32_t tick_rate_hz = 10000;  // fast-loop rate: the loop_rate register
};

class RegisterFile {
 public:
  // Every register at its spec default, loop_rate at the build's tick rate. `built`: the feature_bits this
  // board has (a write naming another is unsupported_feature).
  explicit RegisterFile(const BuildInfo& build, std::uint16_t built = kCapabilities);

  protocol::RegisterStatus read(protocol::Register id, std::uint32_t* raw) const;
  // `state`: the board's state now (a write outside the register's writable states is wrong_state).
  protocol::RegisterStatus write(protocol::Register id, std::uint32_t raw, State state);
  // Board-side value of a read-only register (uptime); ignores unknown ids.
  void set_readonly(protocol::Register id, std::uint32_t raw);

  // The value of a register named at compile time (an unknown id does not compile).
  template <protocol::Register R>
  std::uint32_t u32() const {
    constexpr std::size_t i = protocol::register_index(R);
    static_assert(i < protocol::kRegisters.size(), "not a register of the spec");
    static_assert(protocol::kRegisters[i].type == protocol::RegisterType::kU32, "an f32 register: use f32()");
    return raw_[i];
  }
  template <protocol::Register R>
  float f32() const {
    constexpr std::size_t i = protocol::register_index(R);
    static_assert(i < protocol::kRegisters.size(), "not a register of the spec");
    static_assert(protocol::kRegisters[i].type == protocol::RegisterType::kF32, "a u32 register: use u32()");
    return std::bit_cast<float>(raw_[i]);
  }

  std::uint16_t built_features() const { return built_; }
  // True once after any accepted write: the app re-applies the configuration at the next tick boundary.
  bool take_dirty() {
    const bool d = dirty_;
    dirty_ = false;
    return d;
  }

 private:
  std::array<std::uint32_t, protocol::kRegisters.size()> raw_{};
  std::uint16_t built_;
  bool dirty_ = true;
};

}  // namespace hapticsim::fw
