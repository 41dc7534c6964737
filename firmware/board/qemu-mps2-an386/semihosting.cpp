#include "qemu-mps2-an386/semihosting.hpp"

namespace hapticsim::board::semihost {
namespace {

constexpr std::uint32_t kSysWrite0 = 0x04;
constexpr std::uint32_t kSysGetCmdline = 0x15;
constexpr std::uint32_t kSysExitExtended = 0x20;
constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026;

std::uint32_t call(std::uint32_t op, const void* arg) {
  std::uint32_t r = 0;
  __asm volatile(
      "mov r0, %1 \n"
      "mov r1, %2 \n"
      "bkpt 0xAB  \n"
      "mov %0, r0 \n"
      : "=r"(r)
      : "r"(op), "r"(arg)
      : "r0", "r1", "memory");
  return r;
}

}  // namespace

void write(const char* s) { call(kSysWrite0, s); }

void write_u32(std::uint32_t v) {
  char buf[11];
  int i = 10;
  buf[i] = '\0';
  do {
    buf[--i] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0 && i > 0);
  write(&buf[i]);
}

void write_hex(std::uint32_t v) {
  char buf[11] = {'0', 'x'};
  for (int i = 0; i < 8; ++i) {
    const std::uint32_t d = (v >> (28 - 4 * i)) & 0xFu;
    buf[2 + i] = static_cast<char>(d < 10 ? '0' + d : 'a' + d - 10);
  }
  buf[10] = '\0';
  write(buf);
}

void write_fixed(std::uint64_t milli) {
  write_u32(static_cast<std::uint32_t>(milli / 1000u));
  const std::uint32_t frac = static_cast<std::uint32_t>(milli % 1000u);
  char buf[5] = {'.', static_cast<char>('0' + frac / 100u), static_cast<char>('0' + frac / 10u % 10u),
                 static_cast<char>('0' + frac % 10u), '\0'};
  write(buf);
}

std::size_t command_line(char* buf, std::size_t size) {
  struct {
    char* p;
    std::size_t n;
  } block{buf, size};
  if (size == 0) return 0;
  buf[0] = '\0';
  if (call(kSysGetCmdline, &block) != 0) return 0;
  return block.n;
}

void exit(int status) {
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, static_cast<std::uint32_t>(status)};
  for (;;) call(kSysExitExtended, block);
}

}  // namespace hapticsim::board::semihost
