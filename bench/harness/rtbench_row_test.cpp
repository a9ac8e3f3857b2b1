#include "rtbench_row.h"

#include <chrono>
#include <thread>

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

// A GPU point over three repetitions: timestamps of 10, 30 and 20 ms, render calls that take at
// least 10, 50 and 30 ms on the clock.
std::vector<GbRun> threeRepetitions(PointState& st) {
  FakeEngine engine;
  engine.seconds = [](int n) {
    std::this_thread::sleep_for(std::chrono::milliseconds(n == 0 ? 10 : n == 1 ? 50 : 30));
    return n == 0 ? 0.010 : n == 1 ? 0.030 : 0.020;
  };
  st.settings.width = 8, st.settings.height = 6;
  st.rays = {300, 100, 0, 100}, st.raysKnown = true;
  return runPoint(3, [&](benchmark::State& s) { publishCounters(s, st, timeRenders(s, engine, true, st)); });
}

TEST(RtbenchRow, RepetitionsAreSummedUpByGoogleBenchmarksStatistics) {
  PointState st;
  const std::vector<GbRun> runs = threeRepetitions(st);
  // time_ms_* are the render calls' wall times (slept, so bounded below, ordered like the sleeps).
  const TimeStats t = timeStatistics(runs);
  EXPECT_GE(t.min, 10);
  EXPECT_GE(t.median, 30);
  EXPECT_GE(t.max, 50);
  EXPECT_LT(t.min, t.median);
  EXPECT_LT(t.median, t.max);
  EXPECT_GE(t.mean, 30);
  EXPECT_GT(t.stddev, 0);
  const Row row = pointRow(point(), st, kContext, runs);
  EXPECT_EQ(row.at("status"), "ok");
  EXPECT_EQ(row.at("repetitions"), "3");
  EXPECT_EQ(row.at("iterations"), "3");
  EXPECT_EQ(row.at("time_ms_min"), csvNumber(t.min, 8));
  EXPECT_EQ(row.at("time_ms_max"), csvNumber(t.max, 8));
  // The GPU's timestamps, exactly, in their own columns: never the point's time.
  EXPECT_EQ(row.at("gpu_ms_mean"), "20");
  EXPECT_EQ(row.at("gpu_ms_median"), "20");
  EXPECT_EQ(row.at("render_ms"), "20");
  EXPECT_EQ(row.at("build_ms"), "500");
  EXPECT_EQ(row.at("rays_total"), "500");
  EXPECT_EQ(row.at("mrays_per_s"), csvNumber(500 / (t.mean * 1e-3) / 1e6, 8));  // on the wall time
  EXPECT_EQ(row.at("device"), "fake device");
  EXPECT_EQ(row.at("code_version"), "v1");
  EXPECT_EQ(row.at("key"), point().key());
}

TEST(RtbenchRow, OneRepetitionIsItsOwnStatisticsWithNoSpread) {
  FakeEngine engine;
  engine.wallSleep = 0.01;
  PointState st;
  st.settings.width = 8, st.settings.height = 6;
  const std::vector<GbRun> runs = runPoint(1, [&](benchmark::State& s) { timeRenders(s, engine, true, st); });
  ASSERT_EQ(runs.size(), 1u);
  const TimeStats t = timeStatistics(runs);
  EXPECT_GE(t.mean, 10);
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
