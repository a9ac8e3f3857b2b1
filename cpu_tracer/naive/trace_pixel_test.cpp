// --trace-pixel and --cost-image on the naive engine: a pixel's ray tree adds up to the pixel (its
// contributions) and to its cost (its rays), and the cost image adds up to the render's ray totals
// without changing the image.
#include <gtest/gtest.h>

#include "naive/naive_engine.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

struct Rendered {
  FlatScene flat;
  RenderSettings s;
  std::unique_ptr<Engine> engine;
  RenderResult r;
};

Rendered render(const std::string& scene, std::uint32_t w, std::uint32_t h, std::uint32_t spp, std::uint32_t depth,
                bool cost) {
  Rendered x;
  const Scene sc = makeBuiltinScene(scene);
  x.flat = flatten(sc);
  x.s = sc.settings;
  x.s.width = w, x.s.height = h, x.s.spp = spp, x.s.maxDepth = depth;
  EngineOptions o;
  o.costImage = cost;
  x.engine = makeNaiveEngine(o);
  x.engine->build(x.flat);
  x.r = x.engine->render(x.s, {});
  return x;
}

TEST(NaiveTracePixel, TreesAddUpToThePixelAndToItsCost) {
  const Rendered x = render("pen-glass", 40, 29, 2, 6, true);
  ASSERT_EQ(x.r.cost.rays.size(), 40u * 29u);
  for (const auto& [i, j] : {std::pair{20u, 14u}, {5u, 5u}, {30u, 20u}, {0u, 0u}, {21u, 10u}}) {
    SCOPED_TRACE(std::to_string(i) + "," + std::to_string(j));
    const std::vector<RayRecord> rays = x.engine->tracePixel(x.s, i, j, std::nullopt);
    EXPECT_EQ(rays.size(), x.r.cost.rays[j * 40 + i]);
    glm::dvec3 sum(0);
    for (const RayRecord& r : rays) sum += r.contribution;
    const glm::vec3 pixel = x.r.image.at(i, j);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c] / 2.0, pixel[c], 1e-5 * std::max(1.0f, pixel[c]));
    ASSERT_FALSE(rays.empty());
    EXPECT_EQ(rays.front().kind, RayKind::Primary);
    // Sample 1 alone is the second half of the whole tree, ray for ray.
    const std::vector<RayRecord> one = x.engine->tracePixel(x.s, i, j, 1u);
    const auto second = std::find_if(rays.begin(), rays.end(), [](const RayRecord& r) { return r.sample == 1; });
    EXPECT_TRUE(compareRayTrees(std::vector<RayRecord>(second, rays.end()), one, 0.0).same);
  }
}

TEST(NaiveTracePixel, ABackgroundPixelIsOneMissOfTheBackgroundColour) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  auto e = makeNaiveEngine({});
  e->build(flat);
  const std::vector<RayRecord> rays = e->tracePixel(sc.settings, 0, 0, std::nullopt);  // the top-left corner: sky
  ASSERT_EQ(rays.size(), 1u);
  EXPECT_EQ(rays[0].kind, RayKind::Primary);
  EXPECT_FALSE(rays[0].triangle);
  EXPECT_FALSE(rays[0].t);
  EXPECT_EQ(glm::vec3(rays[0].contribution), sc.background);
  EXPECT_EQ(glm::dvec3(rays[0].origin), glm::dvec3(flat.camPos));
}

// mirror-box: every ray hits a mirror, so each sample is one chain of 1 + max_depth rays (the
// harness test's reflection = primary * max_depth, per pixel).
TEST(NaiveTracePixel, AMirrorBoxPixelIsOneChainOfMaxDepthReflections) {
  const Rendered x = render("mirror-box", 16, 12, 1, 7, false);
  const std::vector<RayRecord> rays = x.engine->tracePixel(x.s, 8, 6, std::nullopt);
  std::uint32_t depth = 0;
  std::optional<std::uint32_t> previous;
  for (const RayRecord& r : rays) {
    if (r.kind == RayKind::Shadow) {
      EXPECT_EQ(r.parent, previous);
      continue;
    }
    EXPECT_EQ(r.kind, depth == 0 ? RayKind::Primary : RayKind::Reflection);
    EXPECT_EQ(r.depth, depth);
    EXPECT_EQ(r.parent, previous);
    EXPECT_TRUE(r.triangle);
    previous = r.index;
    ++depth;
  }
  EXPECT_EQ(depth, 8u);
}

TEST(NaiveCostImage, SumsToTheRayTotalsAndChangesNothing) {
  const Rendered plain = render("pen-glass", 40, 29, 2, 6, false), costed = render("pen-glass", 40, 29, 2, 6, true);
  EXPECT_TRUE(plain.r.cost.empty());
  EXPECT_EQ(costed.r.cost.totalRays(), costed.r.rays.total());
  EXPECT_EQ(costed.r.rays, plain.r.rays);
  EXPECT_EQ(costed.r.image.rgb, plain.r.image.rgb);
  double seconds = 0;
  for (float t : costed.r.cost.seconds) {
    EXPECT_GE(t, 0.0f);
    seconds += t;
  }
  // One thread: the pixels' intervals lie inside the render's.
  EXPECT_LE(seconds, costed.r.renderSeconds);
  EXPECT_GT(seconds, 0.0);
}

}  // namespace
}  // namespace rtb
