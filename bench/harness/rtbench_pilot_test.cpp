// Pilots and the budget: directly, then through rtbench (points skipped with their prediction).
#include "rtbench_pilot.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "rtb/image.h"

#include "rtbench_test_util.h"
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
  EXPECT_DOUBLE_EQ(pilots.predict("naive", 1, false, true, settings(0), 0.0f, 30, get, how), 0.01 * 64);
  ASSERT_EQ(engine.renders.size(), 1u);
  EXPECT_EQ(engine.renders[0].width, 20u);
  EXPECT_EQ(engine.renders[0].height, 15u);
  EXPECT_EQ(engine.renders[0].spp, 1u);
  EXPECT_EQ(how, "");
  // The same configuration again: the pilot is reused, no engine is asked for.
  asked = 0;
  EXPECT_DOUBLE_EQ(pilots.predict("naive", 1, false, true, settings(0), 0.0f, 30, get, how), 0.01 * 64);
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(engine.renders.size(), 1u);
  // Another thread count is another configuration.
  pilots.predict("naive", 2, false, true, settings(0), 0.0f, 30, get, how);
  EXPECT_EQ(engine.renders.size(), 2u);
  pilots.forget();
  pilots.predict("naive", 1, false, true, settings(0), 0.0f, 30, get, how);
  EXPECT_EQ(engine.renders.size(), 3u);
}

TEST(RtbenchPilot, GpuPilotsKeepTheFullSizeAndWarmUpFirst) {
  Pilots pilots;
  FakeEngine engine;
  std::string how;
  EXPECT_DOUBLE_EQ(pilots.predict(
                       "vulkan", 0, true, true, settings(0), 0.0f, 30, [&]() -> Engine& { return engine; }, how),
                   0.01 * 4);
  ASSERT_EQ(engine.renders.size(), 2u);
  EXPECT_EQ(engine.renders[1].width, 80u);
  EXPECT_EQ(engine.renders[1].height, 60u);
}

TEST(RtbenchPilot, DeepPointsClimbThroughShallowerPilots) {
  Pilots pilots;
  FakeEngine engine;
  std::string how;
  pilots.predict(
      "naive", 1, false, true, settings(3), 0.0f, 30, [&]() -> Engine& { return engine; }, how);
  std::vector<std::uint32_t> depths;
  for (const RenderSettings& s : engine.renders) depths.push_back(s.maxDepth);
  EXPECT_EQ(depths, (std::vector<std::uint32_t>{0, 1, 2, 3}));
}

// Mirrors alone make one ray per depth level: cost grows linearly. Extrapolating the pilots at depths
// 16 and 24 geometrically predicted mirror-box at depth 1000 at 32 s (it renders in 14 ms); one pilot
// at the point's own depth is the prediction.
TEST(RtbenchPilot, LinearGrowthIsPilotedAtItsDepthNotExtrapolated) {
  Pilots pilots;
  FakeEngine engine;
  auto depthOf = [&](int n) { return engine.renders[std::size_t(n)].maxDepth; };
  engine.seconds = [&](int n) { return 1e-3 * (1 + depthOf(n)); };
  engine.rays = [&](int n) { return RayCounts{100, 100 * std::uint64_t(depthOf(n)), 0, 0}; };
  std::string how;
  const double t = pilots.predict(
      "naive", 1, false, false, settings(1000), 0.0f, 30, [&]() -> Engine& { return engine; }, how);
  ASSERT_EQ(engine.renders.size(), 1u);
  EXPECT_EQ(engine.renders[0].maxDepth, 1000u);
  EXPECT_EQ(how, "");
  EXPECT_DOUBLE_EQ(t, 1e-3 * 1001 * 64);
  // With dielectrics the same point climbs (and is extrapolated by the counted rays' growth).
  Pilots glass;
  FakeEngine split;
  split.seconds = [&](int n) { return 1e-3 * std::exp2(double(split.renders[std::size_t(n)].maxDepth)); };
  split.rays = [&](int n) {
    return RayCounts{100, 100 * (std::uint64_t(1) << split.renders[std::size_t(n)].maxDepth), 0, 0};
  };
  glass.predict(
      "naive", 1, false, true, settings(1000), 0.0f, 30, [&]() -> Engine& { return split; }, how);
  EXPECT_GT(split.renders.size(), 2u);
  EXPECT_LT(split.renders.back().maxDepth, 1000u);
  EXPECT_EQ(how.rfind("extrapolated from pilots at depths", 0), 0u) << how;
}

