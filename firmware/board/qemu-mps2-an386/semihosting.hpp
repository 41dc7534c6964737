// ARM semihosting (the QEMU image's console and exit code; run QEMU with -semihosting-config enable=on).
// On a real board without a debugger attached the BKPT would fault, so only the QEMU image uses it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hapticsim::board::semihost {

void write(const char* s);                    // SYS_WRITE0
void write_u32(std::uint32_t v);              // decimal
void write_hex(std::uint32_t v);              // 0x%08x
void write_fixed(std::uint64_t milli);        // milli-units as "123.456"
std::size_t command_line(char* buf, std::size_t size);  // SYS_GET_CMDLINE; 0 when unavailable
[[noreturn]] void exit(int status);           // SYS_EXIT_EXTENDED: QEMU exits with `status`

}  // namespace hapticsim::board::semihost
