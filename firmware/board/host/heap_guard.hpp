// The native board's form of the firmware rule "no heap after start-up": while a FirmwareRegion is open (the
// fast-loop tick and every call into the firmware application), any operator new ends the process with exit
// status 3 and a message on stderr, as the boards' heap trap (board/cortex_m/syscalls.cpp) cuts the outputs.
// Outside the region the host side of the board (sockets, text buffers) may allocate. Single-threaded.
#pragma once

namespace hapticsim::board::native {

inline constexpr int kExitHeapInFirmware = 3;

bool in_firmware_region();

class FirmwareRegion {
 public:
  FirmwareRegion();
  ~FirmwareRegion();
  FirmwareRegion(const FirmwareRegion&) = delete;
  FirmwareRegion& operator=(const FirmwareRegion&) = delete;

 private:
  bool outer_;
};

}  // namespace hapticsim::board::native
