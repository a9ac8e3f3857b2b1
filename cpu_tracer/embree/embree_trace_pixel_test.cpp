// --trace-pixel and --cost-image on the Embree engine against the naive engine: the same ray tree
// for the centre pixel of pen-glass, and a cost image over tiles and threads that adds up.
#include <gtest/gtest.h>

#include <iostream>

#include "embree/embree_engine.h"
#include "naive/naive_engine.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

// The two triangle tests round differently (Embree's is not Moeller-Trumbore), so t, the
// barycentrics and what follows from them differ in the last bits; kinds, depths, parents,
// triangles, occlusion and the number of rays are identical.
TEST(EmbreeTracePixel, CentreOfPenGlassIsTheNaiveTree) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 160, s.height = 117, s.spp = 1, s.maxDepth = 10;
  auto naive = makeNaiveEngine({}), embree = makeEmbreeEngine({});
  naive->build(flat);
  embree->build(flat);
  const std::vector<RayRecord> a = naive->tracePixel(s, 80, 58, std::nullopt), b = embree->tracePixel(s, 80, 58, 0u);
  const RayTreeDiff exact = compareRayTrees(a, b, 0.0), near = compareRayTrees(a, b, 1e-4);
  std::cout << "[trace-pixel] pen-glass centre, naive vs embree: " << describeRayTreeDiff(near, a)
            << "; exactly: " << describeRayTreeDiff(exact, a) << "\n";
  EXPECT_TRUE(near.same) << describeRayTreeDiff(near, a) << "\n  " << tracePixelCommand("naive", "pen-glass", s, 80, 58, "a.jsonl")
                         << "\n  " << tracePixelCommand("embree", "pen-glass", s, 80, 58, "b.jsonl");
  EXPECT_EQ(a.size(), 27u);  // measured: a primary through the glass and its 26 descendants
  EXPECT_LT(near.maxMatched, 1e-5);
  const auto refractions = std::count_if(a.begin(), a.end(), [](const RayRecord& r) { return r.kind == RayKind::Refraction; });
  EXPECT_GT(refractions, 0);
}

TEST(EmbreeCostImage, SumsToTheRayTotalsOverTilesAndThreads) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 45, s.height = 33, s.spp = 2, s.maxDepth = 5;  // partial tiles on both edges
  EngineOptions o;
  o.threads = 2;
  auto plain = makeEmbreeEngine(o);
  o.costImage = true;
  auto costed = makeEmbreeEngine(o), naive = makeNaiveEngine(o);
  plain->build(flat), costed->build(flat), naive->build(flat);
  const RenderResult p = plain->render(s, {}), c = costed->render(s, {}), n = naive->render(s, {});
  ASSERT_EQ(c.cost.rays.size(), std::size_t(45 * 33));
  EXPECT_EQ(c.cost.totalRays(), c.rays.total());
  EXPECT_EQ(c.rays, p.rays);
  EXPECT_EQ(c.image.rgb, p.image.rgb);
  std::size_t pixelsDiffering = 0;
  for (std::size_t i = 0; i < c.cost.rays.size(); ++i) pixelsDiffering += c.cost.rays[i] != n.cost.rays[i];
  EXPECT_EQ(pixelsDiffering, 0u) << "pixels whose ray counts differ between Embree and naive";
  for (float t : c.cost.seconds) EXPECT_GE(t, 0.0f);
}

}  // namespace
}  // namespace rtb
