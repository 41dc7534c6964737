// The heap is forbidden after start-up (firmware rules: fixed capacities). Rather than failing quietly,
// every way into it traps: newlib's malloc reaches _sbrk, C++ new/delete are replaced, and abort() or a
// pure virtual call stop the firmware with the outputs off.
#include <cstddef>
#include <cstdint>
#include <new>

#include "cortex_m/runtime.hpp"

namespace {
[[noreturn]] void trap(hapticsim::board::FatalCause c) {
  hapticsim::board::fatal(c, reinterpret_cast<std::uintptr_t>(__builtin_return_address(0)));
}
}  // namespace

extern "C" {
void* _sbrk(std::ptrdiff_t) { trap(hapticsim::board::FatalCause::kHeap); }
[[noreturn]] void abort() { trap(hapticsim::board::FatalCause::kAbort); }
void __cxa_pure_virtual() { trap(hapticsim::board::FatalCause::kAbort); }
void _exit(int) { trap(hapticsim::board::FatalCause::kAbort); }
}

void* operator new(std::size_t) { trap(hapticsim::board::FatalCause::kHeap); }
void* operator new[](std::size_t) { trap(hapticsim::board::FatalCause::kHeap); }
void* operator new(std::size_t, const std::nothrow_t&) noexcept { trap(hapticsim::board::FatalCause::kHeap); }
void operator delete(void*) noexcept { trap(hapticsim::board::FatalCause::kHeap); }
void operator delete(void*, std::size_t) noexcept { trap(hapticsim::board::FatalCause::kHeap); }
void operator delete[](void*) noexcept { trap(hapticsim::board::FatalCause::kHeap); }
void operator delete[](void*, std::size_t) noexcept { trap(hapticsim::board::FatalCause::kHeap); }
