// The packet paths (embree_packets.h, embree_packet_tracer.h) against the single-ray path: Embree's
// packets must return the single rays' hits bit for bit, and the engine's packet and wavefront
// paths must render the single path's image bit for bit with the same ray counts of every kind.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "embree/embree_device.h"
#include "embree/embree_engine.h"
#include "embree/embree_intersector.h"
#include "embree/embree_packets.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

RenderResult render(const FlatScene& flat, const RenderSettings& s, const std::string& trace, int width,
                    std::uint32_t tile = 16, bool robustBuild = false) {
  EngineOptions o;
  o.threads = 2, o.trace = trace, o.robustBuild = robustBuild;
  EmbreeConfig c;
  c.packetWidth = width, c.tileSize = tile;
  auto e = makeEmbreeEngine(o, c);
  e->build(flat);
  return e->render(s, {});
}

void expectSameRender(const RenderResult& a, const RenderResult& b, const std::string& what) {
  EXPECT_EQ(a.rays, b.rays) << what;
  ASSERT_EQ(a.image.rgb.size(), b.image.rgb.size()) << what;
  EXPECT_EQ(std::memcmp(a.image.rgb.data(), b.image.rgb.data(), a.image.rgb.size() * sizeof(float)), 0) << what;
}

double extra(const RenderResult& r, const std::string& key) {
  for (const auto& [k, v] : r.extra)
    if (k == key) return v;
  return -1;
}

// Odd sizes and tiles leave partial packets at every tile's right and bottom edge.
TEST(EmbreePackets, EveryBuiltinSceneRendersTheSingleRayImageBitForBit) {
  for (const BuiltinSceneInfo& info : builtinScenes()) {
    const Scene scene = makeBuiltinScene(info.name);
    const FlatScene flat = flatten(scene);
    RenderSettings s = scene.settings;
    s.width = 45, s.height = 33, s.spp = 2, s.maxDepth = 10;
    const RenderResult single = render(flat, s, "single", 0);
    EXPECT_GT(single.rays.total(), single.rays.primary) << info.name;  // shadow or secondary rays too
    EXPECT_EQ(extra(single, "packet_width"), 1.0);
    for (const char* trace : {"packet", "wavefront"})
      for (int w : {4, 8, 16}) {
        const RenderResult p = render(flat, s, trace, w, 7);
        EXPECT_EQ(extra(p, "packet_width"), double(w));
        expectSameRender(p, single, info.name + " " + trace + " " + std::to_string(w));
      }
  }
}

TEST(EmbreePackets, RobustOffsetsAndDepthZeroToo) {
  const Scene scene = makeBuiltinScene("pen-glass:tess=2");
  const FlatScene flat = flatten(scene);
  for (std::uint32_t depth : {0u, 3u}) {
    RenderSettings s = scene.settings;
    s.width = 64, s.height = 47, s.spp = 1, s.maxDepth = depth, s.offset = OffsetMode::Robust;
    const RenderResult single = render(flat, s, "single", 0, 16, true);
    for (const char* trace : {"packet", "wavefront"})
      expectSameRender(render(flat, s, trace, 16, 16, true), single,
                       std::string(trace) + " robust depth " + std::to_string(depth));
  }
}

// The packet paths render in sample passes too: a render stopped after its first pass (always one
// sample) keeps the single path's first pass, and the cost image (single rays) changes nothing.
TEST(EmbreePackets, AStoppedRenderKeepsTheSingleRayPassesAndTheCostImageChangesNothing) {
  const Scene scene = makeBuiltinScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 37, s.height = 29, s.spp = 5, s.maxDepth = 4;
  auto stopped = [&](const std::string& trace, int width) {
    EngineOptions o;
    o.threads = 2, o.trace = trace;
    EmbreeConfig c;
    c.packetWidth = width, c.tileSize = 8;
    auto e = makeEmbreeEngine(o, c);
    e->build(flat);
    return e->render(s, [](const RenderProgress& p) { return p.samplesDone < 1; });
  };
  const RenderResult single = stopped("single", 0);
  EXPECT_EQ(single.samplesDone, 1u);
  for (const char* trace : {"packet", "wavefront"})
    for (int w : {4, 16}) {
      const RenderResult p = stopped(trace, w);
      EXPECT_EQ(p.samplesDone, 1u);
      expectSameRender(p, single, std::string("stopped ") + trace + " " + std::to_string(w));
    }
  EngineOptions o;
  o.threads = 2, o.costImage = true;
  auto e = makeEmbreeEngine(o);
  e->build(flat);
  const RenderResult costed = e->render(s, {});
  ASSERT_FALSE(costed.cost.empty());
  EXPECT_EQ(costed.cost.totalRays(), costed.rays.total());
  EXPECT_EQ(extra(costed, "packet_width"), 1.0);
  expectSameRender(costed, render(flat, s, "packet", 8), "cost image");
}

