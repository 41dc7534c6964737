#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "transport/socketcand_codec.hpp"
#include "vbus/control.hpp"

using namespace hapticsim::vbus;
namespace sc = hapticsim::transport::socketcand;

namespace {

class Control : public ::testing::Test {
 protected:
  Control() {
    channels.emplace_back("can0", BusChannel::Options{});
    channels.emplace_back("can1", BusChannel::Options{});
    channels[0].add_node(1, 40001);
    channels[0].add_node(2, 40002);
  }
  std::string run(const std::string& inner) {
    sc::Tokens t;
    EXPECT_TRUE(sc::split(inner, t));
    ControlContext ctx{channels, 0};
    std::string reply;
    execute_control(ctx, t, reply);
    return reply;
  }
  std::vector<BusChannel> channels;
};

}  // namespace

TEST_F(Control, FaultsAreSetAndCleared) {
  EXPECT_EQ(run("vbus_fault can0 drop p=0.25"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 corrupt p=1 retransmit=1"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 duplicate p=0.5"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 delay us=250 jitter_us=50"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 reorder p=0.1 hold_us=500"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 filter id=0x100 mask=0x700"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 babble id=0x050 len=4 period_us=100"), "< ok >");
  EXPECT_EQ(run("vbus_fault can0 cut port=40002"), "< ok >");
  const FaultSet& f = channels[0].faults();
  EXPECT_DOUBLE_EQ(f.drop_p, 0.25);
  EXPECT_DOUBLE_EQ(f.corrupt_p, 1.0);
  EXPECT_TRUE(f.corrupt_retransmit);
  EXPECT_DOUBLE_EQ(f.duplicate_p, 0.5);
  EXPECT_EQ(f.delay_ns, 250'000);
  EXPECT_EQ(f.jitter_ns, 50'000);
  EXPECT_EQ(f.reorder_hold_ns, 500'000);
  EXPECT_EQ(f.filter.mask, 0x700u);
  EXPECT_TRUE(f.babble.on);
  EXPECT_EQ(f.babble.frame.id, 0x50u);
  EXPECT_EQ(f.babble.period_ns, 100'000);
  EXPECT_FALSE(channels[0].receives(2));
  EXPECT_DOUBLE_EQ(channels[1].faults().drop_p, 0.0);  // per channel
  EXPECT_EQ(run("vbus_fault can0 clear"), "< ok >");
  EXPECT_DOUBLE_EQ(channels[0].faults().drop_p, 0.0);
  EXPECT_FALSE(channels[0].faults().babble.on);
  EXPECT_TRUE(channels[0].receives(2));
}

TEST_F(Control, BadInputNamesKeyValueAndExpectation) {
  EXPECT_EQ(run("vbus_fault can0 drop p=1.5"), "< error vbus_fault drop: key 'p' value '1.5': expected a probability 0..1 >");
  EXPECT_NE(run("vbus_fault can0 drop q=1").find("key 'q'"), std::string::npos);
  EXPECT_NE(run("vbus_fault can9 drop p=1").find("expected one of can0,can1"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 melt").find("key 'kind' value 'melt'"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 cut node=77").find("key 'node' value '77'"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 cut port=1").find("key 'port' value '1'"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 cut").find("expected node=N or port=P"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 babble id=0x800 len=4").find("standard identifier above 0x7FF"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 babble id=0x10 len=9").find("classic length above 8"), std::string::npos);
  EXPECT_NE(run("vbus_fault can0 delay us=-1").find("key 'us' value '-1'"), std::string::npos);
  EXPECT_NE(run("vbus_config can0 stuffing=lots").find("expected exact, worst or none"), std::string::npos);
  EXPECT_NE(run("vbus_config can0 bitrate=2000000").find("key 'bitrate'"), std::string::npos);
  EXPECT_NE(run("vbus_node can0 node=1 explode").find("key 'flag' value 'explode'"), std::string::npos);
  EXPECT_NE(run("vbus_frobnicate can0").find("key 'command'"), std::string::npos);
  // Nothing was changed by the failed commands.
  EXPECT_DOUBLE_EQ(channels[0].faults().drop_p, 0.0);
  EXPECT_TRUE(channels[0].receives(1));
}

TEST_F(Control, NodeStatesAndReports) {
  EXPECT_EQ(run("vbus_node can0 node=1 tec=140"), "< ok >");
  EXPECT_NE(run("vbus_nodes can0").find("node=1,port=40001,state=passive,tec=140"), std::string::npos);
  EXPECT_EQ(run("vbus_node can0 port=40002 busoff"), "< ok >");
  EXPECT_NE(run("vbus_nodes can0").find("node=2,port=40002,state=busoff"), std::string::npos);
  EXPECT_EQ(run("vbus_node can0 node=2 recover"), "< ok >");
  EXPECT_NE(run("vbus_nodes can0").find("node=2,port=40002,state=active,tec=0"), std::string::npos);
  EXPECT_EQ(run("vbus_config can0 bitrate=250000 data_bitrate=2000000 stuffing=worst"), "< ok >");
  const std::string stats = run("vbus_stats can0");
  EXPECT_EQ(stats.rfind("< vbus_stats can0 frames=0 ", 0), 0u) << stats;
  EXPECT_NE(stats.find("bitrate=250000 data_bitrate=2000000 stuffing=worst"), std::string::npos) << stats;
  EXPECT_EQ(run("vbus_channels"), "< vbus_channels can0 can1 >");
  EXPECT_EQ(run("vbus_pause can1"), "< ok >");
  EXPECT_TRUE(channels[1].paused());
  EXPECT_EQ(run("vbus_resume can1"), "< ok >");
  EXPECT_FALSE(channels[1].paused());
}
