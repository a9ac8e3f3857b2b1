// The Embree engine against the naive engine (the same integrator over brute-force intersection):
// the same rays, so the same ray counts and images equal to within float rounding of the two
// triangle tests. Renders are small so the whole binary runs in seconds on 2 cores.
#include "embree/embree_engine.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "embree/embree_device.h"
#include "embree/embree_intersector.h"
#include "test/engine_test_helpers.h"
#include "naive/naive_engine.h"
#include "test/naive_reference.h"
#include "rtb/error.h"
#include "rtb/metrics.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

struct Rendered {
  RenderResult embree, naive;
  ImageDiff diff;
};

RenderSettings settingsFor(const Scene& scene, std::uint32_t w, std::uint32_t h, std::uint32_t spp, std::uint32_t depth,
                           OffsetMode offset = OffsetMode::Bias) {
  RenderSettings s = scene.settings;
  s.width = w, s.height = h, s.spp = spp, s.maxDepth = depth, s.offset = offset;
  return s;
}

Rendered renderBoth(const std::string& spec, const RenderSettings& s, const EngineOptions& eo = {}) {
  const Scene scene = makeBuiltinScene(spec);
  const FlatScene flat = flatten(scene);
  Rendered r;
  r.embree = renderWith(*makeEmbreeEngine(eo), flat, s);
  r.naive = naiveReference(flat, s, eo.minWeight, spec);  // test/naive_reference.h: cached
  r.diff = compareImages(r.embree.image, r.naive.image);
  std::cout << spec << " " << s.width << "x" << s.height << " spp " << s.spp << " depth " << s.maxDepth
            << (s.offset == OffsetMode::Robust ? " robust" : " bias")
            << (eo.minWeight > 0 ? " min-weight " + std::to_string(eo.minWeight) : "") << ": PSNR " << r.diff.psnr
            << " dB, max abs " << r.diff.maxAbs << ", pixels over 1/255 " << r.diff.pixelsOver
            << "; rays embree/naive primary " << r.embree.rays.primary << "/" << r.naive.rays.primary << " reflection "
            << r.embree.rays.reflection << "/" << r.naive.rays.reflection << " refraction " << r.embree.rays.refraction
            << "/" << r.naive.rays.refraction << " shadow " << r.embree.rays.shadow << "/" << r.naive.rays.shadow
            << "\n"
            << "  worst pixel (" << r.diff.maxI << ", " << r.diff.maxJ << "); trace it in both engines:\n    "
            << tracePixelCommand("naive", spec, s, r.diff.maxI, r.diff.maxJ, "naive.jsonl", eo.minWeight) << "\n    "
            << tracePixelCommand("embree", spec, s, r.diff.maxI, r.diff.maxJ, "embree.jsonl", eo.minWeight)
            << "\n    rt-compare --rays naive.jsonl embree.jsonl\n";
  return r;
}

std::int64_t diffCount(std::uint64_t a, std::uint64_t b) { return std::int64_t(a) - std::int64_t(b); }

// Ray counts equal, or differing by at most `slack` rays of each kind (a ray that grazes an edge
// or a silhouette can hit in one engine and miss in the other, changing its subtree).
void expectCountsNear(const RayCounts& a, const RayCounts& b, std::int64_t slack) {
  EXPECT_EQ(a.primary, b.primary);
  EXPECT_LE(std::abs(diffCount(a.reflection, b.reflection)), slack);
  EXPECT_LE(std::abs(diffCount(a.refraction, b.refraction)), slack);
  EXPECT_LE(std::abs(diffCount(a.shadow, b.shadow)), slack);
}

// The same in every engine (test/engine_test_helpers.h).
TEST(EmbreeEngine, WallSecondsCoverTheRenderCallAndNotTheBuild) {
  expectWallSecondsCoverTheRenderCallAndNotTheBuild(*makeEmbreeEngine({}), flatten(loadScene("pen-glass:tess=2")));
}

// Measured: PSNR 65.0 dB; ray counts equal except one shadow ray (335297 vs 335296): a refracted
// ray leaving the glass crosses a shared edge of the backdrop's bend 1.5e-6 (in barycentrics) from
// the edge; Moeller-Trumbore is not watertight and the naive engine's ray slips through between the
// two triangles, Embree's hits, and its hit point then sends a shadow ray. That one pixel is also
// the only one over 1/255 (max abs 0.10).
TEST(EmbreeEngine, PenGlassMatchesNaive) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const Rendered r = renderBoth("pen-glass", settingsFor(scene, 160, 117, 4, 10));
  EXPECT_EQ(r.embree.image.nonFiniteCount(), 0u);
  EXPECT_EQ(r.naive.image.nonFiniteCount(), 0u);
  EXPECT_GT(r.diff.psnr, 60.0);
  EXPECT_LE(r.diff.pixelsOver, 10u);
  expectCountsNear(r.embree.rays, r.naive.rays, 10);
  EXPECT_GT(r.embree.rays.refraction, 0u);
  EXPECT_GT(r.embree.rays.shadow, 0u);
}

