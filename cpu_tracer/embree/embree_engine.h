// The Embree engine: the shared Whitted integrator over Embree 3 BVHs (embree_intersector.h),
// 16x16 image tiles rendered in parallel with TBB. The image and the ray counts do not depend on
// the thread count or the tile order: every pixel is computed by the same code from the same
// inputs, and ray counts are integer sums of per-thread counters.
#pragma once

#include <cstdint>
#include <memory>

#include "rtb/render.h"

namespace rtb {

// How shadow rays skip non-casters (dielectrics by default).
//  Masks: one BVH; casters carry an extra geometry-mask bit that shadow rays require. Needs an
//         Embree built with EMBREE_RAY_MASK (Debian 12's 3.13.5 is:
//         RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED = 1). Embree tests the mask at the leaves, so shadow
//         rays still walk through non-casters' BVH nodes.
//  Scene: a second RTCScene over the caster geometries (vertex buffers shared, the BVH duplicated).
//         Shadow rays never visit non-casters, at the cost of a second BVH.
//  Auto:  Masks where supported, else Scene. Measured on pen-glass (320x234, depth 10, one thread
//         of the 16-core H100 host): Scene 4.00-4.06 Mrays/s, Masks 3.84-3.96 (shadow rays are
//         ~15% of all rays, the glass ~26% of the triangles), while Masks need 65 instead of 111 BVH
//         bytes per triangle. We take the 40% smaller BVH over the 3% speed.
enum class EmbreeShadowMode { Auto, Masks, Scene };

// Settings that only tests and benchmarks change.
struct EmbreeConfig {
  EmbreeShadowMode shadowMode = EmbreeShadowMode::Auto;
  // The memory Embree may use; 0: MemAvailable from /proc/meminfo at build time.
  std::uint64_t memoryLimitBytes = 0;
  std::uint32_t tileSize = 16;
  // Packet width of the packet and wavefront paths: 4, 8 or 16; 0: the widest
  // this Embree traces natively here (nativePacketWidth, embree_packets.h).
  int packetWidth = 0;
};

// options.threads (0 = all cores), options.robustBuild (RTC_SCENE_FLAG_ROBUST), options.trace
// (packet: primary and shadow rays in packets, secondary rays depth first one at a time;
// wavefront: secondary rays in packets too, depth by depth (embree_packet_tracer.h); single: one
// ray at a time; the same image and ray counts in all three; anything else throws rtb::Error) and
// options.minWeight are used; options.doublePrecision is refused (Embree traces float rays).
// build() throws rtb::Error before any work when the scene's estimated peak memory exceeds the
// limit, and on any Embree error. RenderResult::extra carries the BVH's size:
// bvh_bytes, bvh_bytes_per_triangle, embree_peak_bytes, embree_buffer_bytes, shadow_masks (0/1),
// packet_width (1: single rays).
std::unique_ptr<Engine> makeEmbreeEngine(const EngineOptions& options);
std::unique_ptr<Engine> makeEmbreeEngine(const EngineOptions& options, const EmbreeConfig& config);

}  // namespace rtb
