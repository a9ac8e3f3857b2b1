#include "rtbench_sweep.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <cmath>
#include <sstream>

#include <unistd.h>

#include "rtb/error.h"
#include "rtb/image.h"
#include "rtb/scene_loaders.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;

EngineResolver testResolver() {
  EngineResolver r;
  r.expand = [](const std::string& spec) {
    if (spec == "all") return std::vector<std::string>{"naive", "embree"};
    return std::vector<std::string>{spec};
  };
  r.normalizeThreads = [](const std::string& e, std::uint32_t t) { return e == "naive" ? 1u : t; };
  return r;
}

TEST(Sweep, DefaultsCoverTheDepthAndSppGrid) {
  const Sweep s;
  EXPECT_EQ(s.depths, (std::vector<std::uint32_t>{0, 1, 2, 3, 5, 10, 16, 32}));
  EXPECT_EQ(s.spp, (std::vector<std::uint32_t>{1, 4, 16, 64}));
  EXPECT_EQ(s.scenes, std::vector<std::string>{"pen-glass"});
  EXPECT_EQ(expandSweeps({s}, testResolver()).size(), 2u * 8 * 4);
}

TEST(Sweep, ExpansionPutsNaiveFirstAndCollapsesThreads) {
  Sweep s;
  s.engines = {"embree", "naive"};
  s.threads = {1, 2};
  s.depths = {0, 1};
  s.spp = {1};
  const auto points = expandSweeps({s}, testResolver());
  // naive: threads collapse to 1 -> 2 points; embree: 2 threads x 2 depths.
  ASSERT_EQ(points.size(), 6u);
  EXPECT_EQ(points[0].engine, "naive");
  EXPECT_EQ(points[1].engine, "naive");
  EXPECT_EQ(points[2].engine, "embree");
  EXPECT_EQ(points[0].threads, 1u);
}

TEST(Sweep, DuplicatesAcrossSweepsAppearOnce) {
  Sweep a, b;
  a.engines = b.engines = {"naive"};
  a.depths = {0, 1};
  b.depths = {1, 2};
  a.spp = b.spp = {1};
  EXPECT_EQ(expandSweeps({a, b}, testResolver()).size(), 3u);
}

// Google Benchmark names of two engines at the same settings differ only in the engine (so that
// compare.py's filters mode pairs them); a thread count that changes the run stays in the name.
TEST(Sweep, BenchmarkNamesOfEnginesDifferOnlyInTheEngine) {
  SweepPoint naive;
  naive.scene = "pen-glass", naive.engine = "naive", naive.width = 8, naive.height = 6, naive.threads = 1;
  naive.threadsMatter = false;
  SweepPoint embree = naive;
  embree.engine = "embree", embree.threads = 0, embree.threadsMatter = true;
  EXPECT_EQ(naive.benchmarkName(), "pen-glass/naive/8x6/spp:1/depth:0/bias");
  EXPECT_EQ(embree.benchmarkName(), "pen-glass/embree/8x6/spp:1/depth:0/bias");
  embree.threads = 2;
  EXPECT_EQ(embree.benchmarkName(), "pen-glass/embree/8x6/spp:1/depth:0/bias/threads:2");
}

TEST(Sweep, UnknownScenesAreRefusedWithTheClosestName) {
  Sweep s;
  s.scenes = {"pen-glass", "pen-glas"};
  try {
    checkSceneSpecs({s});
    FAIL() << "pen-glas accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene 'pen-glas': no built-in scene of that name ("), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("did you mean 'pen-glass'?"), std::string::npos) << e.what();
  }
  s.scenes = {"pen-glass:tess=2"};
  EXPECT_NO_THROW(checkSceneSpecs({s}));
}

