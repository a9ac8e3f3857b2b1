// The rays an Embree render traces, dumped once per scene by running the engine's own integrator
// over a recording intersector, so the ceiling benchmark (embree_ceiling_bench.cpp) traces exactly
// the engine's queries without any shading. Pixels are visited in the packet path's order (16x16
// tiles, 4x4 blocks), so consecutive primary rays form the engine's packets.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embree/embree_intersector.h"
#include "rtb/render.h"

namespace rtb::bench {

// Shadow rays are split by the hit that sends them: primary hits (all a depth-0 render traces)
// and secondary hits (seen through mirrors and glass).
enum class RayKind { Primary, ShadowOfPrimary, Reflection, Refraction, ShadowOfSecondary, Count };
const char* rayKindName(RayKind k);
inline bool isShadow(RayKind k) { return k == RayKind::ShadowOfPrimary || k == RayKind::ShadowOfSecondary; }

struct RayList {
  std::vector<glm::vec3> o, d;
  std::vector<float> tMax;  // the bound the engine passes (the intersector takes the float below)
  std::size_t size() const { return o.size(); }
};

struct DumpedRays {
  RayList kind[std::size_t(RayKind::Count)];
  RayCounts counts;  // what the render counted, for the check against the lists
  const RayList& of(RayKind k) const { return kind[std::size_t(k)]; }
};

// Renders `scene` once on one thread through `isect` and returns every query it made, by kind.
DumpedRays dumpRays(const FlatScene& scene, const EmbreeIntersector& isect, const RenderSettings& settings);

}  // namespace rtb::bench