// The default packet width is the widest one Embree reports native on this CPU.
TEST(EmbreePackets, DefaultWidthIsTheNativeOneAndUnknownTraceModesAreRefused) {
  EmbreeDevice device;
  const int native = nativePacketWidth(device.handle());
  EXPECT_TRUE(native == 1 || native == 4 || native == 8 || native == 16);
  const FlatScene flat = flatten(makeBuiltinScene("pen-glass"));
  RenderSettings s;
  s.width = 8, s.height = 6, s.maxDepth = 1;
  EXPECT_EQ(extra(render(flat, s, "packet", 0), "packet_width"), double(native));
  EngineOptions bad;
  bad.trace = "stream";
  EXPECT_THROW(makeEmbreeEngine(bad), Error);
}

// Rays from the camera and from random points between the objects in random directions: every
// lane's answer equals rtcIntersect1's / rtcOccluded1's, bit for bit, in every width.
template <int W>
void checkPacketsAgainstSingleRays(const EmbreeIntersector& isect, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::size_t hits = 0, blocked = 0;
  for (int round = 0; round < 400; ++round) {
    EmbreePacket<W> p;
    p.clear();
    glm::vec3 o[W], d[W];
    float tMax[W];
    for (int l = 0; l < W; ++l) {
      if (round % 5 == 0 && l % 3 == 1) continue;  // inactive lanes
      o[l] = round % 2 ? glm::vec3(0, 3, 12) : glm::vec3(4 * u(rng), 2 + 2 * u(rng), 4 * u(rng));
      d[l] = glm::normalize(glm::vec3(u(rng), u(rng), round % 2 ? -1.0f : u(rng)));
      tMax[l] = round % 3 ? std::numeric_limits<float>::infinity() : 1.0f + 4.0f * (u(rng) + 1.0f);
      p.set(l, o[l], d[l], tMax[l]);
    }
    EmbreePacket<W> q = p;
    p.intersect(isect, round % 2 == 1);
    q.occlude(isect, round % 2 == 1);
    for (int l = 0; l < W; ++l) {
      if (!p.active(l)) continue;
      Hit<float> a, b;
      a.t = tMax[l];
      const bool hitA = p.hit(l, isect, b), hitB = isect.intersect(o[l], d[l], a);
      ASSERT_EQ(hitA, hitB) << "lane " << l;
      if (hitA) {
        ++hits;
        EXPECT_EQ(a.tri, b.tri);
        EXPECT_EQ(std::memcmp(&a.t, &b.t, sizeof a.t), 0);
        EXPECT_EQ(std::memcmp(&a.b1, &b.b1, sizeof a.b1), 0);
        EXPECT_EQ(std::memcmp(&a.b2, &b.b2, sizeof a.b2), 0);
      }
      const bool occ = isect.occluded(o[l], d[l], tMax[l]);
      EXPECT_EQ(q.occluded(l), occ);
      blocked += occ;
    }
  }
  EXPECT_GT(hits, 100u);
  EXPECT_GT(blocked, 100u);
}

TEST(EmbreePackets, PacketAnswersEqualSingleRayAnswers) {
  const FlatScene flat = flatten(makeBuiltinScene("pen-glass"));
  EmbreeDevice device;
  EmbreeIntersector isect(device, flat, EmbreeBuildOptions{});
  std::mt19937 rng(16);
  checkPacketsAgainstSingleRays<4>(isect, rng);
  checkPacketsAgainstSingleRays<8>(isect, rng);
  checkPacketsAgainstSingleRays<16>(isect, rng);
}

}  // namespace
}  // namespace rtb
