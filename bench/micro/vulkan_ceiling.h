// The GPU ceiling's tracer: dumped rays (embree_rays.h) traced on a Vulkan device through the
// engine's own acceleration structures (SceneAccel) with no shading, by a minimal ray-tracing
// pipeline (raygen reads a ray, traceRayEXT, closest-hit and miss write t and triangle) and by a
// ray-query compute shader, each timed by GPU timestamps around its one launch.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "embree_rays.h"
#include "gpu_tracer/accel.h"
#include "gpu_tracer/vk_context.h"
#include "gpu_tracer/vk_pipeline.h"

namespace rtb::bench {

enum class GpuPath { Pipeline, Query, Count };
const char* gpuPathName(GpuPath p);

// One answer per ray, as the shaders write it: closest hits (t's bits, flat triangle or
// kNoTriangle); shadow rays (0, kNoTriangle when nothing occludes, else 0).
struct GpuAnswer {
  std::uint32_t tBits, triangle;
};

// How many answers differ from Embree's (embree_rays.h's intersector on the same rays): a hit
// against a miss, another triangle, or t off by more than 1e-4 relative (closest hits); occluded
// against not (shadow rays).
struct AnswerCheck {
  std::size_t rays = 0, differ = 0;
  // Traversal may break ties on shared edges either way: a few per 10^4 rays are allowed.
  bool ok() const { return differ * 10000 <= rays * 5 + 10000; }
};

class VulkanCeiling {
 public:
  // Builds the scene's BLAS/TLAS as the engine does. `ctx` and `scene` must outlive this.
  VulkanCeiling(vk::Context& ctx, const FlatScene& scene);
  ~VulkanCeiling();
  bool has(GpuPath p) const;
  // Uploads one kind's rays (replacing any earlier upload of that kind).
  void upload(RayKind kind, const RayList& rays);
  // One launch over every ray of `kind`; returns its GPU seconds (timestamps).
  double trace(RayKind kind, GpuPath path);
  // The answers of the last trace of `kind`.
  std::vector<GpuAnswer> answers(RayKind kind);

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

// The check of `answers` against Embree's on the same rays.
AnswerCheck checkAnswers(const EmbreeIntersector& isect, const RayList& rays, bool shadow,
                         const std::vector<GpuAnswer>& answers);

}  // namespace rtb::bench
