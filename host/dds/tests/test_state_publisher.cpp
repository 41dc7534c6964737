// The publisher's samples arrive, intact, at a reader in the same process through the loopback configuration.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "hapticsim/dds/state_publisher.hpp"

namespace hd = hapticsim::dds;

namespace {

constexpr uint32_t kDomain = 71;  // a domain no other test of the project uses

hd::PublisherOptions options_for(uint32_t domain) {
  hd::PublisherOptions o;
  o.domain_id = domain;
  return o;
}

dds_entity_t make_reader(dds_entity_t participant, const dds_topic_descriptor_t* desc, const char* name,
                         bool transient_local) {
  const dds_entity_t topic = dds_create_topic(participant, desc, name, nullptr, nullptr);
  dds_qos_t* qos = dds_create_qos();
  // A reliable reader does not match a best-effort writer (requested QoS must not exceed offered).
  if (transient_local) {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  } else {
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  }
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  return reader;
}

}  // namespace

TEST(StatePublisher, LateReaderGetsTopologyAndThenPositions) {
  std::string error;
  auto pub = hd::StatePublisher::create(options_for(kDomain), &error);
  ASSERT_NE(pub, nullptr) << error;
  const std::vector<uint32_t> tris = {0, 1, 2, 0, 2, 3};
  const std::vector<float> home = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.25f};
  ASSERT_TRUE(pub->publish_topology(7, "square", 3, 4, tris, home));

  // Created after the write: transient-local durability must still deliver the topology.
  const dds_entity_t participant = dds_create_participant(kDomain, nullptr, nullptr);
  ASSERT_GT(participant, 0);
  const dds_entity_t topo_reader =
      make_reader(participant, &hapticsim_dds_MeshTopology_desc, hd::kTopicMeshTopology, true);
  const dds_entity_t pos_reader =
      make_reader(participant, &hapticsim_dds_MeshPositions_desc, hd::kTopicMeshPositions, false);
  ASSERT_GT(topo_reader, 0);
  ASSERT_GT(pos_reader, 0);

  void* samples[1] = {nullptr};
  dds_sample_info_t info[1];
  int got = 0;
  for (int i = 0; i < 200 && got <= 0; ++i) {
    got = dds_take(topo_reader, samples, info, 1, 1);
    if (got <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(got, 1);
  const auto* topo = static_cast<const hapticsim_dds_MeshTopology*>(samples[0]);
  EXPECT_EQ(topo->object_id, 7u);
  EXPECT_STREQ(topo->name, "square");
  EXPECT_EQ(topo->revision, 3u);
  ASSERT_EQ(topo->triangles._length, tris.size());
  for (size_t k = 0; k < tris.size(); ++k) EXPECT_EQ(topo->triangles._buffer[k], tris[k]);
  ASSERT_EQ(topo->home_xyz._length, home.size());
  for (size_t k = 0; k < home.size(); ++k) EXPECT_FLOAT_EQ(topo->home_xyz._buffer[k], home[k]);
  dds_return_loan(topo_reader, samples, got);

  // Positions are best effort: publish until one arrives (discovery takes a moment).
  const std::vector<float> xyz = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, -0.5f};
  samples[0] = nullptr;
  got = 0;
  for (int i = 0; i < 200 && got <= 0; ++i) {
    ASSERT_TRUE(pub->publish_positions(7, 3, 1000u + static_cast<uint64_t>(i), xyz));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    got = dds_take(pos_reader, samples, info, 1, 1);
  }
  ASSERT_EQ(got, 1);
  const auto* pos = static_cast<const hapticsim_dds_MeshPositions*>(samples[0]);
  EXPECT_EQ(pos->object_id, 7u);
  ASSERT_EQ(pos->xyz._length, xyz.size());
  EXPECT_FLOAT_EQ(pos->xyz._buffer[11], -0.5f);
  dds_return_loan(pos_reader, samples, got);
  dds_delete(participant);
}

TEST(StatePublisher, DisabledTopicsAreNotCreated) {
  std::string error;
  hd::PublisherOptions o = options_for(kDomain);
  o.mesh = false;
  o.events = false;
  auto pub = hd::StatePublisher::create(o, &error);
  ASSERT_NE(pub, nullptr) << error;
  const std::vector<uint32_t> tris = {0, 1, 2};
  EXPECT_FALSE(pub->publish_topology(0, "x", 1, 3, tris));
  hapticsim_dds_ContactEvent ev{};
  EXPECT_FALSE(pub->publish_contact(ev));
  hapticsim_dds_ToolState tool{};
  EXPECT_TRUE(pub->publish_tool(tool));
}

TEST(StatePublisher, BadConfigurationIsReportedNotFatal) {
  std::string error;
  hd::PublisherOptions o = options_for(72);
  o.config = "<CycloneDDS><Domain><General><NoSuchElement/></General></Domain></CycloneDDS>";
  auto pub = hd::StatePublisher::create(o, &error);
  EXPECT_EQ(pub, nullptr);
  EXPECT_NE(error.find("dds_create_domain"), std::string::npos) << error;
}
