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

}  // namespace
}  // namespace rtb::bench
