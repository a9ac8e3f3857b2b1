// --trace-pixel and --cost-image on the Vulkan engine, both paths, on whatever device traces rays
// (lavapipe in CI), with the validation layer on (vulkan_engine_test.cpp turns it on for the binary).
#include <gtest/gtest.h>

#include <cstdio>

#include "gpu_tracer/vulkan_engine.h"
#include "naive/naive_engine.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

std::unique_ptr<Engine> tryVulkan(const std::string& mode, bool costImage, std::string& reason) {
  EngineOptions o;
  o.mode = mode;
  o.costImage = costImage;
  try {
    return makeVulkanEngine(o);
  } catch (const Error& e) {
    reason += mode + ": " + e.what() + "; ";
    return nullptr;
  }
}

// The GPU's rounding (normalize, division, its own triangle test) moves values in the last bits; the
// tree (kinds, depths, parents, triangles, occlusion) is the naive engine's, and both paths run the
// same shader code, so they agree exactly with each other.
TEST(VulkanTracePixel, CentreOfPenGlassIsTheNaiveTreeInBothModes) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 160, s.height = 117, s.spp = 1, s.maxDepth = 10;
  auto naive = makeNaiveEngine({});
  naive->build(flat);
  const std::vector<RayRecord> ref = naive->tracePixel(s, 80, 58, std::nullopt);
  std::vector<std::vector<RayRecord>> trees;
  std::string reasons;
  for (const std::string mode : {"query", "pipeline"}) {
    SCOPED_TRACE(mode);
    auto engine = tryVulkan(mode, false, reasons);
    if (!engine) continue;
    const std::uint64_t messagesBefore = vulkanValidationMessages();
    engine->build(flat);
    const RenderResult before = engine->render(s, {});
    trees.push_back(engine->tracePixel(s, 80, 58, std::nullopt));
    const RayTreeDiff d = compareRayTrees(ref, trees.back(), 1e-4);
    std::printf("[trace-pixel] pen-glass centre, naive vs %s: %s\n", engine->name().c_str(),
                describeRayTreeDiff(d, ref).c_str());
    EXPECT_TRUE(d.same) << describeRayTreeDiff(d, ref) << "\n  "
                        << tracePixelCommand("naive", "pen-glass", s, 80, 58, "a.jsonl") << "\n  "
                        << tracePixelCommand(engine->name(), "pen-glass", s, 80, 58, "b.jsonl");
    EXPECT_LT(d.maxMatched, 1e-4);
    EXPECT_EQ(trees.back().size(), ref.size());
    // One sample of it, and a render after it: tracing leaves nothing behind.
    EXPECT_TRUE(compareRayTrees(engine->tracePixel(s, 80, 58, 0u), trees.back(), 0.0).same);
    const RenderResult after = engine->render(s, {});
    EXPECT_EQ(after.image.rgb, before.image.rgb);
    EXPECT_EQ(after.rays, before.rays);
    EXPECT_EQ(vulkanValidationMessages(), messagesBefore) << "validation-layer messages (see stderr)";
  }
  if (trees.empty()) GTEST_SKIP() << reasons;
  if (trees.size() == 2) {
    const RayTreeDiff d = compareRayTrees(trees[0], trees[1], 0.0);
    EXPECT_TRUE(d.same) << "query vs pipeline: " << describeRayTreeDiff(d, trees[0]);
  }
}

// A tree too big for the first trace buffer (4096 records) is traced again with room for all.
TEST(VulkanTracePixel, ATreeLargerThanTheFirstBufferComesWhole) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 160, s.height = 117, s.spp = 256, s.maxDepth = 10;  // 256 samples of 27 rays: 6912
  std::string reasons;
  auto engine = tryVulkan("auto", false, reasons);
  if (!engine) GTEST_SKIP() << reasons;
  engine->build(flat);
  const std::vector<RayRecord> rays = engine->tracePixel(s, 80, 58, std::nullopt);
  EXPECT_GT(rays.size(), 4096u);
  EXPECT_EQ(rays.back().sample, 255u);
  auto naive = makeNaiveEngine({});
  naive->build(flat);
  EXPECT_EQ(rays.size(), naive->tracePixel(s, 80, 58, std::nullopt).size());
}

TEST(VulkanCostImage, SumsToTheRayCountersInBothModesAndChangesNothing) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 45, s.height = 33, s.spp = 3, s.maxDepth = 5;
  auto naive = makeNaiveEngine([] {
    EngineOptions o;
    o.costImage = true;
    return o;
  }());
  naive->build(flat);
  const RenderResult n = naive->render(s, {});
  bool ran = false;
  std::string reasons;
  for (const std::string mode : {"query", "pipeline"}) {
    SCOPED_TRACE(mode);
    auto plain = tryVulkan(mode, false, reasons), costed = tryVulkan(mode, true, reasons);
    if (!plain || !costed) continue;
    ran = true;
    plain->build(flat), costed->build(flat);
    const RenderResult p = plain->render(s, {}), c = costed->render(s, {});
    ASSERT_EQ(c.cost.rays.size(), std::size_t(45 * 33));
    EXPECT_TRUE(c.cost.seconds.empty());  // no time per pixel on the GPU
    EXPECT_EQ(c.cost.totalRays(), c.rays.total());
    EXPECT_EQ(c.rays, p.rays);
    EXPECT_EQ(c.image.rgb, p.image.rgb);
    std::size_t differing = 0;
    for (std::size_t i = 0; i < c.cost.rays.size(); ++i) differing += c.cost.rays[i] != n.cost.rays[i];
    EXPECT_LE(differing, 1u) << "pixels whose ray counts differ from the naive engine's";
  }
  if (!ran) GTEST_SKIP() << reasons;
}

}  // namespace
}  // namespace rtb