// The same through rtbench: mirror-box at depth 1000 fits a 1 s budget and is measured.
TEST(Rtbench, MirrorsAtDepth1000AreMeasuredNotSkippedByAnExponentialGuess) {
  const fs::path out = tempDir("mirror-deep");
  // clang-format off
  const std::vector<std::string> args = {"--engines", "naive", "--scenes", "mirror-box", "--sizes", "16x12",
                                         "--depths", "1000", "--spp", "1", "--repetitions", "1", "--min-time", "0",
                                         "--max-seconds-per-point", "1", "--no-reference", "--no-images",
                                         "--out", out.string(), "--machine", "m"};
  // clang-format on
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0) << readFile(out / "log.txt");
  const ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 1u);
  EXPECT_EQ(t.rows().front().at("status"), "ok") << t.rows().front().at("note");
  fs::remove_all(out);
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
  EXPECT_EQ(
      v.skipped,
      "skipped: predicted 2 s per render (extrapolated from pilots at depths 3 and 5), 8 s for the point > budget "
      "7 s");
}

TEST(Rtbench, RecordsPointsOverTheBudgetAsSkippedWithTheirPrediction) {
  const fs::path out = tempDir("budget");
  auto args = tinySweep(out, "0,2");
  args.push_back("--no-reference");
  auto tight = args;
  *(std::find(tight.begin(), tight.end(), "--max-seconds-per-point") + 1) = "0.000000001";
  ASSERT_EQ(runRtbench(tight, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) {
    EXPECT_EQ(r.at("status"), "skipped");
    EXPECT_GT(std::stod(r.at("predicted_s")), 0.0);
    EXPECT_NE(r.at("note").find("predicted"), std::string::npos);
    EXPECT_TRUE(r.at("time_ms_mean").empty());  // nothing invented
    EXPECT_TRUE(r.at("image").empty());
  }
  EXPECT_TRUE(fs::is_empty(out / "images"));

  // Run again under the same budget: the points are settled (it would skip them again), so
  // nothing is piloted or rewritten, and --list says so.
  const std::string before = readFile(out / "rtbench.csv");
  ASSERT_EQ(runRtbench(tight, out / "log_again.txt"), 0) << readFile(out / "log_again.txt");
  EXPECT_NE(readFile(out / "log_again.txt").find("2 points, 2 already recorded"), std::string::npos)
      << readFile(out / "log_again.txt");
  EXPECT_EQ(readFile(out / "rtbench.csv"), before);
  auto list = tight;
  list.push_back("--list");
  ASSERT_EQ(runRtbench(list, out / "list_tight.txt"), 0);
  EXPECT_NE(readFile(out / "list_tight.txt").find("2 points, 0 done, 2 skipped by this budget, 0 to run"),
            std::string::npos)
      << readFile(out / "list_tight.txt");
  list = args;
  list.push_back("--list");
  ASSERT_EQ(runRtbench(list, out / "list_lifted.txt"), 0);
  EXPECT_NE(readFile(out / "list_lifted.txt").find("2 points, 0 done, 0 skipped by this budget, 2 to run"),
            std::string::npos)
      << readFile(out / "list_lifted.txt");

  // With the budget lifted the same points run, replacing their skipped rows, predicted from the
  // predictions their rows recorded (no pilot): set to 0.25 s a render, each point counts its
  // repetition and its warm-up.
  for (Row r : t.rows()) {
    r["predicted_s"] = "0.25";
    t.upsert(r);
  }
  t.save((out / "rtbench.csv").string());
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  EXPECT_NE(readFile(out / "log2.txt").find("predicted about 1 s for the 2 points to run"), std::string::npos)
      << readFile(out / "log2.txt");
  t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) EXPECT_EQ(r.at("status"), "ok");
  fs::remove_all(out);
}

