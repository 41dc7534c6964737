#include <gtest/gtest.h>

#include <array>
#include <cstdlib>

#include "transport/socketcan.hpp"

using namespace hapticsim::transport;
using namespace std::chrono_literals;

// These need a kernel with AF_CAN and a vcan interface (HAPTICSIM_VCAN, default vcan0); elsewhere they skip
// and say why.
namespace {
std::string vcan_name() {
  const char* v = std::getenv("HAPTICSIM_VCAN");
  return v != nullptr ? v : "vcan0";
}
}  // namespace

TEST(SocketCan, ReportsMissingInterfaceWithoutCrashing) {
  std::string reason;
  if (!SocketCan::available(reason)) GTEST_SKIP() << "no SocketCAN on this machine: " << reason;
  SocketCan s({.interface = "hapticsim-none0"});
  EXPECT_EQ(s.state(), LinkState::kDisconnected);
  EXPECT_NE(s.last_error().find("hapticsim-none0"), std::string::npos);
  CanFrame f;
  EXPECT_EQ(s.send(f), Status::kNotConnected);
}

TEST(SocketCan, UnavailableMachineGivesAReason) {
  std::string reason;
  if (SocketCan::available(reason)) GTEST_SKIP() << "AF_CAN is available here; this checks the fallback path";
  EXPECT_FALSE(reason.empty());
  SocketCan s({.interface = vcan_name()});
  EXPECT_EQ(s.state(), LinkState::kDisconnected);
  EXPECT_FALSE(s.last_error().empty());
  std::array<CanFrame, 1> out{};
  EXPECT_EQ(s.receive(out), 0u);
}

TEST(SocketCan, ClassicAndFdFramesCrossVcan) {
  std::string reason;
  if (!SocketCan::available(reason)) GTEST_SKIP() << "no SocketCAN on this machine: " << reason;
  SocketCan a({.interface = vcan_name()});
  SocketCan b({.interface = vcan_name()});
  if (a.state() != LinkState::kReady) GTEST_SKIP() << "no " << vcan_name() << ": " << a.last_error();
  CanFrame classic;
  classic.id = 0x123;
  classic.len = 8;
  classic.data[7] = 0x5A;
  CanFrame fd;
  fd.id = 0x1ABCDE;
  fd.flags = kFlagExtended | kFlagFd | kFlagBrs;
  fd.len = 64;
  fd.data[63] = 0xA5;
  ASSERT_EQ(a.send(classic), Status::kOk);
  ASSERT_EQ(a.send(fd), Status::kOk);
  std::array<CanFrame, 4> out{};
  std::size_t n = 0;
  for (int i = 0; i < 50 && n < 2; ++i) {
    b.poll(20ms);
    n += b.receive(std::span<CanFrame>(out).subspan(n));
  }
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(out[0], classic);
  EXPECT_EQ(out[1], fd);
}
