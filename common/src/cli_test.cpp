#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rtb/cli.h"
#include "rtb/error.h"
#include "rtb/files.h"

namespace rtb {
namespace {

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