// Depth 32 on pen-glass without a weight cutoff is ~10^9 rays even at 80x58 (both dielectric
// branches at every glass hit): it runs with min-weight 1e-4, which both engines apply alike.
// mirror-box below runs depth 32 without a cutoff. Measured PSNR: 153.6, 144.1 and 86.1 dB; ray
// counts equal.
TEST(EmbreeEngine, DepthsMatchNaive) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const struct {
    std::uint32_t depth;
    double psnr;
  } cases[] = {{0, 130.0}, {1, 125.0}, {32, 75.0}};
  for (const auto& c : cases) {
    EngineOptions eo;
    if (c.depth == 32) eo.minWeight = 1e-4f;
    const Rendered r = renderBoth("pen-glass", settingsFor(scene, 80, 58, 1, c.depth), eo);
    EXPECT_EQ(r.embree.image.nonFiniteCount(), 0u) << "depth " << c.depth;
    EXPECT_GT(r.diff.psnr, c.psnr) << "depth " << c.depth;
    expectCountsNear(r.embree.rays, r.naive.rays, 5);
    if (c.depth == 0) {
      EXPECT_EQ(r.embree.rays.reflection + r.embree.rays.refraction, 0u);
    }
  }
}

TEST(EmbreeEngine, MirrorBoxCountsExact) {
  const Scene scene = makeBuiltinScene("mirror-box");
  for (std::uint32_t depth : {10u, 32u}) {
    const RenderSettings s = settingsFor(scene, 64, 48, 2, depth);
    const Rendered r = renderBoth("mirror-box", s);
    const std::uint64_t primary = std::uint64_t(s.width) * s.height * s.spp;
    EXPECT_EQ(r.embree.rays.primary, primary);
    EXPECT_EQ(r.embree.rays.reflection, primary * s.maxDepth);
    EXPECT_EQ(r.embree.rays, r.naive.rays);
    EXPECT_EQ(r.embree.image.nonFiniteCount(), 0u);
    EXPECT_GT(r.diff.psnr, 100.0);  // measured: identical images (PSNR inf)
  }
}

// Robust (ULP) offsets in the integrator and RTC_SCENE_FLAG_ROBUST in the build. Measured: PSNR
// 139 dB, ray counts equal.
TEST(EmbreeEngine, RobustOffsetsMatchNaive) {
  const Scene scene = makeBuiltinScene("pen-glass");
  EngineOptions robustBuild;
  robustBuild.robustBuild = true;
  const Rendered r = renderBoth("pen-glass", settingsFor(scene, 80, 58, 1, 10, OffsetMode::Robust), robustBuild);
  EXPECT_EQ(r.embree.image.nonFiniteCount(), 0u);
  EXPECT_GT(r.diff.psnr, 110.0);
  expectCountsNear(r.embree.rays, r.naive.rays, 5);
}

// Measured PSNR 98 to 147 dB (mirror-box: identical), ray counts equal.
TEST(EmbreeEngine, EveryBuiltinSceneMatchesNaive) {
  for (const BuiltinSceneInfo& info : builtinScenes()) {
    const Scene scene = makeBuiltinScene(info.name);
    const Rendered r = renderBoth(info.name, settingsFor(scene, 48, 36, 1, 8));
    EXPECT_EQ(r.embree.image.nonFiniteCount(), 0u) << info.name;
    EXPECT_GT(r.embree.rays.total(), 0u) << info.name;
    EXPECT_GT(r.diff.psnr, 85.0) << info.name;
    expectCountsNear(r.embree.rays, r.naive.rays, 5);
  }
}

// Same image bits and ray counts whatever the thread count, tile size and shadow-query mode.
TEST(EmbreeEngine, DeterministicAcrossThreadsTilesAndShadowModes) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  const RenderSettings s = settingsFor(scene, 120, 88, 2, 10);
  EngineOptions one, two;
  one.threads = 1, two.threads = 2;
  const RenderResult a = renderWith(*makeEmbreeEngine(one), flat, s);
  const RenderResult b = renderWith(*makeEmbreeEngine(two), flat, s);
  EmbreeConfig oddTiles;
  oddTiles.tileSize = 7;
  const RenderResult c = renderWith(*makeEmbreeEngine(two, oddTiles), flat, s);
  EmbreeConfig masks, scenes;
  masks.shadowMode = EmbreeShadowMode::Masks, scenes.shadowMode = EmbreeShadowMode::Scene;
  const RenderResult d = renderWith(*makeEmbreeEngine(two, masks), flat, s);
  const RenderResult e = renderWith(*makeEmbreeEngine(two, scenes), flat, s);
  EXPECT_EQ(a.threads, 1u);
  EXPECT_EQ(b.threads, 2u);
  for (const RenderResult* x : {&b, &c, &d, &e}) {
    EXPECT_EQ(x->rays, a.rays);
    ASSERT_EQ(x->image.rgb.size(), a.image.rgb.size());
    EXPECT_EQ(std::memcmp(x->image.rgb.data(), a.image.rgb.data(), a.image.rgb.size() * sizeof(float)), 0);
  }
}

