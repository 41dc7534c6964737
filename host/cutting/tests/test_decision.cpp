// The cut decision ([0112], [0117]) and the force reduction while cutting ([0112]).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "hapticsim/cutting/decision.hpp"
#include "hapticsim/cutting/error.hpp"

namespace hapticsim::cutting {
namespace {

const mesh::Vec3d kUp{0, 0, 1};

mesh::Vec3d push(double n) { return {0, 0, -n}; }  // a force pressing into a surface facing +z

TEST(Decision, CutsAboveThresholdAndStopsBelow) {
  CutDecision d({.threshold = 2.0});
  EXPECT_FALSE(d.update(push(1.0), kUp));
  EXPECT_FALSE(d.update(push(2.0), kUp));  // equal: not above
  EXPECT_TRUE(d.update(push(2.5), kUp));
  EXPECT_TRUE(d.started());
  EXPECT_TRUE(d.update(push(2.0), kUp));  // equal keeps cutting (no chatter)
  EXPECT_FALSE(d.started());
  EXPECT_FALSE(d.update(push(1.9), kUp));
  EXPECT_TRUE(d.stopped());
}

TEST(Decision, NormalComponentIgnoresTangentialForce) {
  CutDecision mag({.threshold = 2.0, .measure = ForceMeasure::kMagnitude});
  CutDecision nor({.threshold = 2.0, .measure = ForceMeasure::kNormal});
  const mesh::Vec3d sideways{5.0, 0.0, -1.0};  // strong drag, weak push
  EXPECT_TRUE(mag.update(sideways, kUp));
  EXPECT_FALSE(nor.update(sideways, kUp));
  EXPECT_TRUE(nor.update({0.5, 0.0, -3.0}, kUp));
  EXPECT_FALSE(nor.update({0.0, 0.0, 3.0}, kUp));  // pulling away is a negative push
}

TEST(Decision, ReleaseRatioGivesHysteresis) {
  CutDecision d({.threshold = 2.0, .release_ratio = 0.5});
  EXPECT_TRUE(d.update(push(2.1), kUp));
  EXPECT_TRUE(d.update(push(1.1), kUp));
  EXPECT_FALSE(d.update(push(0.9), kUp));
}

TEST(Decision, FeedbackForceDropsWhenTheCutStarts) {
  CutDecision d({.threshold = 3.0, .force_scale = 0.6, .force_offset = 0.5});
  double previous = 0;
  bool seen_start = false;
  for (int i = 0; i <= 60; ++i) {  // the hand presses harder and harder
    const mesh::Vec3d f = push(0.1 * i);
    d.update(f, kUp);
    const mesh::Vec3d out = d.feedback(f);
    const double mag = norm(out);
    if (d.started()) {
      seen_start = true;
      EXPECT_LT(mag, previous) << "sample " << i;
      EXPECT_NEAR(mag, 0.6 * norm(f) - 0.5, 1e-12);
    }
    if (!d.cutting()) {
      EXPECT_EQ(out, f);
    }
    EXPECT_GE(dot(out, f), 0.0);  // reduced, never reversed
    previous = mag;
  }
  EXPECT_TRUE(seen_start);
}

TEST(Decision, OffsetNeverReversesTheForce) {
  CutDecision d({.threshold = 0.1, .force_scale = 1.0, .force_offset = 10.0});
  d.update(push(1.0), kUp);
  ASSERT_TRUE(d.cutting());
  EXPECT_EQ(norm(d.feedback(push(1.0))), 0.0);
}

TEST(Decision, UncuttableAndNaNNeverCut) {
  CutDecision off({.threshold = 0.0});
  EXPECT_FALSE(off.update(push(1e6), kUp));
  CutDecision d({.threshold = 1.0});
  EXPECT_TRUE(d.update(push(5.0), kUp));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(d.update({nan, 0, 0}, kUp));
  EXPECT_TRUE(d.stopped());
}

TEST(Decision, BadConfigurationNamesTheField) {
  auto message = [](const CutDecisionConfig& c) {
    try {
      validate(c);
    } catch (const CutError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({.threshold = -1.0}).find("cut_decision.threshold"), std::string::npos);
  EXPECT_NE(message({.threshold = 1.0, .release_ratio = 0.0}).find("cut_decision.release_ratio"), std::string::npos);
  EXPECT_NE(message({.threshold = 1.0, .force_scale = 1.5}).find("cut_decision.force_scale"), std::string::npos);
  EXPECT_NE(message({.threshold = 1.0, .force_offset = std::nan("")}).find("cut_decision.force_offset"),
            std::string::npos);
  EXPECT_THROW(CutDecision({.threshold = -2.0}), CutError);
}

}  // namespace
}  // namespace hapticsim::cutting