TEST(Sweep, KeyNamesEverySetting) {
  SweepPoint p;
  p.scene = "pen-glass:tess=2", p.engine = "embree", p.width = 32, p.height = 24, p.spp = 4, p.maxDepth = 5;
  p.threads = 2;
  p.machine = "box";
  EXPECT_EQ(
      p.settingsKey(),
      "scene=pen-glass:tess=2;engine=embree;size=32x24;spp=4;depth=5;offset=bias;threads=2;bias=0.00100000005;seed=0");
  EXPECT_EQ(p.key(), p.settingsKey() + ";reference=none;machine=box");
  EXPECT_EQ(settingsKeyOf(p.key()), p.settingsKey());
  EXPECT_EQ(referencePartOf(p.key()), "none");
  // The reference settings and the machine change the row, so they are in the key.
  SweepPoint r = p;
  Sweep sw;
  r.reference = referenceSettings(sw, 32, 24);
  EXPECT_NE(r.key(), p.key());
  EXPECT_EQ(referencePartOf(r.key()),
            "spp:256,depth:32,offset:bias,min_weight:0,seed:" + std::to_string(referenceSeed(0)));
  SweepPoint m = r;
  m.machine = "other";
  EXPECT_NE(m.key(), r.key());
  EXPECT_EQ(settingsKeyOf(m.key()), settingsKeyOf(r.key()));
  EXPECT_EQ(p.benchmarkName(), "pen-glass:tess=2/embree/32x24/spp:4/depth:5/bias/threads:2");
  SweepPoint q = p;
  q.offset = OffsetMode::Robust;
  EXPECT_NE(p.key(), q.key());
  EXPECT_NE(p.fileStem(), q.fileStem());
  EXPECT_EQ(p.fileStem().find_first_of(":=/;"), std::string::npos);
}

TEST(Sweep, ReferenceSettingsGoBeyondTheSweep) {
  Sweep s;
  s.spp = {1, 8};
  s.depths = {2, 40};
  RenderSettings r = referenceSettings(s, 64, 48);
  EXPECT_EQ(r.spp, 32u);
  EXPECT_EQ(r.maxDepth, 40u);
  s.depths = {3};
  EXPECT_EQ(referenceSettings(s, 64, 48).maxDepth, 32u);
  s.reference.spp = 100;
  EXPECT_EQ(referenceSettings(s, 64, 48).spp, 100u);
  // Its own sample stream: a seed derived from the sweep's, never the sweep's.
  for (std::uint32_t seed : {0u, 1u, 7u, 0xffffffffu}) {
    s.seed = seed;
    EXPECT_NE(referenceSettings(s, 64, 48).seed, seed);
    EXPECT_EQ(referenceSettings(s, 64, 48).seed, referenceSeed(seed));
  }
  EXPECT_NE(referenceSeed(0), referenceSeed(1));
  // A seed the sweep file names wins.
  s.reference.seed = 7;
  EXPECT_EQ(referenceSettings(s, 64, 48).seed, 7u);
  const SweepFile f = parseSweepJson(R"({"sweeps": [{"reference": {"spp": 64, "seed": 12345}}]})", "t.json");
  EXPECT_EQ(referenceSettings(f.sweeps.at(0), 64, 48).seed, 12345u);
  EXPECT_THROW(parseSweepJson(R"({"sweeps": [{"reference": {"seed": -1}}]})", "t.json"), Error);
  s.reference.seed = s.seed;
  EXPECT_THROW(referenceSettings(s, 64, 48), Error);
}