TEST(EmbreeEngine, SpecializedIntegratorVariantsRenderExactlyTheFullOne) {
  for (const auto& b : builtinScenes()) {
    SCOPED_TRACE(b.name);
    const Scene scene = makeBuiltinScene(b.name);
    const FlatScene flat = flatten(scene);
    RenderResult r[2];
    for (int spec = 0; spec < 2; ++spec) {
      EngineOptions o;
      o.specialize = spec == 1;
      r[spec] = renderWith(*makeEmbreeEngine(o), flat, settingsFor(scene, 80, 58, 2, 10));
    }
    EXPECT_EQ(r[0].image.rgb, r[1].image.rgb);
    EXPECT_EQ(r[0].rays.total(), r[1].rays.total());
  }
}

TEST(EmbreeEngine, ReportsBvhSize) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  const RenderResult r = renderWith(*makeEmbreeEngine(EngineOptions{}), flat, settingsFor(scene, 16, 12, 1, 2));
  double perTri = -1;
  for (const auto& [key, value] : r.extra)
    if (key == "bvh_bytes_per_triangle") perTri = value;
  std::cout << "pen-glass " << flat.triangleCount() << " triangles: BVH " << perTri << " bytes/triangle\n";
  EXPECT_GT(perTri, 10.0);
  EXPECT_LT(perTri, 400.0);
  EXPECT_GT(r.buildSeconds, 0.0);
}

TEST(EmbreeEngine, RefusesSceneTooLargeBeforeBuilding) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  EmbreeConfig tiny;
  tiny.memoryLimitBytes = 1 << 20;
  auto engine = makeEmbreeEngine(EngineOptions{}, tiny);
  try {
    engine->build(flat);
    FAIL() << "expected rtb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene too large"), std::string::npos) << e.what();
  }
}

// Past the estimate, Embree's own allocations are capped by the memory monitor: the build fails
// with a clear error rather than an abort.
TEST(EmbreeEngine, MemoryMonitorStopsBuild) {
  const FlatScene flat = flatten(makeBuiltinScene("pen-glass"));
  EmbreeDevice device(64 << 10);
  try {
    EmbreeIntersector isect(device, flat, EmbreeBuildOptions{});
    FAIL() << "expected rtb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("RTC_ERROR_OUT_OF_MEMORY"), std::string::npos) << e.what();
  }
}

// docs/robustness.md: a camera beyond the coordinate limit is one error line from rt-embree,
// not Embree's ray-validity assertion killing the process (and with it a whole rtbench sweep).
TEST(RtEmbree, FarCameraIsAnErrorNotAnAbort) {
  const std::string d = std::filesystem::temp_directory_path() / ("rtb_embree_far_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  std::ofstream(d + "/quad.geo") << "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1";
  std::ofstream(d + "/far.json") << R"({"camera": {"eye": [0.5, 0.5, 2e18], "target": [0.5, 0.5, 0]}, "materials": )"
                                    R"({"m": {}}, "meshes": [{"file": "quad.geo", "material": "m"}]})";
  const std::string cmd = std::string(RTB_EMBREE_BIN) + " --quiet --width 8 --height 6 --scene " + d +
                          "/far.json --out " + d + "/o.pfm 2>" + d + "/err";
  const int status = std::system(cmd.c_str());
  std::ifstream f(d + "/err");
  const std::string err((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(WIFEXITED(status)) << "killed by a signal: " << err;
  EXPECT_EQ(WEXITSTATUS(status), 1) << err;
  EXPECT_NE(err.find("camera position is beyond +-1e12"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(std::filesystem::exists(d + "/o.pfm"));
  std::filesystem::remove_all(d);
}

// At the coordinate limit Embree and the float naive engine draw the same pixels (kMaxCoordinate
// holds in float for every engine).
TEST(EmbreeEngine, DrawsWhatNaiveDrawsAtTheCoordinateLimit) {
  const Scene s = squareAtScale(kMaxCoordinate);
  validateScene(s, "limit");
  const FlatScene flat = flatten(s);
  RenderSettings st;
  st.width = 16, st.height = 12, st.maxDepth = 0;
  auto embree = makeEmbreeEngine({});
  auto naive = makeNaiveEngine({});
  const RenderResult a = renderWith(*embree, flat, st), b = renderWith(*naive, flat, st);
  const std::size_t litA = squarePixels(a.image), litB = squarePixels(b.image);
  EXPECT_GT(litB, 0u);
  EXPECT_EQ(litA, litB);
  EXPECT_EQ(a.rays, b.rays);
}

TEST(EmbreeEngine, RefusesDoublePrecision) {
  EngineOptions o;
  o.doublePrecision = true;
  EXPECT_THROW(makeEmbreeEngine(o), Error);
}

}  // namespace
}  // namespace rtb
