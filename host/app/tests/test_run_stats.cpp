// The summary's sample reservoir: flat memory whatever the run's length, percentiles over the whole run.
#include <gtest/gtest.h>

#include <fstream>
#include <memory>

#include "hapticsim/app/run_stats.hpp"

namespace {
using hapticsim::app::Samples;

long resident_kib() {  // /proc/self/statm: size resident ... in pages
  std::ifstream f("/proc/self/statm");
  long size = 0, resident = 0;
  f >> size >> resident;
  return resident * 4;
}

TEST(RunStatsSamples, MemoryDoesNotGrowAsSamplesArrive) {
  auto s = std::make_unique<Samples>();  // 64 Ki samples: 512 KiB that a lazily touched vector fills mid-run
  const long before = resident_kib();
  for (int i = 0; i < 4 * 65536; ++i) s->add(static_cast<double>(i % 1000));
  const long after = resident_kib();
  EXPECT_LT(after - before, 64) << "resident " << before << " KiB -> " << after << " KiB";
  EXPECT_EQ(s->size(), 4u * 65536u);
  EXPECT_EQ(s->kept(), 65536u);
}

TEST(RunStatsSamples, PercentilesDescribeTheWholeRunNotItsStart) {
  Samples s;
  for (int i = 0; i < 65536; ++i) s.add(1.0);      // the first quarter of the run
  for (int i = 0; i < 3 * 65536; ++i) s.add(3.0);  // the rest: a record of the first 64 Ki would never see it
  s.add(100.0);
  EXPECT_EQ(s.percentile(50), 3.0);
  EXPECT_EQ(s.percentile(10), 1.0);
  EXPECT_EQ(s.max(), 100.0);
}

TEST(RunStatsSamples, FewerSamplesThanCapacityAreKeptExactly) {
  Samples s(8);
  EXPECT_EQ(s.percentile(50), 0.0);
  EXPECT_EQ(s.max(), 0.0);
  for (double x : {5.0, 1.0, 4.0, 2.0, 3.0}) s.add(x);
  EXPECT_EQ(s.size(), 5u);
  EXPECT_EQ(s.percentile(50), 3.0);
  EXPECT_EQ(s.percentile(0), 1.0);
  EXPECT_EQ(s.percentile(100), 5.0);
  EXPECT_EQ(s.max(), 5.0);
}

}  // namespace
