// The on-target self check must pass on the host too (same code, IEEE float).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "app/self_test.hpp"

namespace {
std::vector<std::string> g_names;
void record(const char* name, bool passed) { g_names.push_back(std::string(name) + (passed ? ":ok" : ":FAIL")); }
}  // namespace

TEST(SelfTest, AllChecksPassOnTheHost) {
  g_names.clear();
  EXPECT_EQ(hapticsim::fw::run_self_test(record), 0);
  EXPECT_GE(g_names.size(), 6u);
  for (const std::string& n : g_names) EXPECT_NE(n.find(":ok"), std::string::npos) << n;
}
