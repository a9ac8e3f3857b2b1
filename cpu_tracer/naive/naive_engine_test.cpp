#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

#include "naive/naive_engine.h"
#include "rtb/metrics.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

RenderResult renderNaive(const std::string& scene, RenderSettings st, bool dbl = false) {
  EngineOptions o;
  o.doublePrecision = dbl;
  auto e = makeNaiveEngine(o);
  const FlatScene flat = flatten(loadScene(scene));
  e->build(flat);
  return e->render(st, {});
}

RenderSettings small(std::uint32_t depth, std::uint32_t spp = 1) {
  RenderSettings st;
  st.width = 80, st.height = 58, st.spp = spp, st.maxDepth = depth;
  return st;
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

TEST(NaiveEngine, RobustOffsetRendersTheSameScene) {
  RenderSettings st = small(10);
  const RenderResult b = renderNaive("pen-glass", st);
  st.offset = OffsetMode::Robust;
  const RenderResult r = renderNaive("pen-glass", st);
  EXPECT_EQ(r.image.nonFiniteCount(), 0u);
  EXPECT_GT(compareImages(b.image, r.image).psnr, 30.0);
}

// The CLI: bad input gets one line naming the problem and a non-zero exit; good input writes
// the image and the stats.
struct CliRun {
  int code;
  std::string err;
};
CliRun runNaive(const std::string& args) {
  const std::string errFile = (std::filesystem::temp_directory_path() / ("rtb_cli_" + std::to_string(::getpid()) + ".err")).string();
  const std::string cmd = std::string(RTB_NAIVE_BIN) + " " + args + " 2>" + errFile;
  const int status = std::system(cmd.c_str());
  std::ifstream f(errFile);
  std::string err((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, err};
}

TEST(RtNaive, BadInputGivesOneClearLine) {
  const std::string tmp = std::filesystem::temp_directory_path().string();
  std::ofstream(tmp + "/rtb_bad.geo") << "3 3 3\n0 1";
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"--scene nope", "unknown scene 'nope'"},
      {"--scene " + tmp + "/rtb_bad.geo", "rtb_bad.geo"},
      {"--scene " + tmp + "/missing.json", "cannot open"},
      {"--width 0", "resolution"},
      {"--width 100000 --height 100000", "resolution"},
      {"--spp 0", "spp"},
      {"--depth 1000000", "depth"},
      {"--out /no/such/folder/x.pfm", "does not exist"},
      {"--out x.unknownext", "unsupported"},
      {"--scene pen-glass:tess=0", "tess"},
  };
  for (const Case& c : cases) {
    const CliRun r = runNaive(c.args + " --quiet");
    EXPECT_EQ(r.code, 1) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << ": " << r.err;
  }
  EXPECT_EQ(runNaive("--no-such-flag").code, 2);
}

TEST(RtNaive, WritesImageAndStats) {
  const auto dir = std::filesystem::temp_directory_path() / ("rtb_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const CliRun r = runNaive("--scene still-life --width 24 --height 16 --depth 2 --quiet --out " + (dir / "a.pfm").string() +
                         " --stats " + (dir / "a.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const Image img = readImage((dir / "a.pfm").string());
  EXPECT_EQ(img.width, 24u);
  std::ifstream f(dir / "a.json");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(s.find("\"primary\": 384"), std::string::npos) << s;
  EXPECT_EQ(runNaive("--list-scenes").code, 0);
}

}  // namespace
}  // namespace rtb
