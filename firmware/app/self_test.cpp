#include "app/self_test.hpp"

#include <cmath>
#include <limits>

#include "app/firmware_app.hpp"

namespace hapticsim::fw {
namespace {

// An engine the self test scripts: a fixed force and contact flag.
class ScriptedEngine final : public ContactEngine {
 public:
  ContactResult step(const ToolState&, float) override { return next; }
  ContactResult next{};
};

bool check_nan_guard() {
  OutputStage s(OutputLimits{5.0f, 1.0e6f, 1.0e-4f});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const OutputResult a = s.step(Vec3f{nan, 0.0f, 0.0f}, 1.0f);
  const OutputResult b = s.step(Vec3f{0.0f, -inf, 1.0f}, 1.0f);
  return a.rejected_non_finite && b.rejected_non_finite && a.force == Vec3f{} && b.force == Vec3f{};
}

bool check_clamp() {
  const Vec3f big{3.0e38f, -3.0e38f, 1.0f};
  const Vec3f c = clamp_magnitude(big, 5.0f);
  const float n = core::norm(c);
  return std::fabs(n - 5.0f) < 1.0e-4f && c.x > 0.0f && c.y < 0.0f && std::fabs(c.x + c.y) < 1.0e-5f;
}

bool check_slew() {
  SlewLimiter s(0.05f);
  Vec3f out{};
  for (int i = 0; i < 10; ++i) out = s.step(Vec3f{0.0f, 0.0f, 4.0f});
  return std::fabs(out.z - 0.5f) < 1.0e-5f;
}

bool check_watchdog() {
  HostWatchdog w(10, 5);
  w.arm();
  for (int i = 0; i < 5; ++i) w.tick();
  if (!(w.enable() == 1.0f)) return false;
  for (int i = 0; i < 5; ++i) w.tick();  // 10 silent ticks: expires on the last one
  if (w.status() != HostWatchdog::Status::kExpired) return false;
  for (int i = 0; i < 5; ++i) {
    w.feed();  // late traffic must not un-latch
    w.tick();
  }
  return w.enable() == 0.0f && w.status() == HostWatchdog::Status::kExpired;
}

bool check_app_cycle() {
  ScriptedEngine e;
  FirmwareApp app(e, BuildInfo{0, 0, 10000});
  app.boot(true);
  if (!app.command(Command::kArm)) return false;
  e.next = ContactResult{Vec3f{0.0f, 0.0f, 100.0f}, true, 0.0f};
  TickOutput o{};
  for (int i = 0; i < 300; ++i) {
    app.on_host_traffic();
    o = app.tick(ToolState{});
  }
  // The spec's defaults: the force limit, and the watchdog's timeout plus its ramp once the host goes silent.
  const RegisterFile& regs = app.registers();
  const float limit = regs.f32<protocol::Register::kForceLimit>();
  const bool limited = o.state == State::kInContact && std::fabs(o.force.z - limit) < 1.0e-4f;
  const std::uint32_t silent = app.ms_to_ticks(regs.u32<protocol::Register::kWatchdogTimeout>() +
                                               regs.u32<protocol::Register::kWatchdogRamp>());
  for (std::uint32_t i = 0; i < silent + 2u; ++i) o = app.tick(ToolState{});
  return limited && o.state == State::kTimeout && o.force == Vec3f{};
}

bool check_fpu_sqrt() {
  // volatile: computed at run time on the FPU, not folded by the compiler.
  volatile float x = 2.0f;
  const float r = std::sqrt(x);
  return std::fabs(r * r - 2.0f) < 1.0e-6f;
}

}  // namespace

int run_self_test(SelfTestReport report) {
  struct Check {
    const char* name;
    bool (*fn)();
  };
  static constexpr Check kChecks[] = {
      {"fpu_sqrt", check_fpu_sqrt},     {"nan_guard", check_nan_guard}, {"force_clamp", check_clamp},
      {"slew_limit", check_slew},       {"watchdog_latch", check_watchdog},
      {"app_limit_and_timeout", check_app_cycle},
  };
  int failures = 0;
  for (const Check& c : kChecks) {
    const bool ok = c.fn();
    if (!ok) ++failures;
    if (report != nullptr) report(c.name, ok);
  }
  return failures;
}

}  // namespace hapticsim::fw
