#include "app/registers.hpp"

#include <cmath>

namespace hapticsim::fw {
namespace {

namespace p = hapticsim::protocol;

bool in_range(const p::RegisterInfo& info, std::uint32_t raw) {
  if (info.type == p::RegisterType::kU32) return raw >= info.min_raw && raw <= info.max_raw;
  const float v = std::bit_cast<float>(raw);
  // NaN fails both comparisons; infinities are outside every finite range.
  return std::isfinite(v) && v >= std::bit_cast<float>(info.min_raw) && v <= std::bit_cast<float>(info.max_raw);
}

// The features a value names: a technique's same-named bit, or the set itself.
std::uint32_t features_named(const p::RegisterInfo& info, std::uint32_t raw) {
  switch (info.values) {
    case p::RegisterValues::kPlain: return 0;
    case p::RegisterValues::kTechnique: return p::technique_feature(static_cast<p::Technique>(raw));
    case p::RegisterValues::kFeatureBits: return raw;
  }
  return 0;
}

}  // namespace

RegisterFile::RegisterFile(const BuildInfo& build, std::uint16_t built) : built_(built) {
  for (std::size_t i = 0; i < p::kRegisters.size(); ++i) raw_[i] = p::kRegisters[i].default_raw;
  set_readonly(p::Register::kLoopRate, build.tick_rate_hz);
}

p::RegisterStatus RegisterFile::read(p::Register id, std::uint32_t* raw) const {
  const std::size_t i = p::register_index(id);
  if (i >= p::kRegisters.size()) return p::RegisterStatus::kUnknownRegister;
  if ((p::kRegisters[i].feature & ~built_) != 0) return p::RegisterStatus::kUnsupportedFeature;
  *raw = raw_[i];
  return p::RegisterStatus::kOk;
}

p::RegisterStatus RegisterFile::write(p::Register id, std::uint32_t raw, State state) {
  const std::size_t i = p::register_index(id);
  if (i >= p::kRegisters.size()) return p::RegisterStatus::kUnknownRegister;
  const p::RegisterInfo& info = p::kRegisters[i];
  if (info.writable_states == 0) return p::RegisterStatus::kReadOnly;
  if (!in_range(info, raw)) return p::RegisterStatus::kOutOfRange;
  if (((info.feature | features_named(info, raw)) & ~static_cast<std::uint32_t>(built_)) != 0) {
    return p::RegisterStatus::kUnsupportedFeature;
  }
  if ((info.writable_states & p::state_bit(state)) == 0) return p::RegisterStatus::kWrongState;
  raw_[i] = raw;
  dirty_ = true;
  return p::RegisterStatus::kOk;
}

void RegisterFile::set_readonly(p::Register id, std::uint32_t raw) {
  const std::size_t i = p::register_index(id);
  if (i < p::kRegisters.size()) raw_[i] = raw;
}

}  // namespace hapticsim::fw
