// The --trace-pixel record format (rtb/ray_record.h): text that reads back exactly, parents from the
// canonical order, the first difference named with its size, and bad input refused by line.
#include "rtb/ray_record.h"

#include <gtest/gtest.h>

#include "rtb/error.h"

namespace rtb {
namespace {

RayRecord ray(RayKind kind, std::uint32_t depth, std::uint32_t sample = 0) {
  RayRecord r;
  r.kind = kind, r.depth = depth, r.sample = sample;
  r.origin = {0.1f, -2.5f, 3.0f}, r.direction = {0.0f, 0.6f, -0.8f};
  if (kind != RayKind::Shadow) r.t = 1.25f, r.triangle = 7, r.b1 = 0.25f, r.b2 = 0.125f;
  r.weight = {0.5f, 0.5f, 0.5f}, r.contribution = {0.1f, 0.2f, 0.3f};
  return r;
}

// A dielectric primary: its refraction (a diffuse hit with one shadow ray), then its reflection (a
// miss); then the next sample's primary.
std::vector<RayRecord> smallTree() {
  std::vector<RayRecord> v = {ray(RayKind::Primary, 0), ray(RayKind::Refraction, 1), ray(RayKind::Shadow, 1),
                              ray(RayKind::Reflection, 1), ray(RayKind::Primary, 0, 1)};
  v[3].t.reset(), v[3].triangle.reset();
  v[2].occluded = true;
  linkRayTree(v);
  return v;
}

TEST(RayRecord, ParentsFollowFromTheCanonicalOrder) {
  const std::vector<RayRecord> v = smallTree();
  const std::vector<std::optional<std::uint32_t>> parents = {std::nullopt, 0u, 1u, 0u, std::nullopt};
  const std::vector<std::uint32_t> indices = {0, 1, 2, 3, 0};
  for (std::size_t i = 0; i < v.size(); ++i) {
    EXPECT_EQ(v[i].parent, parents[i]) << i;
    EXPECT_EQ(v[i].index, indices[i]) << i;
  }
}

TEST(RayRecord, JsonLinesReadBackExactly) {
  const std::vector<RayRecord> v = smallTree();
  const std::string text = rayTreeJsonLines(v, true);
  EXPECT_EQ(
      rayRecordJson(v[3], true),
      R"({"sample":0,"ray":3,"parent":0,"kind":"reflection","depth":1,"origin":[0.1,-2.5,3],"direction":[0,0.6,-0.8],)"
      R"("t":null,"triangle":null,"b1":null,"b2":null,"weight":[0.5,0.5,0.5],"contribution":[0.1,0.2,0.3]})");
  EXPECT_NE(rayRecordJson(v[2], true).find(R"("occluded":true)"), std::string::npos);
  const std::vector<RayRecord> back = parseRayTree(text, "x.jsonl");
  ASSERT_EQ(back.size(), v.size());
  // Float text reads back as the nearest double (0.1, not float 0.1): equal within float rounding,
  // and the same text again.
  const RayTreeDiff d = compareRayTrees(v, back, 1e-7);
  EXPECT_TRUE(d.same) << describeRayTreeDiff(d, v);
  EXPECT_EQ(rayTreeJsonLines(back, true), text);
  EXPECT_TRUE(compareRayTrees(back, parseRayTree(rayTreeJsonLines(back, false), "y.jsonl"), 0.0).same);
}

TEST(RayRecord, NamesTheFirstDifferingRayAndByHowMuch) {
  const std::vector<RayRecord> a = smallTree();
  std::vector<RayRecord> b = a;
  b[1].t = *a[1].t + 0.001;
  b[3].contribution.y += 0.5;  // later: the first difference is the one reported
  RayTreeDiff d = compareRayTrees(a, b, 1e-6);
  EXPECT_FALSE(d.same);
  EXPECT_EQ(d.ray, 1u);
  EXPECT_EQ(d.field, "t");
  EXPECT_NEAR(d.difference, 0.001, 1e-9);
  EXPECT_NE(describeRayTreeDiff(d, a).find("ray 1 (sample 0, ray 1, refraction, depth 1, parent 0): t 1.25 vs 1.251"),
            std::string::npos)
      << describeRayTreeDiff(d, a);
  d = compareRayTrees(a, b, 1e-3);  // t within 0.001 / 1.251: the contribution is next
  EXPECT_EQ(d.ray, 3u);
  EXPECT_EQ(d.field, "contribution[1]");
  EXPECT_TRUE(compareRayTrees(a, b, 0.5).same);

  b = a;
  b[1].triangle = 8;
  d = compareRayTrees(a, b, 1.0);  // no tolerance forgives another triangle
  EXPECT_EQ(d.field, "triangle");
  EXPECT_EQ(d.a + " " + d.b, "7 8");
  b = a;
  b[2].occluded = false;
  EXPECT_EQ(compareRayTrees(a, b, 1.0).field, "occluded");
  b = a;
  b.pop_back();
  d = compareRayTrees(a, b, 0.0);
  EXPECT_EQ(d.field, "count");
  EXPECT_EQ(d.ray, 4u);
}

TEST(RayRecord, MalformedLinesAreOneErrorNamingFileAndLine) {
  const std::string good = rayRecordJson(smallTree()[0], true) + "\n";
  auto errorOf = [](const std::string& text) {
    try {
      parseRayTree(text, "a.jsonl");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(errorOf(good + "{\"sample\":0"), "a.jsonl:2: not a JSON object (expected one ray per line)");
  EXPECT_EQ(errorOf(good + "[1,2]"), "a.jsonl:2: not a JSON object (expected one ray per line)");
  std::string noKind = good;
  noKind.replace(noKind.find("\"kind\""), 6, "\"kinx\"");
  EXPECT_EQ(errorOf(noKind), "a.jsonl:1: missing \"kind\"");
  std::string badKind = good;
  badKind.replace(badKind.find("primary"), 7, "diffuse");
  EXPECT_EQ(errorOf(badKind), "a.jsonl:1: \"kind\" must be primary, reflection, refraction or shadow");
  std::string badDepth = good;
  badDepth.replace(badDepth.find("\"depth\":0"), 9, "\"depth\":-1");
  EXPECT_EQ(errorOf(badDepth), "a.jsonl:1: \"depth\" must be an unsigned 32-bit integer");
  EXPECT_EQ(errorOf("\n" + good + "\n"), "no error");  // blank lines are allowed
}

TEST(TracePixel, PixelFlagParsesAndRefusesWithOneLine) {
  PixelSample p = parsePixelSample("80,58", "--trace-pixel");
  EXPECT_EQ(p.x, 80u);
  EXPECT_EQ(p.y, 58u);
  EXPECT_FALSE(p.sample);
  p = parsePixelSample("0,1,3", "--trace-pixel");
  EXPECT_EQ(p.sample, 3u);
  for (const char* bad : {"80", "80,", "a,b", "1,2,3,4", "-1,2", "1,,2", "1, 2", "4294967296,0", "", "1,2,", "1,2,3,"})
    EXPECT_THROW(parsePixelSample(bad, "--trace-pixel"), Error) << bad;
  RenderSettings s;
  s.width = 160, s.height = 117, s.spp = 4;
  EXPECT_NO_THROW(checkPixelSample({159, 116, 3u}, s, "--trace-pixel"));
  try {
    checkPixelSample({160, 0, std::nullopt}, s, "--trace-pixel");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "--trace-pixel: pixel (160, 0) is outside the 160x117 image");
  }
  EXPECT_THROW(checkPixelSample({0, 117, std::nullopt}, s, "--trace-pixel"), Error);
  EXPECT_THROW(checkPixelSample({0, 0, 4u}, s, "--trace-pixel"), Error);
}

TEST(TracePixel, CommandNamesTheEngineAndEverySetting) {
  RenderSettings s;
  s.width = 160, s.height = 117, s.spp = 4, s.maxDepth = 10, s.bias = 0.001f, s.seed = 3;
  EXPECT_EQ(tracePixelCommand("naive", "pen-glass", s, 12, 34, "a.jsonl"),
            "rt-naive --scene pen-glass --width 160 --height 117 --spp 4 --depth 10 --bias 0.001 --seed 3 "
            "--offset bias --trace-pixel 12,34 > a.jsonl");
  s.offset = OffsetMode::Robust;
  EXPECT_EQ(tracePixelCommand("vulkan:pipeline", "glasses", s, 1, 2, "b.jsonl", 0.25f),
            "rt-vulkan --mode pipeline --scene glasses --width 160 --height 117 --spp 4 --depth 10 --bias 0.001 "
            "--seed 3 --offset robust --min-weight 0.25 --trace-pixel 1,2 > b.jsonl");
  EXPECT_EQ(tracePixelCommand("naive-double", "x", s, 0, 0, "c").substr(0, 23), "rt-naive --real double ");
  // Paths as the shell reads them back: with spaces or quotes, in single quotes.
  s.offset = OffsetMode::Bias;
  EXPECT_EQ(tracePixelCommand("naive", "my scenes/it's.json", s, 1, 2, "out dir/a.jsonl"),
            "rt-naive --scene 'my scenes/it'\\''s.json' --width 160 --height 117 --spp 4 --depth 10 --bias 0.001 "
            "--seed 3 --offset bias --trace-pixel 1,2 > 'out dir/a.jsonl'");
}

// The recorder stops at the limit the CLI sets from --max-memory (an rtb::Error, the records so
// far dropped), and records freely without one.
TEST(TracePixel, RecordingStopsAtTheRecordLimit) {
  setRayRecordLimit(5);
  try {
    rayRecordLimitExceeded(rayRecordLimit());
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--trace-pixel: the ray tree passed 5 rays", 0), 0u) << e.what();
  }
  setRayRecordLimit(0);
  EXPECT_EQ(rayRecordLimit(), 0u);
}

TEST(CostImage, ChannelsAreRaysAndMicroseconds) {
  CostImage c;
  c.width = 2, c.height = 1, c.rays = {3, 40000000}, c.seconds = {0.5f, 0.25f};
  EXPECT_EQ(c.totalRays(), 40000003u);
  const Image img = costImageToImage(c);
  EXPECT_EQ(img.at(0, 0), glm::vec3(3.0f, 500000.0f, 0.0f));
  EXPECT_EQ(img.at(1, 0), glm::vec3(40000000.0f, 250000.0f, 0.0f));
  c.seconds.clear();  // a GPU cost image: rays only
  EXPECT_EQ(costImageToImage(c).at(0, 0), glm::vec3(3.0f, 0.0f, 0.0f));
}

// Above 2^24 float rounds counts (19500019 was written as 19500020): B holds what R rounded away,
// so R + B is exact (to 2^48), and B is 0 wherever R is.
TEST(CostImage, CountsAbove2To24StayExactInRPlusB) {
  CostImage c;
  c.width = 3, c.height = 1, c.rays = {19500019, (std::uint64_t(1) << 24) + 1, (std::uint64_t(1) << 47) + 12345};
  const Image img = costImageToImage(c);
  for (std::size_t p = 0; p < 3; ++p) {
    const glm::vec3 v = img.at(std::uint32_t(p), 0);
    EXPECT_EQ(std::uint64_t(double(v.x) + double(v.z)), c.rays[p]) << p;
  }
  EXPECT_EQ(img.at(0, 0).x, 19500020.0f);
  EXPECT_EQ(img.at(0, 0).z, -1.0f);
  c.rays = {16777216, 3, 0};
  EXPECT_EQ(costImageToImage(c).at(0, 0).z, 0.0f);
}

}  // namespace
}  // namespace rtb
