#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rtb/cli.h"
#include "rtb/error.h"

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
}

}  // namespace
}  // namespace rtb
