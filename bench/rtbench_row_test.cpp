#include "rtbench_row.h"

#include <gtest/gtest.h>

#include "rtbench_unit_test_util.h"

namespace rtb::bench {
namespace {

SweepPoint point() {
  SweepPoint p;
  p.scene = "mirror-box", p.engine = "vulkan", p.width = 8, p.height = 6, p.spp = 2, p.maxDepth = 3, p.machine = "m1";
  return p;
}

const RowContext kContext{"m1", "abc123", "v1", "s1", "Test CPU", true, "2024-01-31T12:34:56Z"};

// A GPU point timed by the fake engine's timestamps: 10, 30 and 20 ms over three repetitions.
std::vector<GbRun> threeRepetitions(PointState& st) {
  FakeEngine engine;
  engine.seconds = [](int n) { return n == 0 ? 0.010 : n == 1 ? 0.030 : 0.020; };
  st.settings.width = 8, st.settings.height = 6;
  st.rays = {300, 100, 0, 100}, st.raysKnown = true;
  return runPoint(3, [&](benchmark::State& s) { publishCounters(s, st, timeRenders(s, engine, true, st)); });
}

TEST(RtbenchRow, RepetitionsAreSummedUpByGoogleBenchmarksStatistics) {
  PointState st;
  const std::vector<GbRun> runs = threeRepetitions(st);
  const TimeStats t = timeStatistics(runs);
  EXPECT_NEAR(t.mean, 20, 1e-9);
  EXPECT_NEAR(t.median, 20, 1e-9);
  EXPECT_NEAR(t.stddev, 10, 1e-9);
  EXPECT_NEAR(t.min, 10, 1e-9);
  EXPECT_NEAR(t.max, 30, 1e-9);
  const Row row = pointRow(point(), st, kContext, runs);
  EXPECT_EQ(row.at("status"), "ok");
  EXPECT_EQ(row.at("repetitions"), "3");
  EXPECT_EQ(row.at("iterations"), "3");
  EXPECT_EQ(row.at("time_ms_mean"), "20");
  EXPECT_EQ(row.at("time_ms_min"), "10");
  EXPECT_EQ(row.at("time_ms_max"), "30");
  EXPECT_EQ(row.at("render_ms"), "20");
  EXPECT_EQ(row.at("build_ms"), "500");
  EXPECT_EQ(row.at("rays_total"), "500");
  EXPECT_EQ(row.at("mrays_per_s"), "0.025");  // 500 rays in 20 ms
  EXPECT_EQ(row.at("device"), "fake device");
  EXPECT_EQ(row.at("code_version"), "v1");
  EXPECT_EQ(row.at("key"), point().key());
}

TEST(RtbenchRow, OneRepetitionIsItsOwnStatisticsWithNoSpread) {
  FakeEngine engine;
  PointState st;
  st.settings.width = 8, st.settings.height = 6;
  const std::vector<GbRun> runs = runPoint(1, [&](benchmark::State& s) { timeRenders(s, engine, true, st); });
  ASSERT_EQ(runs.size(), 1u);
  const TimeStats t = timeStatistics(runs);
  EXPECT_NEAR(t.mean, 10, 1e-9);
  EXPECT_EQ(t.mean, t.median);
  EXPECT_EQ(t.mean, t.min);
  EXPECT_EQ(t.mean, t.max);
  EXPECT_EQ(t.stddev, 0.0);
}

TEST(RtbenchRow, AFailedPointIsSkippedOrAnErrorWithItsReason) {
  GbRun failed;
  failed.error_occurred = true;
  failed.error_message = "from Google Benchmark";
  PointState st;
  st.skipped = true, st.failure = "skipped: predicted 9 s per render";
  Row row = pointRow(point(), st, kContext, {failed});
  EXPECT_EQ(row.at("status"), "skipped");
  EXPECT_EQ(row.at("note"), st.failure);
  EXPECT_EQ(row.count("time_ms_mean"), 0u);
  st = PointState{};
  row = pointRow(point(), st, kContext, {failed});
  EXPECT_EQ(row.at("status"), "error");
  EXPECT_EQ(row.at("note"), "from Google Benchmark");
}

TEST(RtbenchRow, ACpuEngineWithoutADeviceNameIsThisHostsCpu) {
  SweepPoint p = point();
  p.engine = "naive";
  PointState st;
  st.engineName = "naive";
  RowContext c = kContext;
  c.gpu = false;
  GbRun failed;
  failed.error_occurred = true;
  EXPECT_EQ(pointRow(p, st, c, {failed}).at("device"), "Test CPU");
  st.engineName = "";  // never ran: no device at all
  EXPECT_EQ(pointRow(p, st, c, {failed}).at("device"), "");
}

TEST(RtbenchRow, SameRaysComparesEveryKind) {
  const Row row = {{"rays_primary", "4"}, {"rays_reflection", "3"}, {"rays_refraction", "2"}, {"rays_shadow", "1"}};
  EXPECT_TRUE(sameRays(row, {4, 3, 2, 1}));
  EXPECT_FALSE(sameRays(row, {4, 3, 2, 0}));
  EXPECT_FALSE(sameRays(row, {4, 3, 1, 2}));
}

}  // namespace
}  // namespace rtb::bench
