// The actuator output stage: every force command passes here, in this order, once per tick:
//   1. finite guard   - a NaN/Inf request becomes zero and is reported (the caller latches a fault);
//   2. magnitude clamp- |F| <= force limit, direction kept;
//   3. slew limit     - |F(k) - F(k-1)| <= slew rate * dt;
//   4. enable factor  - the watchdog / state ramp in [0, 1] multiplies the result;
//   5. final guard    - belt and braces: anything non-finite after the arithmetic is zeroed.
// Step 4 comes after the slew limit so the watchdog's bound on the time to zero holds regardless of the
// slew rate: |F| <= enable * limit, and enable reaches zero in ramp_ticks.
#pragma once

#include <cstdint>

#include "app/finite_guard.hpp"
#include "app/force_clamp.hpp"
#include "app/slew_limiter.hpp"
#include "core/scalar.hpp"

namespace hapticsim::fw {

struct OutputLimits {
  float max_force_n = 5.0f;        // magnitude limit (N)
  float max_slew_n_per_s = 500.0f; // slew-rate limit (N/s)
  float tick_period_s = 1.0e-4f;   // fast-loop period (s), 10 kHz
};

struct OutputResult {
  Vec3f force{};             // the force to command (N), always finite, |force| <= max_force_n
  bool rejected_non_finite = false;
  bool clamped = false;
  bool slew_limited = false;
};

class OutputStage {
 public:
  explicit OutputStage(const OutputLimits& limits) { configure(limits); }

  void configure(const OutputLimits& limits);
  const OutputLimits& limits() const { return limits_; }

  // One tick. `enable` outside [0, 1] (or NaN) is treated as 0. Inline: FirmwareApp::tick builds its output
  // from it directly (no OutputResult temporary to zero, copy and read back; the unused flags cost nothing).
  OutputResult step(const Vec3f& requested, float enable) {
    OutputResult r;
    Vec3f f = requested;
    if (!all_finite(f)) {
      r.rejected_non_finite = true;
      ++non_finite_;
      f = Vec3f{};
    }
    const Vec3f clamped = clamp_magnitude(f, max_force_);
    r.clamped = !(clamped == f);
    const Vec3f slewed = slew_.step(clamped);
    r.slew_limited = !(slewed == clamped);
    const float e = (enable >= 0.0f && enable <= 1.0f) ? enable : 0.0f;
    Vec3f out = slewed * e;
    if (!all_finite(out)) {
      out = Vec3f{};
      slew_.reset();
      r.rejected_non_finite = true;
      ++non_finite_;
    }
    last_ = out;
    r.force = out;
    return r;
  }

  // Immediate zero, bypassing the slew limit (faults): the next step ramps up from zero again.
  void trip();

  const Vec3f& last_output() const { return last_; }
  std::uint32_t non_finite_count() const { return non_finite_; }

 private:
  OutputLimits limits_{};
  MagnitudeLimit max_force_{};  // limits_.max_force_n, checked and squared in configure()
  SlewLimiter slew_{};
  Vec3f last_{};
  std::uint32_t non_finite_ = 0;
};

// The normal component of a commanded force, from the request it came from and that request's normal component:
// requested_normal scaled by the safety stage's gain along the request, (commanded . requested) / |requested|^2.
// Exact when the stage scales the request (force limit, watchdog ramp, output off) and whenever the request lies
// along the face normal ([0095]'s normal rendering, slew limit included); 0 when nothing (below 1 uN) is requested.
inline float commanded_normal(const Vec3f& commanded, const Vec3f& requested, float requested_normal) {
  const float rr = core::dot(requested, requested);
  return rr > 1.0e-12f ? requested_normal * (core::dot(commanded, requested) / rr) : 0.0f;
}

// Per-axis duty in [-1, 1] from a force, given the force each axis produces at full duty (N).
// A diagonal mechanism model: the board's kinematics (if any) sit before this.
struct AxisDuty {
  float d[3]{};
};

// force_to_duty with the calibration's reciprocals taken once when it changes (FirmwareApp::apply_config), so
// the tick multiplies instead of dividing (a VDIV is 14 cycles on the Cortex-M4F, three per tick).
class DutyMap {
 public:
  // An axis whose force at full duty is not positive and finite stays off (broken calibration).
  void configure(const float newton_at_full_duty[3]);
  // Any force: a non-finite component leaves its axis off (else as map_finite).
  AxisDuty map(const Vec3f& force) const;
  // A finite force (precondition), as map() without the per-axis finite tests: the tick's force has passed the
  // output stage's final finite guard (or is the fault state's zero), the same test on the same values, so
  // FirmwareApp::tick calls this one. Inline, so the duty is written straight into the tick's output.
  AxisDuty map_finite(const Vec3f& force) const {
    // Three values, then one aggregate: no zeroed AxisDuty on the stack written axis by axis and copied out.
    return AxisDuty{{axis_duty(force.x, duty_per_newton_[0]), axis_duty(force.y, duty_per_newton_[1]),
                     axis_duty(force.z, duty_per_newton_[2])}};
  }

 private:
  // One axis of a finite force: off (0) when the axis is, else f * g clamped to [-1, 1] (compare-and-select, not
  // std::fmax/fmin calls: f * g is finite or +-inf here, never NaN).
  static float axis_duty(float f, float g) {
    return g > 0.0f ? core::max_of(-1.0f, core::min_of(1.0f, f * g)) : 0.0f;
  }

  float duty_per_newton_[3]{};  // 0: the axis is off
};

// One-off conversion (tests, self test): DutyMap configured with newton_at_full_duty, then map(force).
AxisDuty force_to_duty(const Vec3f& force, const float newton_at_full_duty[3]);

}  // namespace hapticsim::fw
