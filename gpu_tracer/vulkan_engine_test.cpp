// The Vulkan engine against the naive engine (the reference semantics): for every built-in scene,
// both paths, the same image within rounding and the same ray counts; plus an analytic check and
// the specialization / counter switches. Runs with VK_LAYER_KHRONOS_validation (RTB_VALIDATION=0
// turns it off) and fails on any validation message. Skips, with the reason, where no Vulkan device
// can trace rays.
#include "gpu_tracer/vulkan_engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>

#include "test/naive_reference.h"
#include "rtb/error.h"
#include "rtb/metrics.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

const bool kValidationOn = [] { return setenv("RTB_VALIDATION", "1", 0) == 0; }();

EngineOptions vulkanOptions(const std::string& mode) {
  EngineOptions o;
  o.mode = mode;
  return o;
}

// One engine per mode for the whole binary (instance + device creation is the slow part on
// lavapipe); null with the reason when the device cannot run that mode. Released in the global
// TearDown: at static destruction the driver and the layers may already be gone.
std::map<std::string, std::pair<std::unique_ptr<Engine>, std::string>>& engineCache() {
  static std::map<std::string, std::pair<std::unique_ptr<Engine>, std::string>> engines;
  return engines;
}
class ReleaseEngines : public testing::Environment {
 public:
  void TearDown() override { engineCache().clear(); }
};
testing::Environment* const kReleaseEngines = testing::AddGlobalTestEnvironment(new ReleaseEngines);

Engine* vulkanEngine(const std::string& mode, std::string& reason) {
  auto& engines = engineCache();
  auto it = engines.find(mode);
  if (it == engines.end()) {
    std::unique_ptr<Engine> e;
    std::string why;
    try {
      e = makeVulkanEngine(vulkanOptions(mode));
    } catch (const Error& err) {
      why = err.what();
    }
    it = engines.emplace(mode, std::make_pair(std::move(e), why)).first;
  }
  reason = it->second.second;
  return it->second.first.get();
}

// The paths this device runs, each with its cached engine; why the others cannot run goes to
// `skipped` ("mode: reason; ") or, without it, to stdout.
std::vector<std::pair<std::string, Engine*>> vulkanPaths(std::string* skipped = nullptr) {
  std::vector<std::pair<std::string, Engine*>> paths;
  for (const std::string mode : {"query", "pipeline"}) {
    std::string reason;
    if (Engine* e = vulkanEngine(mode, reason))
      paths.emplace_back(mode, e);
    else if (skipped)
      *skipped += mode + ": " + reason + "; ";
    else
      std::printf("skipping %s: %s\n", mode.c_str(), reason.c_str());
  }
  return paths;
}

struct Reference {
  Scene scene;
  FlatScene flat;
  RenderSettings settings;
  RenderResult naive;
};

RenderSettings agreementSettings(const Scene& scene) {
  RenderSettings s = scene.settings;
  s.width = 160, s.height = 117, s.spp = 4, s.maxDepth = 10;
  return s;
}

const Reference& reference(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Reference>> cache;
  auto& ref = cache[name];
  if (!ref) {
    ref = std::make_unique<Reference>();
    ref->scene = makeBuiltinScene(name);
    ref->flat = flatten(ref->scene);
    ref->settings = agreementSettings(ref->scene);
    ref->naive = naiveReference(ref->flat, ref->settings, 0.0f, name);
  }
  return *ref;
}

std::string countsText(const RayCounts& r) {
  return "primary " + std::to_string(r.primary) + ", reflection " + std::to_string(r.reflection) + ", refraction " +
         std::to_string(r.refraction) + ", shadow " + std::to_string(r.shadow);
}

// Bounds just beyond what lavapipe measures (the [agreement] lines print it). Differences come
// only from rounding (GPU intersection, division and normalize precision), which moves a handful
// of samples onto the other side of a silhouette, a shadow boundary or total internal reflection:
// each such sample shows in one pixel as up to 1/spp of the brightest path.
struct Bound {
  double minPsnr, maxAbs;
  std::uint64_t maxPixelsOver;  // pixels differing by more than 1/255
};
Bound agreementBound(const std::string& scene) {
  static const std::map<std::string, Bound> bounds = {{"pen-glass", {62.0, 0.15, 4}},
                                                      {"glasses", {70.0, 0.05, 8}},
                                                      {"mirror-box", {140.0, 1e-6, 0}},
                                                      {"still-life", {140.0, 1e-5, 0}}};
  auto it = bounds.find(scene);
  return it == bounds.end() ? Bound{50.0, 0.5, 32} : it->second;
}

