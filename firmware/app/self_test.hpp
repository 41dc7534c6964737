// Start-up self check of the safety layer, run on the target itself (the QEMU image runs it under
// semihosting in CI; the real board runs it before leaving boot). It exercises the exact code and the exact
// float arithmetic of the image - hardware FPU, -fno-math-errno, the NaN guard - which a host test cannot.
// Each check reports its name and result through `report`; the return value is the number of failures.
#pragma once

namespace hapticsim::fw {

using SelfTestReport = void (*)(const char* name, bool passed);

int run_self_test(SelfTestReport report);

}  // namespace hapticsim::fw