TEST(Sweep, ReferenceHashDependsOnSceneAndEverySetting) {
  RenderSettings s;
  s.width = 64, s.height = 48, s.spp = 16, s.maxDepth = 32;
  auto hash = [](const std::string& scene, const RenderSettings& r, float w, const std::string& content = "c0",
                 const std::string& code = "v0") { return referenceHash(scene, content, code, r, w); };
  const std::string h = hash("pen-glass", s, 0.0f);
  EXPECT_EQ(h.size(), 16u);
  EXPECT_EQ(h, hash("pen-glass", s, 0.0f));
  EXPECT_NE(h, hash("pen-glass", s, 1e-5f));
  EXPECT_NE(h, hash("pen-glass:tess=2", s, 0.0f));
  EXPECT_NE(h, hash("pen-glass", s, 0.0f, "c1")) << "keyed by scene content";
  EXPECT_NE(h, hash("pen-glass", s, 0.0f, "c0", "v1")) << "keyed by code version";
  for (auto change : std::vector<void (*)(RenderSettings&)>{
           [](RenderSettings& r) { r.spp = 17; }, [](RenderSettings& r) { r.maxDepth = 31; },
           [](RenderSettings& r) { r.width = 65; }, [](RenderSettings& r) { r.seed = 1; },
           [](RenderSettings& r) { r.bias = 0.002f; }, [](RenderSettings& r) { r.offset = OffsetMode::Robust; }}) {
    RenderSettings t = s;
    change(t);
    EXPECT_NE(h, hash("pen-glass", t, 0.0f));
  }
  EXPECT_EQ(fnv1aHex(""), "cbf29ce484222325");  // FNV-1a 64 offset basis
  EXPECT_EQ(fnv1aHex("a"), "af63dc4c8601ec8c");
}

TEST(Sweep, SceneContentHashSeesEveryInputAndFileChecksumEveryByte) {
  const FlatScene a = flatten(makeBuiltinScene("pen-glass"));
  const std::string h = sceneContentHash(a);
  EXPECT_EQ(h, sceneContentHash(flatten(makeBuiltinScene("pen-glass"))));
  for (auto change : std::vector<void (*)(FlatScene&)>{
           [](FlatScene& s) { s.p[7].y += 1e-6f; }, [](FlatScene& s) { s.n[3].x = -s.n[3].x; },
           [](FlatScene& s) { s.uv[0].x = 0.5f; }, [](FlatScene& s) { s.materials[0].albedo.r *= 0.5f; },
           [](FlatScene& s) { s.materials.back().ior = 1.33f; }, [](FlatScene& s) { s.lights[0].intensity *= 2; },
           [](FlatScene& s) { s.camPos.z += 0.1f; }, [](FlatScene& s) { s.fovDeg = 40; },
           [](FlatScene& s) { s.background.g = 0; }}) {
    FlatScene b = a;
    change(b);
    EXPECT_NE(sceneContentHash(b), h);
  }
  const fs::path f = fs::temp_directory_path() / ("rtbench_checksum_" + std::to_string(::getpid()) + ".pfm");
  Image img(4, 3);
  img.rgb[5] = 0.25f;
  writeImage(img, f.string());
  const std::string c = fileChecksum(f.string());
  EXPECT_EQ(c, imageChecksum(img));
  img.rgb[5] = std::nextafter(0.25f, 1.0f);
  EXPECT_NE(imageChecksum(img), c);
  writeImage(img, f.string());
  EXPECT_EQ(fileChecksum(f.string()), imageChecksum(img));
  EXPECT_NE(imageChecksum(Image(3, 4)), imageChecksum(Image(4, 3)));
  fs::remove(f);
  EXPECT_EQ(fileChecksum(f.string()), "");
}

TEST(Sweep, ParsesAFileWithSubSweepsAndRunOptions) {
  const SweepFile f = parseSweepJson(R"({
    "engines": ["naive"], "sizes": ["32x24"], "spp": [1], "repetitions": 2, "max_seconds_per_point": 5,
    "sweeps": [ {"depths": [0, 1]},
                {"scenes": ["pen-glass:tess=1", "pen-glass:tess=2"], "depths": 3, "reference": false} ]
  })",
                                     "test.json");
  ASSERT_EQ(f.sweeps.size(), 2u);
  EXPECT_EQ(*f.repetitions, 2);
  EXPECT_EQ(*f.maxSecondsPerPoint, 5.0);
  EXPECT_EQ(f.sweeps[0].depths, (std::vector<std::uint32_t>{0, 1}));
  EXPECT_EQ(f.sweeps[0].sizes[0], (std::pair<std::uint32_t, std::uint32_t>{32, 24}));
  EXPECT_TRUE(f.sweeps[0].reference.enabled);
  EXPECT_FALSE(f.sweeps[1].reference.enabled);
  EXPECT_EQ(f.sweeps[1].scenes.size(), 2u);
  EXPECT_EQ(f.sweeps[1].engines, std::vector<std::string>{"naive"});
  EXPECT_EQ(expandSweeps(f.sweeps, testResolver()).size(), 4u);
}