// Ray counts agree except where rounding flips a hit or a lambert > 0 test; a few per million.
void expectCountNear(const char* kind, std::uint64_t vulkan, std::uint64_t naive) {
  const std::uint64_t diff = vulkan > naive ? vulkan - naive : naive - vulkan;
  EXPECT_LE(double(diff), std::max(8.0, 5e-5 * double(naive)))
      << kind << " rays: vulkan " << vulkan << ", naive " << naive;
}

// CTest runs every test in its own process, so one test per scene renders its naive reference
// once and checks both paths against it.
class VulkanAgreement : public testing::TestWithParam<std::string> {};

TEST_P(VulkanAgreement, BothPathsMatchNaive) {
  const std::string sceneName = GetParam();
  std::string reasons;
  const auto paths = vulkanPaths(&reasons);
  for (const auto& [mode, engine] : paths) {
    SCOPED_TRACE(mode);
    const Reference& ref = reference(sceneName);
    const std::uint64_t messagesBefore = vulkanValidationMessages();
    engine->build(ref.flat);
    const RenderResult r = engine->render(ref.settings, {});
    ASSERT_EQ(r.image.width, ref.naive.image.width);
    ASSERT_EQ(r.image.height, ref.naive.image.height);
    EXPECT_EQ(r.image.nonFiniteCount(), 0u);
    const ImageDiff d = compareImages(r.image, ref.naive.image);
    std::printf(
        "[agreement] %s %s: PSNR %.2f dB, max abs %.3g at (%u, %u), mean abs %.3g, %llu pixels over 1/255; "
        "naive rays %s; vulkan rays %s; GPU %.1f ms\n",
        sceneName.c_str(), r.engine.c_str(), d.psnr, d.maxAbs, d.maxI, d.maxJ, d.meanAbs,
        static_cast<unsigned long long>(d.pixelsOver), countsText(ref.naive.rays).c_str(), countsText(r.rays).c_str(),
        r.renderSeconds * 1e3);
    std::printf(
        "  worst pixel (%u, %u); trace it in both engines:\n    %s\n    %s\n    rt-compare --rays naive.jsonl "
        "vulkan.jsonl\n",
        d.maxI, d.maxJ, tracePixelCommand("naive", sceneName, ref.settings, d.maxI, d.maxJ, "naive.jsonl").c_str(),
        tracePixelCommand(r.engine, sceneName, ref.settings, d.maxI, d.maxJ, "vulkan.jsonl").c_str());
    const Bound bound = agreementBound(sceneName);
    EXPECT_GE(d.psnr, bound.minPsnr);
    EXPECT_LE(d.maxAbs, bound.maxAbs);
    EXPECT_LE(d.pixelsOver, bound.maxPixelsOver);
    EXPECT_EQ(r.rays.primary, ref.naive.rays.primary);
    expectCountNear("reflection", r.rays.reflection, ref.naive.rays.reflection);
    expectCountNear("refraction", r.rays.refraction, ref.naive.rays.refraction);
    expectCountNear("shadow", r.rays.shadow, ref.naive.rays.shadow);
    EXPECT_EQ(vulkanValidationMessages(), messagesBefore) << "validation-layer messages (see stderr)";
  }
  if (paths.empty()) GTEST_SKIP() << reasons;
}

