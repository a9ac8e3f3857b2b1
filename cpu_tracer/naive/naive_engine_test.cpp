#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "test/engine_test_helpers.h"
#include "integrator.h"
#include "naive/naive_engine.h"
#include "test/naive_reference.h"
#include "rtb/metrics.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

RenderResult renderNaive(const std::string& scene, RenderSettings st, bool dbl = false) {
  EngineOptions o;
  o.doublePrecision = dbl;
  return renderWith(*makeNaiveEngine(o), flatten(loadScene(scene)), st);
}

RenderSettings small(std::uint32_t depth, std::uint32_t spp = 1) {
  RenderSettings st;
  st.width = 80, st.height = 58, st.spp = spp, st.maxDepth = depth;
  return st;
}

// The same in every engine (test/engine_test_helpers.h).
TEST(NaiveEngine, WallSecondsCoverTheRenderCallAndNotTheBuild) {
  expectWallSecondsCoverTheRenderCallAndNotTheBuild(*makeNaiveEngine({}), flatten(loadScene("pen-glass:tess=2")));
}

TEST(NaiveEngine, DepthZeroTracesPrimaryAndShadowRaysOnly) {
  const RenderResult r = renderNaive("pen-glass", small(0, 2));
  EXPECT_EQ(r.rays.primary, 80u * 58u * 2u);
  EXPECT_EQ(r.rays.reflection, 0u);
  EXPECT_EQ(r.rays.refraction, 0u);
  EXPECT_GT(r.rays.shadow, 0u);
  EXPECT_LE(r.rays.shadow, r.rays.primary);
  EXPECT_EQ(r.image.nonFiniteCount(), 0u);
}

TEST(NaiveEngine, PenGlassRendersFiniteWithSecondaryRays) {
  const RenderResult r = renderNaive("pen-glass", small(10));
  EXPECT_EQ(r.image.nonFiniteCount(), 0u);
  EXPECT_GT(r.rays.refraction, 0u);
  EXPECT_GT(r.rays.reflection, 0u);
  EXPECT_EQ(r.engine, "naive");
  // The image is not flat: glass, pen, stripes and background all appear.
  double lo = 1e9, hi = -1e9;
  for (float v : r.image.rgb) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
  EXPECT_LT(lo, 0.05);
  EXPECT_GT(hi, 0.5);
}

TEST(NaiveEngine, MirrorBoxRayCountIsAnalytic) {
  for (std::uint32_t depth : {1u, 4u}) {
    RenderSettings st = small(depth);
    st.width = 40, st.height = 30;
    const RenderResult r = renderNaive("mirror-box", st);
    const std::uint64_t primary = 40u * 30u;
    EXPECT_EQ(r.rays.primary, primary);
    EXPECT_EQ(r.rays.shadow, 0u);  // no lights
    // Every ray stays inside the closed box; a ray that slips through an edge of two walls
    // would end early, so allow at most one in a thousand.
    EXPECT_LE(r.rays.reflection, primary * depth);
    EXPECT_GE(double(r.rays.reflection), 0.999 * double(primary * depth));
  }
}

TEST(NaiveEngine, StillLifeHasNoSecondaryRays) {
  const RenderResult r = renderNaive("still-life", small(10));
  EXPECT_EQ(r.rays.reflection + r.rays.refraction, 0u);
  EXPECT_GT(r.rays.shadow, r.rays.primary);  // two lights
}

// Float and double differ only in arithmetic (same float vertex data, same samples). Rounding
// flips a few refraction paths near silhouettes and critical angles, so they agree closely but not
// exactly. Measured at 80x58, 1 spp, depth 10: PSNR 88.7 dB, max abs 0.0025, no pixel over 1/255.
// The bound below leaves room for other compilers' rounding, not for a broken engine.
TEST(NaiveEngine, FloatAndDoubleAgreeClosely) {
  const RenderResult f = renderNaive("pen-glass", small(10));
  const RenderResult d = renderNaive("pen-glass", small(10), true);
  EXPECT_EQ(d.engine, "naive-double");
  const ImageDiff diff = compareImages(f.image, d.image);
  std::printf("float vs double: PSNR %.2f dB, RMSE %.3g, max %.3g, pixels over 1/255: %llu of %zu\n", diff.psnr,
              diff.rmse, diff.maxAbs, (unsigned long long)diff.pixelsOver, f.image.pixelCount());
  std::printf("rays float %llu, double %llu\n", (unsigned long long)f.rays.total(), (unsigned long long)d.rays.total());
  EXPECT_GT(diff.psnr, 70.0);
  EXPECT_LE(double(diff.pixelsOver), 0.002 * double(f.image.pixelCount()));
  EXPECT_EQ(f.rays.primary, d.rays.primary);
  EXPECT_NEAR(double(f.rays.total()), double(d.rays.total()), 0.01 * double(d.rays.total()));
}

