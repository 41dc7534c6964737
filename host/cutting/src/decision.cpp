#include "hapticsim/cutting/decision.hpp"

#include <cmath>
#include <string>

#include "hapticsim/cutting/error.hpp"

namespace hapticsim::cutting {
namespace {
void check(bool ok, const char* field, double value, const char* expected) {
  if (!ok) throw CutError(cut_message(std::string("cut_decision.") + field, static_cast<std::size_t>(-1),
                                      std::to_string(value), expected));
}
}  // namespace

void validate(const CutDecisionConfig& c) {
  check(std::isfinite(c.threshold) && c.threshold >= 0, "threshold", c.threshold, "a finite force >= 0 N");
  check(std::isfinite(c.release_ratio) && c.release_ratio > 0 && c.release_ratio <= 1, "release_ratio",
        c.release_ratio, "0 < ratio <= 1");
  check(std::isfinite(c.force_scale) && c.force_scale >= 0 && c.force_scale <= 1, "force_scale", c.force_scale,
        "0 <= scale <= 1");
  check(std::isfinite(c.force_offset) && c.force_offset >= 0, "force_offset", c.force_offset, "a finite force >= 0 N");
}

CutDecision::CutDecision(const CutDecisionConfig& c) : cfg_(c) { validate(c); }

double CutDecision::measure(const mesh::Vec3d& force, const mesh::Vec3d& normal) const {
  if (cfg_.measure == ForceMeasure::kNormal) return -dot(force, normal);
  return norm(force);
}

bool CutDecision::update(const mesh::Vec3d& force, const mesh::Vec3d& normal) {
  started_ = stopped_ = false;
  const double f = measure(force, normal);
  if (!std::isfinite(f) || cfg_.threshold <= 0) {
    // A NaN force or an uncuttable object never starts a cut, and ends a running one.
    stopped_ = cutting_;
    cutting_ = false;
    return cutting_;
  }
  if (!cutting_ && f > cfg_.threshold) {
    cutting_ = started_ = true;
  } else if (cutting_ && f < cfg_.threshold * cfg_.release_ratio) {
    cutting_ = false;
    stopped_ = true;
  }
  return cutting_;
}

mesh::Vec3d CutDecision::feedback(const mesh::Vec3d& force) const {
  if (!cutting_) return force;
  const double mag = norm(force);
  if (!(mag > 0)) return force;
  const double reduced = std::fmax(0.0, cfg_.force_scale * mag - cfg_.force_offset);
  return force * (reduced / mag);
}

}  // namespace hapticsim::cutting