std::vector<std::string> sceneNames() {
  std::vector<std::string> names;
  for (const auto& b : builtinScenes()) names.push_back(b.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(BuiltinScenes, VulkanAgreement, testing::ValuesIn(sceneNames()), [](const auto& info) {
  std::string n = info.param;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

// The robust (Waechter-Binder) offsets take another code path (hit point from barycentrics,
// geometric normal turned towards the new ray): small render, both paths.
TEST(VulkanEngine, RobustOffsetsMatchNaive) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 64, s.height = 47, s.spp = 1, s.maxDepth = 10, s.offset = OffsetMode::Robust;
  std::optional<RenderResult> naive;
  for (const auto& [mode, engine] : vulkanPaths()) {
    SCOPED_TRACE(mode);
    if (!naive) naive = naiveReference(flat, s);
    const std::uint64_t messagesBefore = vulkanValidationMessages();
    engine->build(flat);
    const RenderResult r = engine->render(s, {});
    const ImageDiff d = compareImages(r.image, naive->image);
    std::printf(
        "[robust] pen-glass %s: PSNR %.2f dB, max abs %.3g, %llu pixels over 1/255; naive rays %s; vulkan rays %s\n",
        r.engine.c_str(), d.psnr, d.maxAbs, static_cast<unsigned long long>(d.pixelsOver),
        countsText(naive->rays).c_str(), countsText(r.rays).c_str());
    std::printf(
        "  worst pixel (%u, %u); trace it in both engines:\n    %s\n    %s\n    rt-compare --rays naive.jsonl "
        "vulkan.jsonl\n",
        d.maxI, d.maxJ, tracePixelCommand("naive", "pen-glass", s, d.maxI, d.maxJ, "naive.jsonl").c_str(),
        tracePixelCommand(r.engine, "pen-glass", s, d.maxI, d.maxJ, "vulkan.jsonl").c_str());
    EXPECT_GE(d.psnr, 120.0);  // with room below lavapipe's figure (the [robust] line prints it)
    EXPECT_LE(d.pixelsOver, 1u);
    EXPECT_EQ(r.rays.primary, naive->rays.primary);
    expectCountNear("reflection", r.rays.reflection, naive->rays.reflection);
    expectCountNear("refraction", r.rays.refraction, naive->rays.refraction);
    expectCountNear("shadow", r.rays.shadow, naive->rays.shadow);
    EXPECT_EQ(vulkanValidationMessages(), messagesBefore);
  }
  if (!naive) GTEST_SKIP() << "no Vulkan device with ray tracing";
}

// A camera that sees nothing: every pixel is exactly the background, one primary ray per sample.
FlatScene emptyView() {
  FlatScene s;
  s.p = {{0, 0, 10}, {1, 0, 10}, {0, 1, 10}};  // behind the camera, which looks down -z
  s.n = {{0, 0, -1}, {0, 0, -1}, {0, 0, -1}};
  s.uv = {{0, 0}, {1, 0}, {0, 1}};
  s.triMesh = {0};
  s.meshFirstTri = {0, 1};
  s.meshMaterial = {0};
  s.materials = {Material{}};
  s.lights = {Light{}};
  s.background = {0.25f, 0.5f, 0.75f};
  return s;
}

TEST(VulkanEngine, BackgroundOnlyIsExact) {
  for (const auto& [mode, engine] : vulkanPaths()) {
    SCOPED_TRACE(mode);
    const std::uint64_t messagesBefore = vulkanValidationMessages();
    const FlatScene scene = emptyView();
    engine->build(scene);
    RenderSettings s;
    s.width = 37, s.height = 23, s.spp = 3, s.maxDepth = 4;
    const RenderResult r = engine->render(s, {});
    for (std::uint32_t j = 0; j < s.height; ++j)
      for (std::uint32_t i = 0; i < s.width; ++i) ASSERT_EQ(r.image.at(i, j), scene.background) << i << ", " << j;
    EXPECT_EQ(r.rays.primary, 37u * 23u * 3u);
    EXPECT_EQ(r.rays.total(), r.rays.primary);
    EXPECT_EQ(vulkanValidationMessages(), messagesBefore);
  }
}

// At the coordinate limit both paths hit exactly the pixels the float naive engine hits: the limit
// (kMaxCoordinate, docs/robustness.md "The coordinate limit") holds in float for every engine. The square is
// a unit one scaled to the limit, so the object-to-world transform is taken there too.
TEST(VulkanEngine, DrawsWhatNaiveDrawsAtTheCoordinateLimit) {
  const float L = kMaxCoordinate;
  Scene sc;
  sc.meshes.resize(1);
  sc.meshes[0].positions = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}};
  sc.meshes[0].indices = {0, 1, 2, 0, 2, 3};
  sc.meshes[0].objectToWorld = glm::mat4(L);
  sc.meshes[0].objectToWorld[3][3] = 1;
  sc.materials.resize(1);
  sc.background = glm::vec3(1);  // no lights: black where hit, white where not
  sc.camera.cameraToWorld[3] = glm::vec4(0, 0, L, 1);
  sc.camera.fovDeg = 60;
  validateScene(sc, "limit");
  const FlatScene flat = flatten(sc);
  ASSERT_EQ(flat.p[0], glm::vec3(-L)) << "the corners are not exactly at the limit";
  RenderSettings st;
  st.width = 16, st.height = 12, st.maxDepth = 0;
  const RenderResult ref = naiveReference(flat, st);
  auto hits = [](const Image& img) {
    std::size_t n = 0;
    for (std::size_t k = 0; k < img.pixelCount(); ++k) n += img.rgb[3 * k] == 0;
    return n;
  };
  ASSERT_GT(hits(ref.image), 0u);
  for (const auto& [mode, engine] : vulkanPaths()) {
    engine->build(flat);
    const RenderResult r = engine->render(st, {});
    EXPECT_EQ(hits(r.image), hits(ref.image)) << mode;
    EXPECT_EQ(r.rays.primary, ref.rays.primary) << mode;
  }
}

// --no-specialize compiles every branch, counters off compiles none of the atomics: neither may
// change a single ray.
TEST(VulkanEngine, SpecializationAndCountersDoNotChangeTheImage) {
  std::string reason;
  if (!vulkanEngine("auto", reason)) GTEST_SKIP() << reason;
  const std::uint64_t messagesBefore = vulkanValidationMessages();
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 64, s.height = 47, s.spp = 2, s.maxDepth = 6;
  EngineOptions plain = vulkanOptions("auto");
  EngineOptions general = plain, uncounted = plain;
  general.specialize = false;
  uncounted.countRays = false;
  auto render = [&](const EngineOptions& o) {
    auto e = makeVulkanEngine(o);
    e->build(flat);
    return e->render(s, {});
  };
  const RenderResult a = render(plain), b = render(general), c = render(uncounted);
  const ImageDiff ab = compareImages(a.image, b.image), ac = compareImages(a.image, c.image);
  EXPECT_LE(ab.maxAbs, 1e-5) << "specialized vs general PSNR " << ab.psnr;
  EXPECT_LE(ac.maxAbs, 1e-5) << "counted vs uncounted PSNR " << ac.psnr;
  EXPECT_EQ(a.rays, b.rays);
  EXPECT_EQ(c.rays.total(), 0u);
  EXPECT_GT(a.rays.refraction, 0u);
  EXPECT_EQ(vulkanValidationMessages(), messagesBefore);
}

// Counting rays is a setting of one engine (one device, one BVH): off, the counters and the
// progress read zero; on again, the render counts what a fresh engine counts, to the pixel.
TEST(VulkanEngine, CountRaysIsASettingOfOneEngine) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 64, s.height = 47, s.spp = 2, s.maxDepth = 6;
  for (const auto& [mode, engine] : vulkanPaths()) {
    SCOPED_TRACE(mode);
    const std::uint64_t messagesBefore = vulkanValidationMessages();
    std::uint64_t progressRays = 0;
    const ProgressFn progress = [&](const RenderProgress& p) {
      progressRays = p.rays;
      return true;
    };
    engine->build(flat);
    engine->setCountRays(false);
    const RenderResult off = engine->render(s, progress);
    EXPECT_EQ(off.rays.total(), 0u);
    EXPECT_EQ(progressRays, 0u);
    engine->setCountRays(true);
    const RenderResult on = engine->render(s, progress);
    EXPECT_EQ(progressRays, on.rays.total());
    auto fresh = makeVulkanEngine(vulkanOptions(mode));
    fresh->build(flat);
    const RenderResult f = fresh->render(s, {});
    EXPECT_GT(f.rays.refraction, 0u);
    EXPECT_EQ(on.rays, f.rays);
    EXPECT_EQ(on.image.rgb, f.image.rgb);
    EXPECT_LE(compareImages(on.image, off.image).maxAbs, 1e-5);
    EXPECT_EQ(vulkanValidationMessages(), messagesBefore);
  }
}

