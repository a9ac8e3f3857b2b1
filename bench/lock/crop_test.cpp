// The crop window (RenderSettings::crop, --crop) in every engine of the build: the crops of a
// partition of an image, stitched, are the whole render bit for bit, and their rays per kind sum to
// the whole render's exactly. The partition's edges cut across the CPU engines' rows and the Embree
// engine's 16x16 tiles and 4x4 packets, so a crop starts mid-tile and mid-packet.
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"

namespace rtb::bench {
namespace {

RenderSettings smallRender() {
  RenderSettings s;
  s.width = 32, s.height = 24, s.spp = 2, s.maxDepth = 3;
  return s;
}

// Four crops that tile the 32x24 image: columns split at 13, rows at 10 (left) and 17 (right).
std::vector<PixelBounds> partition() { return {{0, 13, 0, 10}, {0, 13, 10, 24}, {13, 32, 0, 17}, {13, 32, 17, 24}}; }

class CropTest : public ::testing::TestWithParam<std::string> {};

TEST_P(CropTest, StitchedCropsAreTheWholeRenderBitForBit) {
  std::unique_ptr<Engine> engine;
  try {
    engine = createEngine(GetParam(), 2, true);
  } catch (const Error& e) {
    GTEST_SKIP() << GetParam() << ": " << e.what();
  }
  const FlatScene scene = flatten(makeBuiltinScene("pen-glass"));
  engine->build(scene);
  const RenderSettings whole = smallRender();
  const RenderResult full = engine->render(whole, {});
  ASSERT_EQ(full.image.width, 32u);
  Image stitched(whole.width, whole.height);
  RayCounts sum;
  for (const PixelBounds& w : partition()) {
    RenderSettings s = whole;
    s.crop = w;
    const RenderResult r = engine->render(s, {});
    ASSERT_EQ(r.image.width, w.width());
    ASSERT_EQ(r.image.height, w.height());
    EXPECT_EQ(r.rays.primary, std::uint64_t(w.pixels()) * whole.spp) << "a crop traces its own pixels only";
    EXPECT_EQ(r.samplesDone, whole.spp);
    pasteImage(stitched, r.image, w);
    sum += r.rays;
  }
  EXPECT_EQ(std::memcmp(stitched.rgb.data(), full.image.rgb.data(), full.image.rgb.size() * sizeof(float)), 0)
      << GetParam() << ": the stitched crops differ from the whole render";
  EXPECT_EQ(sum.primary, full.rays.primary);
  EXPECT_EQ(sum.reflection, full.rays.reflection);
  EXPECT_EQ(sum.refraction, full.rays.refraction);
  EXPECT_EQ(sum.shadow, full.rays.shadow);
  EXPECT_GT(full.rays.refraction, 0u) << "the scene must exercise the glass";
}

INSTANTIATE_TEST_SUITE_P(Engines, CropTest,
                         ::testing::Values("naive", "naive-double", "embree", "embree:single", "embree:wavefront",
                                           "vulkan:query", "vulkan:pipeline"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == ':' || c == '-') c = '_';
                           return n;
                         });

TEST(RowBands, CoverTheImageInOrder) {
  RenderSettings s;
  s.width = 7, s.height = 10;
  const std::vector<PixelBounds> b = rowBands(s, 3);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[0], (PixelBounds{0, 7, 0, 3}));
  EXPECT_EQ(b[1], (PixelBounds{0, 7, 3, 6}));
  EXPECT_EQ(b[2], (PixelBounds{0, 7, 6, 10}));
  EXPECT_EQ(rowBands(s, 50).size(), 10u) << "no empty band";
  EXPECT_EQ(rowBands(s, 0).size(), 1u);
}

}  // namespace
}  // namespace rtb::bench