// A naive point measured by crops (forced here: a tiny point fits the budget whole) has exactly the
// whole render's rays and image, its time the sum of its crops', and says so in the crops column.
TEST(Rtbench, NaivePointsMeasuredByCropsAreTheWholeRender) {
  const fs::path whole = tempDir("crops_whole"), cropped = tempDir("crops_3");
  auto args = tinySweep(whole, "3");
  auto set = [&](const std::string& flag, const std::string& value) {
    *(std::find(args.begin(), args.end(), flag) + 1) = value;
  };
  set("--sizes", "32x24"), set("--spp", "2"), set("--repetitions", "2");
  args.push_back("--no-reference");
  ASSERT_EQ(runRtbench(args, whole / "log.txt"), 0) << readFile(whole / "log.txt");
  set("--out", cropped.string());
  for (const char* a : {"--crops", "3", "--force-crops-for-testing"}) args.push_back(a);
  ASSERT_EQ(runRtbench(args, cropped / "log.txt"), 0) << readFile(cropped / "log.txt");
  const ResultTable a = readTable(whole), b = readTable(cropped);
  ASSERT_EQ(a.rows().size(), 1u);
  ASSERT_EQ(b.rows().size(), 1u);
  const Row &w = a.rows().front(), &c = b.rows().front();
  EXPECT_EQ(w.at("status"), "ok");
  EXPECT_EQ(c.at("status"), "ok") << c.at("note");
  EXPECT_EQ(w.at("crops"), "1");
  EXPECT_EQ(c.at("crops"), "3");
  EXPECT_EQ(c.at("key"), w.at("key")) << "the same point however it is measured";
  for (const char* k : {"rays_primary", "rays_reflection", "rays_refraction", "rays_shadow"})
    EXPECT_EQ(c.at(k), w.at(k)) << k;
  EXPECT_TRUE(c.at("note").empty()) << c.at("note");  // the crops' rays equal the whole warm-up's
  EXPECT_GT(std::stod(c.at("time_ms_mean")), 0.0);
  const Image iw = readImage((whole / w.at("image")).string()), ic = readImage((cropped / c.at("image")).string());
  EXPECT_EQ(iw.rgb, ic.rgb) << "the stitched image is the whole render's";
  fs::remove_all(whole);
  fs::remove_all(cropped);
}

TEST(RtbenchPilot, CropBudgetCountsTheCropsConcurrent) {
  BudgetVerdict v = checkCropBudget(10, "", 3, 2, 16);
  EXPECT_DOUBLE_EQ(v.seconds, 15);  // 3 renders of 10 s, each in 2 crops at once
  EXPECT_TRUE(v.skipped.empty());
  EXPECT_FALSE(v.fullWarmUp);
  v = checkCropBudget(10, "", 3, 2, 14);
  EXPECT_EQ(v.skipped, "skipped: predicted 10 s per render, 15 s for the point in 2 concurrent crops > budget 14 s");
  // Over the budget whole (3 x 10 s + warm-up > 16 s): by 2 crops, no warm-up.
  const BudgetVerdict whole = checkBudget(10, "", 3, false, 16);
  ASSERT_FALSE(whole.skipped.empty());
  CropPlan plan = planCrops(whole, 10, "", 3, true, 2, false, 16);
  EXPECT_EQ(plan.crops, 2u);
  EXPECT_TRUE(plan.budget.skipped.empty());
  EXPECT_FALSE(plan.budget.fullWarmUp);
  EXPECT_EQ(planCrops(whole, 10, "", 3, false, 2, false, 16).crops, 1u) << "only the naive engine";
  EXPECT_EQ(planCrops(whole, 10, "", 3, true, 1, false, 16).crops, 1u) << "--crops 1: never";
  plan = planCrops(whole, 10, "", 3, true, 2, false, 14);  // still over the budget in crops
  EXPECT_EQ(plan.crops, 1u);
  EXPECT_NE(plan.budget.skipped.find("in 2 concurrent crops"), std::string::npos);
  const BudgetVerdict fits = checkBudget(0.01, "", 3, false, 16);
  EXPECT_EQ(planCrops(fits, 0.01, "", 3, true, 2, false, 16).crops, 1u) << "a point that fits runs whole";
  plan = planCrops(fits, 0.01, "", 3, true, 2, true, 16);
  EXPECT_EQ(plan.crops, 2u);
  EXPECT_TRUE(plan.budget.fullWarmUp) << "forced: the whole warm-up stays";
  EXPECT_EQ(cropCount(5), 5u);
  EXPECT_GE(cropCount(0), 1u);
}

