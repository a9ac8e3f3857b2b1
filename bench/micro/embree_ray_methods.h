// Ways to trace a list of dumped rays through Embree with no shading (the ceiling benchmark's
// methods): one at a time (rtcIntersect1 / rtcOccluded1), packets of 4, 8, 16 consecutive rays
// (the engine's EmbreePacket), and streams of 256 (rtcIntersect1M over an array of RTCRayHit,
// rtcIntersectNp over arrays of components; the occluded forms for shadow rays).
#pragma once

#include <cstdint>

#include "embree/embree_intersector.h"
#include "embree_rays.h"

namespace rtb::bench {

enum class Method { Single, Packet4, Packet8, Packet16, Stream1M, StreamNp, Count };
const char* methodName(Method m);

// Traces rays [begin, end) of `rays` (closest hit, or occlusion when `shadow`) and returns an
// order-independent digest of the answers (hit triangle, t, u, v; or which rays are occluded),
// so methods and thread counts can be checked against each other. `coherent` sets Embree's
// RTC_INTERSECT_CONTEXT_FLAG_COHERENT.
std::uint64_t traceRays(const EmbreeIntersector& isect, const RayList& rays, std::size_t begin, std::size_t end,
                        bool shadow, Method method, bool coherent);

}  // namespace rtb::bench
