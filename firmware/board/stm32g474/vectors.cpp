// Vector table of the STM32G474 image: 16 system vectors and the device's 102 interrupts (RM0440
// table 97). Every fault vector goes to the shared fault entry (outputs off, then stop); interrupts
// that are not used go to the default handler, which treats a stray interrupt as a fault.
// firmware/tools/check_image.py checks the table in the ELF: initial SP inside RAM, every vector a Thumb
// address inside flash.
#include <cstdint>

extern "C" {
extern std::uint32_t _estack[];
void Reset_Handler();
void HardFault_Handler();
void TIM6_DAC_IRQHandler();
void hapticsim_default_handler();
void FDCAN1_IT0_IRQHandler();
void FDCAN1_IT1_IRQHandler();
}

namespace {
union Vector {
  void (*handler)();
  const void* stack_top;
};
}  // namespace

extern "C" void hapticsim_default_handler() { HardFault_Handler(); }
// The FDCAN is polled; its interrupt lines are routed here only so an accidental enable is harmless.
extern "C" void FDCAN1_IT0_IRQHandler() {}
extern "C" void FDCAN1_IT1_IRQHandler() {}

__attribute__((section(".isr_vector"), used)) const Vector g_vectors[16 + 102] = {
    {.stack_top = _estack},
    {.handler = Reset_Handler},
    {.handler = HardFault_Handler},  // NMI
    {.handler = HardFault_Handler},  // HardFault
    {.handler = HardFault_Handler},  // MemManage
    {.handler = HardFault_Handler},  // BusFault
    {.handler = HardFault_Handler},  // UsageFault
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = hapticsim_default_handler},  // SVCall
    {.handler = hapticsim_default_handler},  // DebugMonitor
    {.handler = nullptr},
    {.handler = hapticsim_default_handler},  // PendSV
    {.handler = hapticsim_default_handler},  // SysTick (unused: TIM6 drives the tick)
    {.handler = hapticsim_default_handler},  // IRQ 0
    {.handler = hapticsim_default_handler},  // IRQ 1
    {.handler = hapticsim_default_handler},  // IRQ 2
    {.handler = hapticsim_default_handler},  // IRQ 3
    {.handler = hapticsim_default_handler},  // IRQ 4
    {.handler = hapticsim_default_handler},  // IRQ 5
    {.handler = hapticsim_default_handler},  // IRQ 6
    {.handler = hapticsim_default_handler},  // IRQ 7
    {.handler = hapticsim_default_handler},  // IRQ 8
    {.handler = hapticsim_default_handler},  // IRQ 9
    {.handler = hapticsim_default_handler},  // IRQ 10
    {.handler = hapticsim_default_handler},  // IRQ 11
    {.handler = hapticsim_default_handler},  // IRQ 12
    {.handler = hapticsim_default_handler},  // IRQ 13
    {.handler = hapticsim_default_handler},  // IRQ 14
    {.handler = hapticsim_default_handler},  // IRQ 15
    {.handler = hapticsim_default_handler},  // IRQ 16
    {.handler = hapticsim_default_handler},  // IRQ 17
    {.handler = hapticsim_default_handler},  // IRQ 18
    {.handler = hapticsim_default_handler},  // IRQ 19
    {.handler = hapticsim_default_handler},  // IRQ 20
    {.handler = FDCAN1_IT0_IRQHandler},  // IRQ 21
    {.handler = FDCAN1_IT1_IRQHandler},  // IRQ 22
    {.handler = hapticsim_default_handler},  // IRQ 23
    {.handler = hapticsim_default_handler},  // IRQ 24
    {.handler = hapticsim_default_handler},  // IRQ 25
    {.handler = hapticsim_default_handler},  // IRQ 26
    {.handler = hapticsim_default_handler},  // IRQ 27
    {.handler = hapticsim_default_handler},  // IRQ 28
    {.handler = hapticsim_default_handler},  // IRQ 29
    {.handler = hapticsim_default_handler},  // IRQ 30
    {.handler = hapticsim_default_handler},  // IRQ 31
    {.handler = hapticsim_default_handler},  // IRQ 32
    {.handler = hapticsim_default_handler},  // IRQ 33
    {.handler = hapticsim_default_handler},  // IRQ 34
    {.handler = hapticsim_default_handler},  // IRQ 35
    {.handler = hapticsim_default_handler},  // IRQ 36
    {.handler = hapticsim_default_handler},  // IRQ 37
    {.handler = hapticsim_default_handler},  // IRQ 38
    {.handler = hapticsim_default_handler},  // IRQ 39
    {.handler = hapticsim_default_handler},  // IRQ 40
    {.handler = hapticsim_default_handler},  // IRQ 41
    {.handler = hapticsim_default_handler},  // IRQ 42
    {.handler = hapticsim_default_handler},  // IRQ 43
    {.handler = hapticsim_default_handler},  // IRQ 44
    {.handler = hapticsim_default_handler},  // IRQ 45
    {.handler = hapticsim_default_handler},  // IRQ 46
    {.handler = hapticsim_default_handler},  // IRQ 47
    {.handler = hapticsim_default_handler},  // IRQ 48
    {.handler = hapticsim_default_handler},  // IRQ 49
    {.handler = hapticsim_default_handler},  // IRQ 50
    {.handler = hapticsim_default_handler},  // IRQ 51
    {.handler = hapticsim_default_handler},  // IRQ 52
    {.handler = hapticsim_default_handler},  // IRQ 53
    {.handler = TIM6_DAC_IRQHandler},  // IRQ 54
    {.handler = hapticsim_default_handler},  // IRQ 55
    {.handler = hapticsim_default_handler},  // IRQ 56
    {.handler = hapticsim_default_handler},  // IRQ 57
    {.handler = hapticsim_default_handler},  // IRQ 58
    {.handler = hapticsim_default_handler},  // IRQ 59
    {.handler = hapticsim_default_handler},  // IRQ 60
    {.handler = hapticsim_default_handler},  // IRQ 61
    {.handler = hapticsim_default_handler},  // IRQ 62
    {.handler = hapticsim_default_handler},  // IRQ 63
    {.handler = hapticsim_default_handler},  // IRQ 64
    {.handler = hapticsim_default_handler},  // IRQ 65
    {.handler = hapticsim_default_handler},  // IRQ 66
    {.handler = hapticsim_default_handler},  // IRQ 67
    {.handler = hapticsim_default_handler},  // IRQ 68
    {.handler = hapticsim_default_handler},  // IRQ 69
    {.handler = hapticsim_default_handler},  // IRQ 70
    {.handler = hapticsim_default_handler},  // IRQ 71
    {.handler = hapticsim_default_handler},  // IRQ 72
    {.handler = hapticsim_default_handler},  // IRQ 73
    {.handler = hapticsim_default_handler},  // IRQ 74
    {.handler = hapticsim_default_handler},  // IRQ 75
    {.handler = hapticsim_default_handler},  // IRQ 76
    {.handler = hapticsim_default_handler},  // IRQ 77
    {.handler = hapticsim_default_handler},  // IRQ 78
    {.handler = hapticsim_default_handler},  // IRQ 79
    {.handler = hapticsim_default_handler},  // IRQ 80
    {.handler = hapticsim_default_handler},  // IRQ 81
    {.handler = hapticsim_default_handler},  // IRQ 82
    {.handler = hapticsim_default_handler},  // IRQ 83
    {.handler = hapticsim_default_handler},  // IRQ 84
    {.handler = hapticsim_default_handler},  // IRQ 85
    {.handler = hapticsim_default_handler},  // IRQ 86
    {.handler = hapticsim_default_handler},  // IRQ 87
    {.handler = hapticsim_default_handler},  // IRQ 88
    {.handler = hapticsim_default_handler},  // IRQ 89
    {.handler = hapticsim_default_handler},  // IRQ 90
    {.handler = hapticsim_default_handler},  // IRQ 91
    {.handler = hapticsim_default_handler},  // IRQ 92
    {.handler = hapticsim_default_handler},  // IRQ 93
    {.handler = hapticsim_default_handler},  // IRQ 94
    {.handler = hapticsim_default_handler},  // IRQ 95
    {.handler = hapticsim_default_handler},  // IRQ 96
    {.handler = hapticsim_default_handler},  // IRQ 97
    {.handler = hapticsim_default_handler},  // IRQ 98
    {.handler = hapticsim_default_handler},  // IRQ 99
    {.handler = hapticsim_default_handler},  // IRQ 100
    {.handler = hapticsim_default_handler},  // IRQ 101
};