TEST(Sweep, RejectsMistakesWithTheirLocation) {
  auto message = [](const std::string& text) {
    try {
      parseSweepJson(text, "s.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"depth": [1]})").find("s.json: depth: unknown key"), std::string::npos);
  EXPECT_NE(message(R"({"sizes": ["32by24"]})").find("WIDTHxHEIGHT"), std::string::npos);
  EXPECT_NE(message(R"({"spp": [0]})").find("s.json: spp: spp 0 out of range [1, 1048576]"), std::string::npos);
  EXPECT_NE(message(R"({"depths": [-1]})").find("non-negative integer"), std::string::npos);
  EXPECT_NE(message(R"({"offsets": ["fuzzy"]})").find("'bias' or 'robust'"), std::string::npos);
  EXPECT_NE(message(R"({"sweeps": [{"repetitions": 2}]})").find("sweeps[0]: repetitions: unknown key"),
            std::string::npos);
  EXPECT_NE(message("{not json").find("not valid JSON"), std::string::npos);
  // Numbers the JSON library cannot hold are its out_of_range, not a parse_error (a fuzzer find).
  EXPECT_NE(message(R"({"spp": [9E999999]})").find("s.json: not valid JSON"), std::string::npos);
  EXPECT_NE(message(R"({"repetitions": 4294967297})").find("repetitions: expected an integer in [1, 1000]"),
            std::string::npos);
  EXPECT_THROW(parseSizes("0x10", "--sizes"), Error);
  EXPECT_THROW(parseUintList("1,x", "--depths"), Error);
  EXPECT_EQ(parseUintList("0,1,32", "--depths"), (std::vector<std::uint32_t>{0, 1, 32}));
}

std::string sweepError(const std::string& text) {
  try {
    parseSweepJson(text, "s.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// Sweep values are range-checked as the engine CLIs check them (checkRenderSettings), in the CLIs'
// words: a sweep once ran depth 100000 into a stack overflow, recorded bias 1e39 as inf, and asked
// for 4294967295 threads.
TEST(Sweep, ValuesTheClisRefuseAreRefusedInASweep) {
  EXPECT_EQ(sweepError(R"({"depths": [100000]})"), "s.json: depths: max depth 100000 out of range [0, 1024]");
  EXPECT_EQ(sweepError(R"({"depths": [1025]})"), "s.json: depths: max depth 1025 out of range [0, 1024]");
  EXPECT_EQ(sweepError(R"({"spp": [1048577]})"), "s.json: spp: spp 1048577 out of range [1, 1048576]");
  EXPECT_EQ(sweepError(R"({"bias": 1e39})"), "s.json: bias: bias must be a finite non-negative number below 1e6");
  EXPECT_EQ(sweepError(R"({"threads": [4294967295]})"),
            "s.json: threads: thread count 4294967295 out of range [0, 4096] (0: all cores)");
  EXPECT_EQ(sweepError(R"({"sizes": ["40000x10"]})").rfind("s.json: sizes: resolution 40000x10 out of range", 0), 0u);
  EXPECT_EQ(sweepError(R"({"sizes": ["20000x20000"]})"),
            "s.json: sizes: resolution 20000x20000 is over 2^28 pixels; render tiles of it instead");
  EXPECT_EQ(sweepError(R"({"reference": {"depth": 5000}})"),
            "s.json: reference.depth: max depth 5000 out of range [0, 1024]");
  EXPECT_EQ(sweepError(R"({"sweeps": [{"depths": [2000]}]})"),
            "s.json: sweeps[0]: depths: max depth 2000 out of range [0, 1024]");
  // The limits themselves are accepted.
  EXPECT_EQ(sweepError(R"({"depths": [0, 1024], "spp": [1, 1048576], "threads": [4096], "sizes": ["32768x8"]})"),
            "no error");
}

// The extra round's finds: an empty engine list ran nothing and exited 0 (its doc said "all"); a NUL
// in a scene name broke the error line; bias -0 made a second key for bias 0; min_time 1e308 would
// never end.
TEST(Sweep, EmptyEnginesNulScenesNegativeZeroAndEndlessTimesAreRefused) {
  EXPECT_EQ(sweepError(R"({"engines": []})"), "s.json: engines must not be empty");
  EXPECT_EQ(sweepError(R"({"scenes": ["a\u0000b"]})"), "s.json: scenes: a scene name contains a NUL character");
  EXPECT_EQ(sweepError(R"({"min_time": 1e308})"), "s.json: min_time: expected a number in [0, 86400]");
  EXPECT_EQ(sweepError(R"({"max_seconds_per_point": -1})"),
            "s.json: max_seconds_per_point: expected a number in [0, 86400]");
  const SweepFile f = parseSweepJson(R"({"bias": -0.0})", "s.json");
  EXPECT_FALSE(std::signbit(f.sweeps.at(0).bias));
}

// Integers beyond 32 bits were wrapped (4294967296 ran as depth 0); empty lists where one value is
// meant threw std::out_of_range out of the parser (an abort).
TEST(Sweep, IntegersThatDoNotFitAndEmptyScalarListsAreErrors) {
  EXPECT_EQ(sweepError(R"({"depths": [4294967296]})"), "s.json: depths: 4294967296 does not fit in 32 bits");
  EXPECT_EQ(sweepError(R"({"seed": 18446744073709551615})"),
            "s.json: seed: 18446744073709551615 does not fit in 32 bits");
  EXPECT_EQ(sweepError(R"({"seed": []})"), "s.json: seed: expected one non-negative integer, got a list of 0");
  EXPECT_EQ(sweepError(R"({"seed": [1, 2]})"), "s.json: seed: expected one non-negative integer, got a list of 2");
  for (const char* k : {"spp", "depth", "seed"})
    EXPECT_EQ(sweepError(std::string(R"({"reference": {")") + k + R"(": []}})"),
              std::string("s.json: reference.") + k + ": expected one non-negative integer, got a list of 0");
  EXPECT_EQ(parseSweepJson(R"({"seed": [7]})", "s.json").sweeps.at(0).seed, 7u);
  EXPECT_EQ(parseSweepJson(R"({"seed": 4294967295})", "s.json").sweeps.at(0).seed, 4294967295u);
}

// A 400 KB sweep of lists nested 200000 deep overflowed the stack in the recursive JSON copy; any
// nesting beyond kMaxJsonDepth is refused in the first, iterative pass.
TEST(Sweep, DeepNestingIsRefusedBeforeAnyRecursion) {
  const std::string deep = R"({"depths": )" + std::string(200000, '[') + "1" + std::string(200000, ']') + "}";
  EXPECT_EQ(sweepError(deep), "s.json: nested deeper than 128 levels");
  const std::string ok = R"({"depths": )" + std::string(100, '[') + "1" + std::string(100, ']') + "}";
  EXPECT_EQ(sweepError(ok), "s.json: depths: expected a non-negative integer or a list of them");
}

// Every input the sweep_file fuzzer crashed on, committed in bench/harness/fuzz_regressions/: each must now
// be rejected with one rtb::Error (anything else escaping fails the test).
TEST(Sweep, FuzzerFindsAreRejectedCleanly) {
  const std::filesystem::path dir = std::filesystem::path(RTB_SOURCE_DIR) / "bench" / "harness" / "fuzz_regressions";
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("sweep_file-", 0) != 0) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    EXPECT_THROW(parseSweepJson(text.str(), e.path().string()), Error) << e.path();
    ++n;
  }
  EXPECT_GE(n, 1);
}

}  // namespace
}  // namespace rtb::bench
