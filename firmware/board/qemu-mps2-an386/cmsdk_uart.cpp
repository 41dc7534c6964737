#include "qemu-mps2-an386/cmsdk_uart.hpp"

namespace hapticsim::board {
namespace {
constexpr std::uint32_t kData = 0x00, kState = 0x04, kCtrl = 0x08, kBaudDiv = 0x10;
constexpr std::uint32_t kStateTxFull = 1u << 0, kStateRxFull = 1u << 1;
constexpr std::uint32_t kCtrlTxEn = 1u << 0, kCtrlRxEn = 1u << 1;
}  // namespace

void CmsdkUart::init(std::uint32_t pclk_hz, std::uint32_t baud) {
  std::uint32_t div = baud == 0 ? 16u : pclk_hz / baud;
  if (div < 16u) div = 16u;
  r(kBaudDiv) = div;
  r(kCtrl) = kCtrlTxEn | kCtrlRxEn;
  // QEMU 7.2 only starts accepting input once DATA has been read after RX was enabled: one dummy read.
  const std::uint32_t discard = r(kData);
  (void)discard;
}

void CmsdkUart::put(std::uint8_t byte) {
  while ((r(kState) & kStateTxFull) != 0) {
  }
  r(kData) = byte;
}

void CmsdkUart::write(const char* s) {
  while (*s != '\0') put(static_cast<std::uint8_t>(*s++));
}

bool CmsdkUart::get(std::uint8_t* byte) {
  if ((r(kState) & kStateRxFull) == 0) return false;
  *byte = static_cast<std::uint8_t>(r(kData) & 0xFFu);
  return true;
}

}  // namespace hapticsim::board
