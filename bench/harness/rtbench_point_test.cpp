// One point under Google Benchmark, and the error measures it records against known values.
#include "rtbench_point.h"

#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "rtb/flip.h"
#include "rtb/metrics.h"
#include "rtbench_gbench.h"
#include "rtbench_unit_test_util.h"

namespace rtb::bench {
namespace {

PointState stateAt(std::uint32_t w, std::uint32_t h) {
  PointState st;
  st.settings.width = w, st.settings.height = h;
  return st;
}

TEST(RtbenchPoint, GpuRendersAreTimedByTheCallWithTheirTimestampsApart) {
  FakeEngine engine;
  engine.wallSleep = 0.02;
  PointState st = stateAt(8, 6);
  st.rays = {1, 2, 3, 4}, st.raysKnown = true;  // counted apart, by a render that counts
  const std::vector<GbRun> runs = runPoint(1, [&](benchmark::State& s) {
    const TimedRenders sums = timeRenders(s, engine, true, st);
    publishCounters(s, st, sums);
  });
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_FALSE(runs[0].error_occurred);
  EXPECT_GE(runMilliseconds(runs[0]), 20.0) << "the render call's wall time, as for a CPU engine";
  EXPECT_EQ(st.rays, (RayCounts{1, 2, 3, 4})) << "a GPU's timed renders do not count rays";
  EXPECT_EQ(st.engineName, "fake");
  EXPECT_EQ(st.image.width, 8u);
  const auto& c = runs[0].counters;
  EXPECT_DOUBLE_EQ(double(c.at("threads_used")), 3);
  EXPECT_DOUBLE_EQ(double(c.at("build_ms")), 500);
  EXPECT_NEAR(double(c.at("render_ms")), 10, 1e-9);
  EXPECT_GE(double(c.at("wall_ms")), 20) << "the render call's own clock time, not the timestamps'";
  EXPECT_NEAR(double(c.at("gpu_ms")), 10, 1e-9) << "the timestamps, in their own counter";
  EXPECT_DOUBLE_EQ(double(c.at("rays_shadow")), 4);
  EXPECT_EQ(c.count("ref_rmse"), 0u);
}

TEST(RtbenchPoint, CpuRaysAreKeptAndTheirVariationNoticed) {
  FakeEngine engine;
  engine.rays = [](int n) { return n < 2 ? RayCounts{100, 0, 0, 0} : RayCounts{101, 0, 0, 0}; };
  PointState st = stateAt(4, 3);
  int calls = 0;
  runPoint(3, [&](benchmark::State& s) {
    publishCounters(s, st, timeRenders(s, engine, false, st));
    EXPECT_EQ(st.raysStable, ++calls < 3) << "after render " << calls;
    EXPECT_EQ(s.counters.count("gpu_ms"), 0u) << "a CPU engine has no timestamps";
  });
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(st.rays.primary, 101u);
}

TEST(RtbenchPoint, ARenderErrorSkipsTheRepetitionWithItsMessage) {
  FakeEngine engine;
  engine.failAt = 0;
  PointState st = stateAt(4, 3);
  const std::vector<GbRun> runs = runPoint(1, [&](benchmark::State& s) { timeRenders(s, engine, false, st); });
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(runs[0].error_occurred);
  EXPECT_EQ(runs[0].error_message, "fake device lost");
  EXPECT_EQ(st.failure, "fake device lost");
}

TEST(RtbenchPoint, ErrorsOfAnImageAgainstItselfAndAnOffsetOne) {
  Image a(8, 6), b(8, 6);
  for (float& v : b.rgb) v = 0.125f;
  const ErrorSet same = measureError(a, a);
  EXPECT_TRUE(same.valid);
  EXPECT_EQ(same.diff.rmse, 0.0);
  EXPECT_EQ(same.flip, 0.0);
  const ErrorSet off = measureError(a, b);
  EXPECT_NEAR(off.diff.rmse, 0.125, 1e-9);
  EXPECT_NEAR(off.diff.maxAbs, 0.125, 1e-9);
  EXPECT_GT(off.flip, 0.0);
}

// The error measures recorded per point, on images with known answers.
TEST(ErrorMetrics, PsnrAndRmseOfAConstantOffset) {
  Image a(8, 8), b(8, 8);
  for (float& v : b.rgb) v = 0.1f;
  const ImageDiff d = compareImages(a, b);
  EXPECT_NEAR(d.rmse, 0.1, 1e-6);
  EXPECT_NEAR(d.psnr, 20.0, 1e-4);  // 10 log10(1 / 0.01)
  EXPECT_NEAR(d.maxAbs, 0.1, 1e-6);
  EXPECT_NEAR(d.meanAbs, 0.1, 1e-6);
  EXPECT_TRUE(std::isinf(compareImages(a, a).psnr));
  EXPECT_EQ(flipMean(a, a), 0.0);
}

// The busy rule with exact answers: CPU share of the threads, load beyond the free cores, GPU by
// load alone, and unknown inputs.
TEST(RtbenchBusy, CpuEnginesBelowThreeQuartersOfTheirThreadsAreBusy) {
  // Embree, 2 threads: 2.73 s of CPU in 5.58 s of wall is 0.489 of 2 threads.
  BusyVerdict v = busyVerdict(2.73, 5.58, 2, 0.0, 2, false);
  EXPECT_TRUE(v.known);
  EXPECT_TRUE(v.busy);
  EXPECT_EQ(v.why, "CPU 2.73 s in 5.58 s wall, 0.489 of 2 threads");
  EXPECT_FALSE(busyVerdict(10.9, 5.58, 2, 2.1, 2, false).busy);  // 1.95 of 2; 0.1 beyond its own
  EXPECT_FALSE(busyVerdict(3.0, 2.0, 2, -1, 2, false).busy);     // exactly 0.75 of 2: not below
  EXPECT_TRUE(busyVerdict(2.99, 2.0, 2, -1, 2, false).busy);
  EXPECT_FALSE(busyVerdict(5.4, 5.58, 1, 1.9, 2, false).busy);  // naive: 0.968 of its one thread
  // Threads beyond the CPUs: the CPUs are what they could use.
  EXPECT_FALSE(busyVerdict(1.9, 1.0, 8, -1, 2, false).busy);
  EXPECT_TRUE(busyVerdict(1.4, 1.0, 8, -1, 2, false).busy);
}

TEST(RtbenchBusy, OtherLoadBeyondTheFreeCoresIsBusy) {
  // Naive on 2 CPUs leaves 1 core free: other load 1 fits it, 2.6 does not (margin 0.5).
  EXPECT_FALSE(busyVerdict(1, 1, 1, 2.0, 2, false).busy);
  EXPECT_FALSE(busyVerdict(1, 1, 1, 2.5, 2, false).busy);  // 1.5 beyond: not above 1 + 0.5
  const BusyVerdict v = busyVerdict(1, 1, 1, 3.6, 2, false);
  EXPECT_TRUE(v.busy);
  EXPECT_EQ(v.why, "load 3.6 on 2 CPUs: 2.6 beyond its own 1 threads, 1 cores free");
  // All 16 cores of 16: other load above 0.5 is busy.
  EXPECT_TRUE(busyVerdict(16, 1, 16, 16.6, 16, false).busy);
  EXPECT_FALSE(busyVerdict(16, 1, 16, 16.4, 16, false).busy);
}

TEST(RtbenchBusy, GpuEnginesAreJudgedByTheLoadAlone) {
  EXPECT_FALSE(busyVerdict(0.1, 5, 1, 1.0, 2, true).busy) << "CPU/wall of a GPU engine is meaningless";
  EXPECT_TRUE(busyVerdict(0.1, 5, 1, 3.0, 2, true).busy);  // 2 beyond its thread, 1 core free
  EXPECT_FALSE(busyVerdict(0.1, 5, 1, -1, 2, true).known) << "no load: no verdict";
}

TEST(RtbenchBusy, WithoutInputsThereIsNoVerdict) {
  EXPECT_FALSE(busyVerdict(1, 0, 2, -1, 0, false).known);
  // A call shorter than 20 ms cannot keep its threads busy: no CPU verdict (the load's still counts).
  EXPECT_FALSE(busyVerdict(0.0003, 0.0003, 2, -1, 2, false).known);
  EXPECT_TRUE(busyVerdict(0.01, 0.02, 2, -1, 2, false).busy);
  EXPECT_TRUE(busyVerdict(0.0003, 0.0003, 2, 4.66, 2, false).busy);
  EXPECT_FALSE(busyVerdict(PointState{}, false).known) << "no timed call";
  PointState st;
  st.timedCalls = 2, st.cpuSeconds = 2, st.callSeconds = 4, st.threadsUsed = 2, st.crops = 1, st.cpus = 2;
  EXPECT_TRUE(busyVerdict(st, false).busy);  // 0.5 of 2 threads
  st.threadsUsed = 1;
  EXPECT_TRUE(busyVerdict(st, false).busy);  // 0.5 of 1 thread
  st.cpuSeconds = 3.5;
  EXPECT_FALSE(busyVerdict(st, false).busy);  // 0.875 of 1 thread
  st.crops = 2;                               // two crops concurrently: 0.875 of 2
  EXPECT_TRUE(busyVerdict(st, false).busy);
}

TEST(RtbenchBusy, TimedRendersRecordCpuTimeAndLoad) {
  FakeEngine engine;
  engine.wallSleep = 0.01;
  PointState st = stateAt(8, 6);
  runPoint(1, [&](benchmark::State& s) { timeRenders(s, engine, false, st); });
  EXPECT_GE(st.timedCalls, 1u);
  EXPECT_GE(st.callSeconds, 0.01 * st.timedCalls);
  EXPECT_LT(st.cpuSeconds, st.callSeconds) << "a sleeping render uses less CPU than wall time";
  EXPECT_GT(st.cpus, 0u);
  EXPECT_GE(st.loadMax, 0.0);
}

}  // namespace
}  // namespace rtb::bench