// A point deep enough that its own pilot would take long is predicted from shallower pilots even
// when no shallower point is in the sweep (a resumed sweep has only its unfinished points): naive
// pen-glass at 160x117 depth 16 (a 40x29 pilot of ~0.4 M rays, several seconds) is extrapolated.
TEST(Rtbench, DeepPointsArePredictedFromShallowerPilotsEvenAlone) {
  const fs::path out = tempDir("deep");
  // clang-format off
  const std::vector<std::string> args = {"--engines", "naive", "--sizes", "160x117", "--depths", "16", "--spp", "1",
                                         "--repetitions", "1", "--min-time", "0", "--max-seconds-per-point", "1",
                                         "--no-reference", "--no-images", "--out", out.string(), "--machine", "m"};
  // clang-format on
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0) << readFile(out / "log.txt");
  ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 1u);
  const Row& r = t.rows().front();
  EXPECT_EQ(r.at("status"), "skipped");
  EXPECT_NE(r.at("note").find("extrapolated from pilots at depths"), std::string::npos) << r.at("note");
  fs::remove_all(out);
}

// The pilot's time is scaled by pixels x spp. That holds on a CPU at a quarter of the size, not on a
// GPU, whose small renders leave it idle: GPU pilots keep the point's size (and its depth and seed).
TEST(Rtbench, GpuPilotsKeepTheFullSizeCpuPilotsAQuarter) {
  rtb::RenderSettings point;
  point.width = 1024, point.height = 747, point.spp = 64, point.maxDepth = 10, point.seed = 9;
  const rtb::RenderSettings cpu = rtb::pilotSettings(point, false);
  EXPECT_EQ(cpu.width, 256u);
  EXPECT_EQ(cpu.height, 186u);
  EXPECT_EQ(cpu.spp, 1u);
  const rtb::RenderSettings gpu = rtb::pilotSettings(point, true);
  EXPECT_EQ(gpu.width, 1024u);
  EXPECT_EQ(gpu.height, 747u);
  EXPECT_EQ(gpu.spp, 1u);
  for (const rtb::RenderSettings& p : {cpu, gpu}) {
    EXPECT_EQ(p.maxDepth, 10u);
    EXPECT_EQ(p.seed, 9u);
  }
  // predictCost pilots at that size and scales by pixels x spp: a full-size pilot by spp alone.
  for (bool full : {false, true}) {
    rtb::PilotSeries series;
    rtb::PilotPolicy policy;
    policy.climb = false;
    policy.fullSize = full;
    std::uint32_t pilotWidth = 0;
    const rtb::CostEstimate e = rtb::predictCost(series, point, policy, [&](const rtb::RenderSettings& ps) {
      pilotWidth = ps.width;
      return rtb::PilotRun{0.5, 1000};
    });
    EXPECT_EQ(pilotWidth, full ? 1024u : 256u);
    const double scale = full ? 64.0 : 64.0 * (1024.0 * 747.0) / (256.0 * 186.0);
    EXPECT_DOUBLE_EQ(e.seconds, 0.5 * scale);
    EXPECT_DOUBLE_EQ(e.rays, 1000 * scale);
  }
  point.width = 8, point.height = 6;  // never below 4x3
  EXPECT_EQ(rtb::pilotSettings(point, false).width, 4u);
  EXPECT_EQ(rtb::pilotSettings(point, false).height, 3u);
}

}  // namespace
}  // namespace rtb::bench
