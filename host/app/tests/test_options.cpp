#include <gtest/gtest.h>

#include "hapticsim/app/options.hpp"

using hapticsim::app::parse_bus;
using hapticsim::app::parse_options;
using hapticsim::app::UsageError;

TEST(Options, ParsesTheDemoCommandLine) {
  const auto o = parse_options({"--scene", "s.toml", "--bus", "socketcand://127.0.0.1:4000/can0", "--seconds", "2.5",
                                "--dds-config", "lab.xml", "--progress", "--force-log", "f.csv"});
  EXPECT_EQ(o.scene, "s.toml");
  EXPECT_DOUBLE_EQ(o.seconds, 2.5);
  EXPECT_TRUE(o.dds);
  EXPECT_EQ(o.dds_config, "lab.xml");
  EXPECT_TRUE(o.progress);
  EXPECT_EQ(o.force_log, "f.csv");
  EXPECT_THROW((void)parse_options({"--bus", "socketcand://127.0.0.1:4000/can0", "--force-log"}), UsageError);
}

TEST(Options, BadValuesNameTheOptionAndTheValue) {
  try {
    (void)parse_options({"--bus", "socketcand://127.0.0.1:4000/can0", "--seconds", "-1"});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--seconds '-1'"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)parse_options({"--bus"}), UsageError);
  EXPECT_THROW((void)parse_options({"--frobnicate"}), UsageError);
  EXPECT_THROW((void)parse_options({}), UsageError);  // no --bus
  EXPECT_THROW((void)parse_options({"--bus", "x", "--profile", "fdx"}), UsageError);
}

TEST(Options, BusUrlIsLoopbackOnly) {
  const auto b = parse_bus("socketcand://127.0.0.1:29536/can1");
  EXPECT_EQ(b.kind, "socketcand");
  EXPECT_EQ(b.port, 29536u);
  EXPECT_EQ(b.channel, "can1");
  EXPECT_EQ(parse_bus("socketcand://[::1]:5/c").host, "::1");
  EXPECT_EQ(parse_bus("socketcan://vcan0").channel, "vcan0");
  EXPECT_THROW((void)parse_bus("socketcand://10.0.0.2:29536/can0"), UsageError);
  EXPECT_THROW((void)parse_bus("socketcand://127.0.0.1:0/can0"), UsageError);
  EXPECT_THROW((void)parse_bus("socketcand://127.0.0.1:99999/can0"), UsageError);
  EXPECT_THROW((void)parse_bus("socketcand://127.0.0.1:80/"), UsageError);
  EXPECT_THROW((void)parse_bus("tcp://127.0.0.1:80/can0"), UsageError);
}
