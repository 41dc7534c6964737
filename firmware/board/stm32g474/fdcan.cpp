#include "stm32g474/fdcan.hpp"

#include "app/can_bit_timing.hpp"
#include "app/can_dlc.hpp"
#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32 {
namespace {

namespace hf = hapticsim::fw;

// Bit timing fixed at compile time: a clock change that cannot meet the rates fails the build.
constexpr hf::BitTiming kNominal = hf::compute_bit_timing(kSysClkHz, 1'000'000, 800, hf::kFdcanNominalLimits);
constexpr hf::BitTiming kData = hf::compute_bit_timing(kSysClkHz, 5'000'000, 750, hf::kFdcanDataLimits);
static_assert(kNominal.ok, "FDCAN nominal 1 Mbit/s not reachable from the kernel clock");
static_assert(kData.ok, "FDCAN data 5 Mbit/s not reachable from the kernel clock");

volatile std::uint32_t& ram_word(std::uint32_t byte_offset) { return reg32(fdcan::kRam + byte_offset); }

}  // namespace

void Fdcan1::init(CanProfile profile) {
  rcc::apb1enr1() = rcc::apb1enr1() | rcc::kApb1Fdcan;
  rcc::ahb2enr() = rcc::ahb2enr() | rcc::kAhb2GpioA;
  gpio::set_af(gpio::kA, 11, 9);  // FDCAN1_RX
  gpio::set_af(gpio::kA, 12, 9);  // FDCAN1_TX

  fdcan::cccr() = fdcan::cccr() | fdcan::kCccrInit;
  while ((fdcan::cccr() & fdcan::kCccrInit) == 0) {
  }
  fdcan::cccr() = fdcan::cccr() | fdcan::kCccrCce;
  fdcan::ckdiv() = 0;  // kernel clock undivided

  fdcan::nbtp() = ((kNominal.sjw - 1u) << 25) | ((kNominal.prescaler - 1u) << 16) | ((kNominal.tseg1 - 1u) << 8) |
                  (kNominal.tseg2 - 1u);
  std::uint32_t cccr = fdcan::cccr() & ~(fdcan::kCccrFdoe | fdcan::kCccrBrse);
  if (profile == CanProfile::kFd1M5M) {
    // At 5 Mbit/s the transceiver loop delay exceeds a data bit: transmitter delay compensation on,
    // secondary sample point at the data-phase sample point.
    fdcan::dbtp() = fdcan::kDbtpTdc | ((kData.prescaler - 1u) << 16) | ((kData.tseg1 - 1u) << 8) |
                    ((kData.tseg2 - 1u) << 4) | (kData.sjw - 1u);
    fdcan::tdcr() = ((kData.prescaler * (kData.tseg1 + 1u)) << 8);
    cccr |= fdcan::kCccrFdoe | fdcan::kCccrBrse;
  }
  fdcan::cccr() = cccr;

  for (std::uint32_t off = 0; off < fdcan::kRamSize; off += 4) ram_word(off) = 0;
  // No filter elements; non-matching standard frames go to FIFO 0, extended and remote frames are rejected.
  fdcan::rxgfc() = (0u << 4) | (2u << 2) | (1u << 1) | (1u << 0);
  fdcan::txbc() = 0;  // Tx FIFO mode

  fdcan::cccr() = fdcan::cccr() & ~(fdcan::kCccrCce | fdcan::kCccrInit);
  while ((fdcan::cccr() & fdcan::kCccrInit) != 0) {
  }
}

bool Fdcan1::send(const CanFrame& f) {
  const std::uint32_t txfqs = fdcan::txfqs();
  if ((txfqs & (1u << 21)) != 0) return false;  // TFQF: full
  const std::uint32_t put = (txfqs >> 16) & 3u;
  const std::uint32_t base = fdcan::kRamTxBuffers + put * fdcan::kElementBytes;
  const std::uint8_t dlc = hf::can_len_to_dlc(f.len);
  ram_word(base) = (f.id & 0x7FFu) << 18;
  ram_word(base + 4) = (f.fd ? (1u << 21) : 0u) | (f.fd && f.brs ? (1u << 20) : 0u) |
                       (static_cast<std::uint32_t>(dlc) << 16);
  const std::uint8_t len = hf::can_dlc_to_len(dlc);
  for (std::uint32_t w = 0; w < (len + 3u) / 4u; ++w) {
    std::uint32_t v = 0;
    for (std::uint32_t b = 0; b < 4; ++b) {
      const std::uint32_t i = 4 * w + b;
      v |= static_cast<std::uint32_t>(i < f.len ? f.data[i] : 0u) << (8 * b);  // pad with zeros
    }
    ram_word(base + 8 + 4 * w) = v;
  }
  fdcan::txbar() = 1u << put;
  return true;
}

bool Fdcan1::receive(CanFrame* f) {
  const std::uint32_t s = fdcan::rxf0s();
  if ((s & 0xFu) == 0) return false;
  const std::uint32_t get = (s >> 8) & 3u;
  const std::uint32_t base = fdcan::kRamRxFifo0 + get * fdcan::kElementBytes;
  const std::uint32_t r0 = ram_word(base);
  const std::uint32_t r1 = ram_word(base + 4);
  f->id = (r0 >> 18) & 0x7FFu;
  f->fd = (r1 & (1u << 21)) != 0;
  f->brs = (r1 & (1u << 20)) != 0;
  f->len = hf::can_dlc_to_len(static_cast<std::uint8_t>((r1 >> 16) & 0xFu));
  for (std::uint32_t w = 0; w < (f->len + 3u) / 4u; ++w) {
    const std::uint32_t v = ram_word(base + 8 + 4 * w);
    for (std::uint32_t b = 0; b < 4 && 4 * w + b < f->len; ++b) f->data[4 * w + b] = static_cast<std::uint8_t>(v >> (8 * b));
  }
  fdcan::rxf0a() = get;
  return true;
}

bool Fdcan1::bus_off() const { return (fdcan::psr() & (1u << 7)) != 0; }
std::uint32_t Fdcan1::error_counters() const { return fdcan::ecr(); }

}  // namespace hapticsim::board::stm32
