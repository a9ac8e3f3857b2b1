#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "rtb/cli.h"
#include "rtb/cli_estimate.h"
#include "rtb/error.h"
#include "rtb/files.h"

namespace rtb {
namespace {

TEST(Cli, ParsesCropWindows) {
  EXPECT_EQ(parseCrop("0,16,8,24"), (PixelBounds{0, 16, 8, 24}));
  for (const char* bad : {"", "1,2,3", "1,2,3,4,5", "a,2,3,4", "-1,2,3,4", "1,2,3,4,", " 1,2,3,4", "1;2;3;4"})
    EXPECT_THROW(parseCrop(bad), Error) << bad;
  EXPECT_NO_THROW(checkCrop({0, 32, 0, 24}, 32, 24));
  EXPECT_THROW(checkCrop({4, 4, 0, 24}, 32, 24), Error);   // empty
  EXPECT_THROW(checkCrop({5, 4, 0, 24}, 32, 24), Error);   // reversed
  EXPECT_THROW(checkCrop({0, 33, 0, 24}, 32, 24), Error);  // outside
  EXPECT_THROW(checkCrop({0, 32, 0, 25}, 32, 24), Error);
}

TEST(Cli, StatsSayWhichWindowOfWhichImage) {
  RenderSettings s;
  s.width = 32, s.height = 24, s.crop = {4, 20, 2, 10};
  RenderResult r;
  r.image = Image(16, 8);
  const auto j = nlohmann::json::parse(statsJson("pen-glass", s, SceneFeatures{}, r));
  EXPECT_EQ(j["settings"]["width"], 32);
  EXPECT_EQ(j["crop"]["x0"], 4);
  EXPECT_EQ(j["crop"]["y1"], 10);
  EXPECT_EQ(j["crop"]["image_width"], 16);
  EXPECT_EQ(j["crop"]["full_height"], 24);
  s.crop = {};
  EXPECT_FALSE(nlohmann::json::parse(statsJson("pen-glass", s, SceneFeatures{}, r)).contains("crop"));
}

// The estimate's CPU pilots: about 1 in 256 of the window's own pixels, inside it, one in every
// 16x16 block.
TEST(Cli, EstimatePilotsSampleTheRendersOwnPixels) {
  RenderSettings s;
  s.width = 512, s.height = 373;
  double pixels = 0;
  std::vector<int> perBlock(24 * 32, 0);
  const std::vector<PixelBounds> crops = estimatePilotCrops(s);
  for (const PixelBounds& c : crops) {
    EXPECT_TRUE(c.x0 + 1 == c.x1 && c.x1 <= s.width && c.y0 + 1 == c.y1 && c.y1 <= s.height);
    pixels += c.pixels();
    ++perBlock[c.y0 / 32 * 16 + c.x0 / 32];
  }
  // 32x24 blocks of 16x16 would be 768 > 512 render calls: 16x12 blocks of 32x32.
  EXPECT_EQ(crops.size(), 16u * 12);
  EXPECT_EQ(std::count(perBlock.begin(), perBlock.end(), 1), 16 * 12) << "one pixel in every 32x32 block";
  EXPECT_EQ(pixels, 192);
  s.width = 256, s.height = 187;
  EXPECT_EQ(estimatePilotCrops(s).size(), 16u * 12) << "1 in 256 here";
  s.width = 1024, s.height = 747, s.crop = {100, 612, 200, 456};  // a crop's pilots sample the crop
  const std::vector<PixelBounds> inCrop = estimatePilotCrops(s);
  EXPECT_EQ(inCrop.size(), 32u * 16);
  for (const PixelBounds& c : inCrop) EXPECT_TRUE(c.x0 >= 100 && c.x1 <= 612 && c.y0 >= 200 && c.y1 <= 456);
  s.width = 40, s.height = 30, s.crop = {};
  const std::vector<PixelBounds> small = estimatePilotCrops(s);
  ASSERT_EQ(small.size(), 6u) << "small, still about 1/256: one pixel in each of 3x2 blocks";
  for (const PixelBounds& c : small) EXPECT_TRUE(c.x1 <= 40 && c.y1 <= 30 && c.x0 < c.x1) << c.x0 << " " << c.y0;
}

TEST(Cli, RefusesAbsurdSettings) {
  RenderSettings s;
  EXPECT_NO_THROW(checkRenderSettings(s));
  auto bad = [](auto mutate) {
    RenderSettings t;
    mutate(t);
    EXPECT_THROW(checkRenderSettings(t), Error);
  };
  bad([](RenderSettings& t) { t.width = 0; });
  bad([](RenderSettings& t) { t.width = 100000, t.height = 100000; });
  bad([](RenderSettings& t) { t.spp = 0; });
  bad([](RenderSettings& t) { t.spp = 1u << 31; });
  bad([](RenderSettings& t) { t.maxDepth = 1000000; });
  bad([](RenderSettings& t) { t.bias = NAN; });
  RenderSettings one;
  one.width = one.height = 1;
  EXPECT_NO_THROW(checkRenderSettings(one));
}

TEST(Cli, ClosestFlagNamesSynonymsAndTypos) {
  const std::vector<std::string> known = {"--help", "--scene", "--width", "--height",
                                          "--spp",  "--depth", "--bias",  "--out"};
  EXPECT_EQ(closestFlag("--samples", known), "--spp");
  EXPECT_EQ(closestFlag("--samples=4", known), "--spp");
  EXPECT_EQ(closestFlag("--max-depth", known), "--depth");
  EXPECT_EQ(closestFlag("--widht", known), "--width");
  EXPECT_EQ(closestFlag("--heigth", known), "--height");
  EXPECT_EQ(closestFlag("--no-such-flag", known), "");
  EXPECT_EQ(closestFlag("--x", known), "");
  EXPECT_EQ(closestFlag("--samples", {"--width"}), "");  // a synonym only names a flag that exists
}

TEST(Cli, OneSideKeepsTheSceneAspect) {
  using WH = std::pair<std::uint32_t, std::uint32_t>;
  EXPECT_EQ(resolveResolution(1024, 747, 160, std::nullopt), WH(160, 117));  // 116.7
  EXPECT_EQ(resolveResolution(1024, 747, std::nullopt, 117), WH(160, 117));  // 160.4
  EXPECT_EQ(resolveResolution(1024, 747, 16, std::nullopt), WH(16, 12));
  EXPECT_EQ(resolveResolution(1024, 747, 1, std::nullopt), WH(1, 1));  // 0.7 is still one row
  EXPECT_EQ(resolveResolution(1024, 747, 300, 200), WH(300, 200));
  EXPECT_EQ(resolveResolution(1024, 747, std::nullopt, std::nullopt), WH(1024, 747));
  EXPECT_EQ(resolveResolution(1024, 747, 0, std::nullopt), WH(0, 747));  // refused later, as before
}

TEST(Cli, StatsJsonHasTheRecordedFields) {
  RenderSettings s;
  SceneFeatures f;
  f.triangles = 12;
  RenderResult r;
  r.engine = "naive";
  r.rays.primary = 10, r.rays.shadow = 5;
  r.renderSeconds = 0.5;
  const auto j = nlohmann::json::parse(statsJson("pen-glass", s, f, r));
  EXPECT_EQ(j["rays"]["total"], 15);
  EXPECT_EQ(j["triangles"], 12);
  EXPECT_DOUBLE_EQ(j["mrays_per_second"].get<double>(), 15 / 0.5 / 1e6);
  EXPECT_EQ(j["settings"]["max_depth"], 10);
  // The bias as given, not its float's binary expansion.
  EXPECT_EQ(j["settings"]["bias"].dump(), "0.001");
  // No rays counted: no rate (null), not 0 Mrays/s.
  r.rays = RayCounts{};
  EXPECT_TRUE(nlohmann::json::parse(statsJson("pen-glass", s, f, r))["mrays_per_second"].is_null());
}

TEST(Cli, WhatIsLeftOfMaxMemoryIsNamedWithTheLimitGiven) {
  // --max-memory 20 after an 8 MiB file was read: 12 MiB are left, of the 20 the user allowed.
  const MemoryBudget left = MemoryBudget{20u << 20}.minus(8u << 20);
  try {
    left.check(13u << 20, "mesh.geo");
    ADD_FAILURE() << "13 MiB fit in 12";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "mesh.geo needs about 13 MiB, more than the 12 MiB left of the 20 MiB allowed by --max-memory");
  }
  try {
    MemoryBudget{20u << 20}.check(21u << 20, "scene");
    ADD_FAILURE() << "21 MiB fit in 20";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "scene needs about 21 MiB, more than the 20 MiB allowed by --max-memory");
  }
}

}  // namespace
}  // namespace rtb