// CPU template specialization: each built-in scene gets the smallest integrator variant covering
// its features, and that variant renders exactly what the full one renders.
TEST(NaiveEngine, SpecializedIntegratorVariantsRenderExactlyTheFullOne) {
  EXPECT_EQ(featureVariant(analyzeScene(makeBuiltinScene("still-life")), true), features::kDiffuseOnly);
  EXPECT_EQ(featureVariant(analyzeScene(makeBuiltinScene("mirror-box")), true), features::kNoDielectric);
  // pen-glass has no metal: the variant without the conductor, not the full one.
  EXPECT_EQ(featureVariant(analyzeScene(makeBuiltinScene("pen-glass")), true),
            features::kMirror | features::kDielectric);
  EXPECT_EQ(featureVariant(analyzeScene(makeBuiltinScene("metal")), true), features::kAll);
  EXPECT_EQ(featureVariant(analyzeScene(makeBuiltinScene("still-life")), false), features::kAll);
  for (const auto& b : builtinScenes()) {
    SCOPED_TRACE(b.name);
    const FlatScene flat = flatten(loadScene(b.name));
    const unsigned need = sceneFeatureBits(analyzeScene(flat));
    EXPECT_EQ(need & ~featureVariant(analyzeScene(flat), true), 0u);  // the variant covers the scene
    RenderResult r[2];
    for (int spec = 0; spec < 2; ++spec) {
      EngineOptions o;
      o.specialize = spec == 1;
      // Depth 4 reaches every material branch; deeper only multiplies the glass trees.
      RenderSettings st = small(4, 2);
      st.width = 32, st.height = 24;
      r[spec] = renderWith(*makeNaiveEngine(o), flat, st);
    }
    EXPECT_EQ(r[0].image.rgb, r[1].image.rgb);
    EXPECT_EQ(r[0].rays.total(), r[1].rays.total());
    EXPECT_EQ(r[0].rays.shadow, r[1].rays.shadow);
  }
}

// The multi-threaded, disk-cached reference other engines' tests compare against is the naive
// engine's output bit for bit, fresh and from the cache.
TEST(NaiveReference, EqualsTheNaiveEngineExactly) {
  RenderSettings st = small(10, 2);
  st.width = 40, st.height = 30;
  const RenderResult e = renderNaive("glasses", st);
  const FlatScene flat = flatten(loadScene("glasses"));
  const RenderResult fresh = naiveReference(flat, st);
  EXPECT_EQ(fresh.image.rgb, e.image.rgb);
  EXPECT_EQ(fresh.rays, e.rays);
  const auto dir = std::filesystem::temp_directory_path() / ("rtb_refcache_" + std::to_string(::getpid()));
  ::setenv("RTB_TEST_CACHE", dir.c_str(), 1);
  const RenderResult first = naiveReference(flat, st, 0.0f, "glasses");
  const RenderResult cached = naiveReference(flat, st, 0.0f, "glasses");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 2);
  EXPECT_EQ(cached.image.rgb, e.image.rgb);
  EXPECT_EQ(cached.rays, e.rays);
  st.maxDepth = 3;  // other settings: another entry
  EXPECT_NE(naiveReference(flat, st, 0.0f, "glasses").rays, e.rays);
  std::filesystem::remove_all(dir);
}

TEST(NaiveEngine, RobustOffsetRendersTheSameScene) {
  RenderSettings st = small(10);
  const RenderResult b = renderNaive("pen-glass", st);
  st.offset = OffsetMode::Robust;
  const RenderResult r = renderNaive("pen-glass", st);
  EXPECT_EQ(r.image.nonFiniteCount(), 0u);
  EXPECT_GT(compareImages(b.image, r.image).psnr, 30.0);
}

}  // namespace
}  // namespace rtb
