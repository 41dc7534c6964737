#include <gtest/gtest.h>

#include <string>

#include "hapticsim/app/host_session.hpp"

namespace ha = hapticsim::app;

// A run that could cut (a cutting tool on a cuttable material) but never passed the threshold says so, with the
// figures a user needs to fix the scene; a run that cut, or cannot cut, says nothing of it.
TEST(RunSummary, WarnsWhenARunThatCouldCutNeverDid) {
  ha::RunStats s;
  s.cut_threshold_n = 3.0;
  s.peak_normal_n = 0.29;
  const std::string warned = ha::summary_text(s);
  EXPECT_NE(warned.find("never did: peak normal force 0.290 N against the cutting threshold 3.000 N"), std::string::npos)
      << warned;
  EXPECT_NE(ha::summary_json(s).find("\"peak_normal_n\": 0.29"), std::string::npos);
  s.cuts_started = 1;
  EXPECT_EQ(ha::summary_text(s).find("warning"), std::string::npos);
  s.cuts_started = 0;
  s.cut_threshold_n = 0;
  EXPECT_EQ(ha::summary_text(s).find("warning"), std::string::npos);
}
