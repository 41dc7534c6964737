#include "host/heap_guard.hpp"

#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <new>

namespace hapticsim::board::native {
namespace {

bool g_in_region = false;

[[noreturn]] void heap_trap() {
  static const char msg[] = "hapticsim-board-native: FATAL operator new inside the firmware (no heap after start-up)\n";
  (void)!::write(2, msg, sizeof msg - 1);
  ::_exit(kExitHeapInFirmware);
}

void* checked_alloc(std::size_t n, std::size_t align) {
  if (g_in_region) heap_trap();
  if (n == 0) n = 1;
  void* p = align > alignof(std::max_align_t) ? std::aligned_alloc(align, (n + align - 1) / align * align)
                                              : std::malloc(n);
  return p;
}

}  // namespace

bool in_firmware_region() { return g_in_region; }

FirmwareRegion::FirmwareRegion() : outer_(!g_in_region) { g_in_region = true; }
FirmwareRegion::~FirmwareRegion() {
  if (outer_) g_in_region = false;
}

}  // namespace hapticsim::board::native

namespace hn = hapticsim::board::native;

// The replaceable global allocation functions ([new.delete]): every C++ allocation of the process passes here.
void* operator new(std::size_t n) {
  void* p = hn::checked_alloc(n, 0);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return hn::checked_alloc(n, 0); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return hn::checked_alloc(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) {
  void* p = hn::checked_alloc(n, static_cast<std::size_t>(a));
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
