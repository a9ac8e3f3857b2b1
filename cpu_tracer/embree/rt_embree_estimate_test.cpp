// rt-embree's estimate before a render (rtb/cli_estimate.h): the issue's depth-32 render gets an
// estimate and a warning naming --min-weight; small renders get no pilot; --no-estimate skips it.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <regex>
#include <string>

#include <gtest/gtest.h>

namespace {

struct Outcome {
  int code = -1;
  std::string output;  // stdout and stderr
};

Outcome rtEmbree(const std::string& args) {
  Outcome r;
  FILE* p = ::popen((std::string(RTB_EMBREE_BIN) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), int(buf.size()), p)) r.output += buf.data();
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

bool has(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

const char* kDeep = "--scene pen-glass --width 160 --height 117 --spp 2 --depth 32";

TEST(RtEmbreeEstimate, DeepGlassIsEstimatedAndWarnedAbout) {
  const Outcome r = rtEmbree(std::string(kDeep) + " --estimate-only");
  ASSERT_EQ(r.code, 0) << r.output;
  // The estimate: rays and time, extrapolated from shallower pilots (the depth-32 pilot alone would
  // take many seconds).
  EXPECT_TRUE(std::regex_search(
      r.output,
      std::regex(
          R"(rt-embree: estimate: about \S+ (min|h|days) of tracing, [0-9.e+]+ rays \(pilots of \d+ of its pixels at 1 spp in \S+ m?s; extrapolated from pilots at depths \d+, \d+ and \d+\))")))
      << r.output;
  EXPECT_TRUE(has(r.output, "rt-embree: warning: this render is estimated at about ")) << r.output;
  EXPECT_TRUE(
      std::regex_search(r.output, std::regex(R"(its cost grows about 1\.\d\dx per depth level \(--depth 32\))")))
      << r.output;
  EXPECT_TRUE(has(r.output, "--min-weight 1e-5")) << r.output;
  EXPECT_FALSE(has(r.output, "spp (")) << "--estimate-only rendered:\n" << r.output;
}

TEST(RtEmbreeEstimate, MinWeightBringsTheSameRenderUnderTheWarning) {
  const Outcome r = rtEmbree(std::string(kDeep) + " --min-weight 1e-5 --estimate-only");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "rt-embree: estimate: about ")) << r.output;
  EXPECT_FALSE(has(r.output, "warning:")) << r.output;
}

TEST(RtEmbreeEstimate, SmallRendersRunNoPilot) {
  const Outcome r = rtEmbree("--scene pen-glass --width 16 --height 12 --spp 1 --depth 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(has(r.output, "estimate:")) << r.output;
  const Outcome only = rtEmbree("--scene pen-glass --width 16 --height 12 --spp 1 --depth 2 --estimate-only");
  EXPECT_EQ(only.code, 0) << only.output;
  EXPECT_TRUE(has(only.output, "(the scene's bound): no pilot needed")) << only.output;
}

TEST(RtEmbreeEstimate, NoEstimateSkipsIt) {
  const std::string medium = "--scene pen-glass --width 80 --height 58 --spp 2 --depth 6";
  const Outcome with = rtEmbree(medium);
  ASSERT_EQ(with.code, 0) << with.output;
  EXPECT_TRUE(has(with.output, "rt-embree: estimate: about ")) << with.output;
  const Outcome without = rtEmbree(medium + " --no-estimate");
  ASSERT_EQ(without.code, 0) << without.output;
  EXPECT_FALSE(has(without.output, "estimate")) << without.output;
  const Outcome both = rtEmbree(medium + " --no-estimate --estimate-only");
  EXPECT_EQ(both.code, 2) << both.output;
  EXPECT_TRUE(has(both.output, "excludes")) << both.output;
}

}  // namespace
