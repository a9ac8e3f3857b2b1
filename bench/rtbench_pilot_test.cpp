#include "rtbench_pilot.h"

#include <gtest/gtest.h>

#include "rtbench_unit_test_util.h"

namespace rtb::bench {
namespace {

RenderSettings settings(std::uint32_t depth) {
  RenderSettings s;
  s.width = 80, s.height = 60, s.spp = 4, s.maxDepth = depth;
  return s;
}

TEST(RtbenchPilot, CpuPilotsAreAQuarterSizeAndScaleByPixelsAndSamples) {
  Pilots pilots;
  FakeEngine engine;
  int asked = 0;
  auto get = [&]() -> Engine& { return ++asked, engine; };
  std::string how;
  EXPECT_DOUBLE_EQ(pilots.predict("naive", 1, false, settings(0), 0.0f, 30, get, how), 0.01 * 64);
  ASSERT_EQ(engine.renders.size(), 1u);
  EXPECT_EQ(engine.renders[0].width, 20u);
  EXPECT_EQ(engine.renders[0].height, 15u);
  EXPECT_EQ(engine.renders[0].spp, 1u);
  EXPECT_EQ(how, "");
  // The same configuration again: the pilot is reused, no engine is asked for.
  asked = 0;
  EXPECT_DOUBLE_EQ(pilots.predict("naive", 1, false, settings(0), 0.0f, 30, get, how), 0.01 * 64);
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(engine.renders.size(), 1u);
  // Another thread count is another configuration.
  pilots.predict("naive", 2, false, settings(0), 0.0f, 30, get, how);
  EXPECT_EQ(engine.renders.size(), 2u);
  pilots.forget();
  pilots.predict("naive", 1, false, settings(0), 0.0f, 30, get, how);
  EXPECT_EQ(engine.renders.size(), 3u);
}

TEST(RtbenchPilot, GpuPilotsKeepTheFullSizeAndWarmUpFirst) {
  Pilots pilots;
  FakeEngine engine;
  std::string how;
  EXPECT_DOUBLE_EQ(pilots.predict("vulkan", 0, true, settings(0), 0.0f, 30, [&]() -> Engine& { return engine; }, how),
                   0.01 * 4);
  ASSERT_EQ(engine.renders.size(), 2u);
  EXPECT_EQ(engine.renders[1].width, 80u);
  EXPECT_EQ(engine.renders[1].height, 60u);
}

TEST(RtbenchPilot, DeepPointsClimbThroughShallowerPilots) {
  Pilots pilots;
  FakeEngine engine;
  std::string how;
  pilots.predict("naive", 1, false, settings(3), 0.0f, 30, [&]() -> Engine& { return engine; }, how);
  std::vector<std::uint32_t> depths;
  for (const RenderSettings& s : engine.renders) depths.push_back(s.maxDepth);
  EXPECT_EQ(depths, (std::vector<std::uint32_t>{0, 1, 2, 3}));
}

TEST(RtbenchPilot, TheBudgetCountsRepetitionsWarmUpAndTheGpuCountingRender) {
  // Short renders get a full warm-up: 3 repetitions + 1.
  BudgetVerdict v = checkBudget(0.5, "", 3, false, 30);
  EXPECT_TRUE(v.fullWarmUp);
  EXPECT_DOUBLE_EQ(v.seconds, 2.0);
  EXPECT_EQ(v.skipped, "");
  // Long ones are warm after their pilot; a GPU point adds the render that counts rays.
  v = checkBudget(2.0, "", 3, false, 7);
  EXPECT_FALSE(v.fullWarmUp);
  EXPECT_DOUBLE_EQ(v.seconds, 6.0);
  EXPECT_EQ(v.skipped, "");
  v = checkBudget(2.0, "extrapolated from pilots at depths 3 and 5", 3, true, 7);
  EXPECT_DOUBLE_EQ(v.seconds, 8.0);
  EXPECT_EQ(v.skipped,
            "skipped: predicted 2 s per render (extrapolated from pilots at depths 3 and 5), 8 s for the point > budget "
            "7 s");
}

}  // namespace
}  // namespace rtb::bench
