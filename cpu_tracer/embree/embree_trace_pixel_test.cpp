// --trace-pixel and --cost-image on the Embree engine against the naive engine: the same ray tree
// for the centre pixel of pen-glass, and a cost image over tiles and threads that adds up.
#include <gtest/gtest.h>

#include <iostream>
#include <type_traits>

#include "embree/embree_engine.h"
#include "naive/naive_engine.h"
#include "naive/naive_intersector.h"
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
  EXPECT_TRUE(near.same) << describeRayTreeDiff(near, a) << "\n  "
                         << tracePixelCommand("naive", "pen-glass", s, 80, 58, "a.jsonl") << "\n  "
                         << tracePixelCommand("embree", "pen-glass", s, 80, 58, "b.jsonl");
  EXPECT_EQ(a.size(), 27u);  // measured: a primary through the glass and its 26 descendants
  EXPECT_LT(near.maxMatched, 1e-5);
  const auto refractions =
      std::count_if(a.begin(), a.end(), [](const RayRecord& r) { return r.kind == RayKind::Refraction; });
  EXPECT_GT(refractions, 0);
}

// The one stray ray between the engines in the agreement test's render (160x117, 4 spp, depth 10:
// naive 2,151,214 rays, Embree 2,151,215), found where their cost images differ: pixel (58, 34),
// sample 2, ray 3, a refraction leaving the glass. Embree's hits backdrop triangle 1367 at t = 8.9955,
// 1.5e-6 (in barycentrics) inside the edge it shares with 1430, and sends a shadow ray; the naive
// engine's ray (1.3e-6 apart in direction, from rounding upstream) meets that edge 4.4e-7 inside
// 1367 in double, but float Moeller-Trumbore puts it outside both triangles (1 - u - v = -7.4e-8 on
// 1367, v = -3.9e-7 on 1430): it slips through the crack. The watertight test hits 1367.
TEST(EmbreeTracePixel, TheStrayRayOfPenGlassSlipsBetweenTwoBackdropTrianglesInMoellerTrumbore) {
  const Scene sc = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(sc);
  RenderSettings s = sc.settings;
  s.width = 160, s.height = 117, s.spp = 4, s.maxDepth = 10;
  auto naive = makeNaiveEngine({}), embree = makeEmbreeEngine({});
  naive->build(flat), embree->build(flat);
  const std::vector<RayRecord> a = naive->tracePixel(s, 58, 34, 2u), b = embree->tracePixel(s, 58, 34, 2u);
  const RayTreeDiff d = compareRayTrees(a, b, 1e-4);
  ASSERT_FALSE(d.same);
  EXPECT_EQ(d.ray, 3u);
  EXPECT_EQ(d.field, "triangle");
  EXPECT_EQ(a[3].kind, RayKind::Refraction);
  EXPECT_FALSE(a[3].triangle);
  ASSERT_EQ(b[3].triangle, std::optional<std::uint32_t>(1367));
  EXPECT_NEAR(*b[3].t, 8.99555, 1e-4);
  EXPECT_NEAR(1.0 - b[3].b1 - b[3].b2, 1.5e-6, 1e-7);  // by the edge p1-p2

  using MT = NaiveIntersector<float, false>;
  using MTd = NaiveIntersector<double, false>;
  using WT = NaiveIntersector<float, true>;
  auto hits = [&](auto tag, std::uint32_t tri, const RayRecord& r) {
    using I = typename decltype(tag)::type;
    using V = typename I::vec3r;
    const V p0(flat.p[3 * tri]), p1(flat.p[3 * tri + 1]), p2(flat.p[3 * tri + 2]), o(r.origin), dir(r.direction);
    typename V::value_type t, u, v;
    if constexpr (std::is_same_v<I, WT>)
      return I::hitWatertight(p0, p1, p2, o, I::shearFor(dir), 1e30f, t, u, v);
    else
      return I::hitTriangle(p0, p1 - p0, p2 - p0, o, dir, 1e30, t, u, v);
  };
  EXPECT_FALSE(hits(std::type_identity<MT>{}, 1367, a[3]));  // the crack between the two
  EXPECT_FALSE(hits(std::type_identity<MT>{}, 1430, a[3]));
  EXPECT_TRUE(hits(std::type_identity<MTd>{}, 1367, a[3]));  // in exact-enough arithmetic the ray is inside 1367
  EXPECT_TRUE(hits(std::type_identity<WT>{}, 1367, a[3]));   // and the watertight test finds it in float
  EXPECT_TRUE(hits(std::type_identity<MT>{}, 1367, b[3]));   // Embree's ray is far enough inside for either test
  EXPECT_EQ(std::count_if(b.begin(), b.end(), [](const RayRecord& r) { return r.kind == RayKind::Shadow; }),
            std::count_if(a.begin(), a.end(), [](const RayRecord& r) { return r.kind == RayKind::Shadow; }) + 1);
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