// A build that fails leaves no state of the scene before it: no build statistics, and a render is
// a clear error instead of a CHECK.
TEST(VulkanEngine, AFailedBuildLeavesNothingOfThePreviousScene) {
  for (const auto& [mode, engine] : vulkanPaths()) {
    const FlatScene good = emptyView();
    engine->build(good);
    ASSERT_NE(vulkanBuildStats(*engine), nullptr);
    const FlatScene none;
    EXPECT_THROW(engine->build(none), Error);
    EXPECT_EQ(vulkanBuildStats(*engine), nullptr) << "statistics of the scene before";
    RenderSettings s;
    s.width = 4, s.height = 3;
    try {
      engine->render(s, {});
      ADD_FAILURE() << mode << ": rendered without a built scene";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("build"), std::string::npos) << e.what();
    }
  }
}

// buildSeconds covers the whole build() (buffer uploads included), and the render's own timings lie
// within its wall time (Engine::render's timer of the call): the same meaning as in the CPU engines.
TEST(VulkanEngine, BuildSecondsIncludeUploadsAndWallSecondsTheRenderCallOnly) {
  for (const auto& [mode, engine] : vulkanPaths()) {
    const FlatScene flat = flatten(makeBuiltinScene("pen-glass"));
    engine->build(flat);
    const VulkanBuildStats* b = vulkanBuildStats(*engine);
    ASSERT_NE(b, nullptr);
    RenderSettings s;
    s.width = 8, s.height = 6, s.maxDepth = 2;
    engine->render(s, {});  // pipelines compiled
    const RenderResult r = engine->render(s, {});
    EXPECT_GE(r.buildSeconds * 1e3, b->uploadMs + b->blasMs + b->compactMs + b->tlasMs) << mode;
    EXPECT_GT(b->uploadMs, 0.0);
    EXPECT_GE(r.wallSeconds, r.renderSeconds) << mode;
  }
}

