// The pilot model of rtb/cost_estimate.h on made-up pilots: what it runs, what it extrapolates.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rtb/cost_estimate.h"

namespace rtb {
namespace {

RenderSettings settings(std::uint32_t depth) {
  RenderSettings s;
  s.width = 160, s.height = 120, s.spp = 2, s.maxDepth = depth;
  return s;
}

// Pilots whose cost grows 1.5x per depth level from 1 ms (rays: 1000 x 1.5^depth).
struct GrowingPilots {
  std::vector<std::uint32_t> depths;
  PilotRun operator()(const RenderSettings& p) {
    depths.push_back(p.maxDepth);
    EXPECT_EQ(p.width, 40u);
    EXPECT_EQ(p.height, 30u);
    EXPECT_EQ(p.spp, 1u);
    return {1e-3 * std::pow(1.5, p.maxDepth), std::uint64_t(1000 * std::pow(1.5, p.maxDepth))};
  }
};

TEST(CostEstimate, ScalesAPilotByPixelsAndSamples) {
  GrowingPilots pilots;
  PilotSeries series;
  const CostEstimate e = predictCost(series, settings(0), PilotPolicy{1.0, true}, std::ref(pilots));
  EXPECT_EQ(pilots.depths, std::vector<std::uint32_t>{0});
  EXPECT_DOUBLE_EQ(e.seconds, 1e-3 * 32);  // 16x the pixels, 2x the samples
  EXPECT_DOUBLE_EQ(e.rays, 1000.0 * 32);
  EXPECT_TRUE(e.how.empty());
  // A second prediction at the same depth reuses the pilot.
  predictCost(series, settings(0), PilotPolicy{1.0, true}, std::ref(pilots));
  EXPECT_EQ(pilots.depths.size(), 1u);
}

TEST(CostEstimate, ExtrapolatesADeepRenderInsteadOfRunningItsPilot) {
  GrowingPilots pilots;
  PilotSeries series;
  // 1 ms x 1.5^depth passes 0.25 s near depth 14: the pilots climb 0..12, then extrapolate.
  const CostEstimate e = predictCost(series, settings(32), PilotPolicy{0.25, true}, std::ref(pilots));
  EXPECT_EQ(pilots.depths, (std::vector<std::uint32_t>{0, 1, 2, 3, 5, 8, 12}));
  EXPECT_NE(e.how.find("extrapolated from pilots at depths 5, 8 and 12"), std::string::npos) << e.how;
  EXPECT_NEAR(e.growth, 1.5, 1e-2);
  EXPECT_NEAR(e.seconds / (1e-3 * std::pow(1.5, 32) * 32), 1.0, 0.02);
  EXPECT_NEAR(e.rays / (1000 * std::pow(1.5, 32) * 32), 1.0, 0.02);
}

// Rays of a scene whose diffuse pixels stop at depth 0 while its glass pixels' trees double per
// level: R(d) = 50000 + 100 x 2^d (pen-glass's levels add about 1.5x the rays of the level before). The total's growth
// between shallow depths is damped by the diffuse rays; the three-pilot model (the increments grow geometrically)
// extrapolates it exactly.
TEST(CostEstimate, ExtrapolatesTheGrowingPartOfTheRays) {
  auto rays = [](std::uint32_t d) { return 50000.0 + 100.0 * std::pow(2.0, d); };
  std::vector<std::uint32_t> depths;
  auto pilot = [&](const RenderSettings& p) {
    depths.push_back(p.maxDepth);
    return PilotRun{rays(p.maxDepth) * 1e-6, std::uint64_t(rays(p.maxDepth))};
  };
  PilotSeries series;
  // Depths 0 to 5 run (0.050-0.053 s); depth 8 (0.076 s) is extrapolated past the limit from 2, 3
  // and 5 (the first levels' increments are no guide: the model starts at depth 2).
  PilotPolicy policy{0.06, true, 0, true};
  const CostEstimate e = predictCost(series, settings(10), policy, pilot);
  EXPECT_EQ(depths, (std::vector<std::uint32_t>{0, 1, 2, 3, 5}));
  EXPECT_NE(e.how.find("depths 2, 3 and 5"), std::string::npos) << e.how;
  EXPECT_NEAR(e.rays / (rays(10) * 32), 1.0, 1e-6);
  EXPECT_NEAR(e.seconds / (rays(10) * 1e-6 * 32), 1.0, 1e-6) << "time follows the rays";
  // The total's own growth from depths 3 and 5 (1.023x per level) would say 2.6x too few.
  EXPECT_LT(rays(5) * std::pow(std::sqrt(rays(5) / rays(3)), 5) / rays(10), 0.4);
}

TEST(CostEstimate, WithoutClimbingRunsOnePilotAtTheDepth) {
  GrowingPilots pilots;
  PilotSeries series;
  predictCost(series, settings(12), PilotPolicy{0.25, false}, std::ref(pilots));
  EXPECT_EQ(pilots.depths, std::vector<std::uint32_t>{12});
}

TEST(CostEstimate, BoundsRaysPerSampleFromTheSceneAnalysis) {
  SceneFeatures diffuse;
  diffuse.diffuse = true;
  EXPECT_EQ(maxRaysPerSample(diffuse, 2, 32), 3.0);  // a primary ray and two shadow rays
  SceneFeatures mirror = diffuse;
  mirror.mirror = true;
  EXPECT_EQ(maxRaysPerSample(mirror, 1, 4), 10.0);  // 5 segments, each with a shadow ray
  SceneFeatures glass = mirror;
  glass.dielectric = true;
  EXPECT_EQ(maxRaysPerSample(glass, 0, 3), 15.0);  // a full binary tree of depth 3
  EXPECT_TRUE(std::isfinite(maxRaysPerSample(glass, 1, 1024)));
}

TEST(CostEstimate, RoughDurations) {
  EXPECT_EQ(roughDuration(0.0123), "12 ms");
  EXPECT_EQ(roughDuration(42), "42 s");
  EXPECT_EQ(roughDuration(840), "14 min");
  EXPECT_EQ(roughDuration(3.2 * 3600), "3.2 h");
}

}  // namespace
}  // namespace rtb