// The contract's hits are t in (0, tMax), as the CPU intersectors test; Vulkan accepts t >= tMin.
// The camera sits in the plane of a lit red quad that casts no shadow, 5 units before a grey one.
// The centre ray of a 3x3 image is exactly (0, 0, -1), so its hit with the red quad is at exactly
// t = 0: accepted (red) with tMin = 0 where a driver tests t >= tMin, rejected (grey) as on the CPU.
// Only the centre pixel is compared: lavapipe computes the other rays' t a little above 0 and sees
// the red quad there, which the CPU's exact t = 0 rejects (arithmetic, not tMin; lavapipe also
// rejects an exact t = 0 with tMin = 0, so this test guards other drivers).
TEST(VulkanEngine, ARayStartingOnATriangleDoesNotHitItAtTZero) {
  FlatScene s;
  const glm::vec3 q[4] = {{-10, -7, 0}, {13, -7, 0}, {13, 9, 0}, {-10, 9, 0}};
  const int tris[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (float z : {0.0f, -5.0f})
    for (const auto& t : tris) {
      for (int k = 0; k < 3; ++k) {
        s.p.push_back(q[t[k]] + glm::vec3(0, 0, z));
        s.n.push_back({0, 0, 1});
        s.uv.push_back({0, 0});
      }
      s.triMesh.push_back(z == 0 ? 0 : 1);
    }
  s.meshFirstTri = {0, 2, 4};
  s.meshMaterial = {0, 1};
  Material red, grey;
  red.albedo = {1, 0, 0};
  red.castsShadow = false;
  grey.albedo = {0.5f, 0.5f, 0.5f};
  s.materials = {red, grey};
  Light l;
  l.direction = {0, 0, -1};
  s.lights = {l};
  s.background = {0.25f, 0.5f, 0.75f};
  RenderSettings st;
  st.width = 3, st.height = 3, st.maxDepth = 1, st.bias = 0;
  for (const auto& [mode, engine] : vulkanPaths()) {
    engine->build(s);
    const glm::vec3 c = engine->render(st, {}).image.at(1, 1);
    EXPECT_EQ(c, glm::vec3(0.5f)) << mode << ": " << c.r << " " << c.g << " " << c.b << " (red: hit at t = 0)";
  }
}

TEST(VulkanEngine, BadModeIsAUserError) {
  std::string reason;
  if (!vulkanEngine("auto", reason)) GTEST_SKIP() << reason;
  EXPECT_THROW(makeVulkanEngine(vulkanOptions("warp")), Error);
  EXPECT_THROW(
      {
        EngineOptions o = vulkanOptions("auto");
        o.device = 99;
        makeVulkanEngine(o);
      },
      Error);
}

}  // namespace
}  // namespace rtb
