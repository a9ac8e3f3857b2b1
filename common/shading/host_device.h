// The one interface between the Vulkan engine's C++ and its shaders (DESIGN §3): descriptor
// bindings, specialization-constant ids, instance masks and the structs in GPU buffers. Read by
// both languages; GLSL uses scalar block layout, so the C++ structs need no padding and their
// sizes are checked by static_assert below.
#ifndef RTB_GPU_HOST_DEVICE_H
#define RTB_GPU_HOST_DEVICE_H

#include "scene_features.glsl.h"

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>
namespace rtb::gpu {
using uint = std::uint32_t;
using vec2 = glm::vec2;
using vec3 = glm::vec3;
#define RTB_CONST(name, value) inline constexpr uint name = value
#else
#define RTB_CONST(name, value) const uint name = value
#endif

// Descriptor set 0.
RTB_CONST(kBindingTlas, 0);       // accelerationStructureEXT
RTB_CONST(kBindingFrame, 1);      // uniform FrameParams
RTB_CONST(kBindingPositions, 2);  // vec3[3 * triangles], world space
RTB_CONST(kBindingNormals, 3);    // vec3[3 * triangles], world space, normalized
RTB_CONST(kBindingUvs, 4);        // vec2[3 * triangles]
RTB_CONST(kBindingMeshes, 5);     // GpuMesh[meshes], indexed by the instance custom index
RTB_CONST(kBindingMaterials, 6);  // GpuMaterial[materials]
RTB_CONST(kBindingLights, 7);     // GpuLight[max(1, lights)]
RTB_CONST(kBindingAccum, 8);      // float[3 * pixels]: per-pixel sum of the samples traced so far
RTB_CONST(kBindingCounters, 9);   // uint[2 * kRayKinds]: 64-bit counters as (low, high) pairs
RTB_CONST(kBindingTrace, 10);     // TraceBuffer: the traced pixel's rays (--trace-pixel); a stub otherwise
RTB_CONST(kBindingCost, 11);      // uint[pixels]: rays traced per pixel (--cost-image); a stub otherwise
RTB_CONST(kBindingCount, 12);

// Specialization constants (DESIGN §4 "model only what a scene requires"): first one bool per
// scene feature, kSpecMirror ... kSpecStripes, from the one list; then the render's own.
#define RTB_SPEC_FEATURE(name, id, test) RTB_CONST(kSpec##name, id);
RTB_SCENE_FEATURES(RTB_SPEC_FEATURE)
#undef RTB_SPEC_FEATURE
// Numbered from the feature count, so that a new feature moves them without an edit here.
RTB_CONST(kSpecCountRays, 0u RTB_SCENE_FEATURES(RTB_FEATURE_PLUS_ONE));  // bool: ray counters
RTB_CONST(kSpecStackSize, kSpecCountRays + 1u);   // uint: pending-branch stack entries (>= 1; depth with dielectrics)
RTB_CONST(kSpecTracePixel, kSpecCountRays + 2u);  // bool: record the rays of pixel (traceX, traceY) (--trace-pixel)
RTB_CONST(kSpecCostImage, kSpecCountRays + 3u);   // bool: add each pixel's rays to the cost buffer (--cost-image)
RTB_CONST(kSpecCount, kSpecCountRays + 4u);

// TLAS instance masks: shadow rays see only casters; closest-hit queries see everything.
RTB_CONST(kMaskShadowCaster, 0x01);
RTB_CONST(kMaskOther, 0x02);
RTB_CONST(kMaskAll, 0xff);

// Ray kinds, in RayCounts order.
RTB_CONST(kRayPrimary, 0);
RTB_CONST(kRayReflection, 1);
RTB_CONST(kRayRefraction, 2);
RTB_CONST(kRayShadow, 3);
RTB_CONST(kRayKinds, 4);

// Values of the enums of rtb/scene.h, checked against them in C++.
#define RTB_MATERIAL_ID(name, id, json) RTB_CONST(kMaterial##name, id);
RTB_MATERIAL_TYPES(RTB_MATERIAL_ID)
#undef RTB_MATERIAL_ID
RTB_CONST(kPatternStripes, 1);
RTB_CONST(kLightDistant, 0);
RTB_CONST(kLightPoint, 1);
RTB_CONST(kOffsetRobust, 1);

// Local size of the compute path.
RTB_CONST(kWorkgroupX, 8);
RTB_CONST(kWorkgroupY, 8);

struct GpuMesh {
  uint firstTri;  // global index of the mesh's first triangle in the flat arrays
  uint material;
};

struct GpuMaterial {
  vec3 albedo;  // diffuse albedo or mirror tint
  uint type;
  uint pattern;
  float stripeCos, stripeSin, stripeScale;  // from rtb::stripeCosSin, so every engine agrees
  float ior;
#define RTB_GPU_MATERIAL_MEMBER(type, name, def) type name;
  RTB_MATERIAL_PARAMS(RTB_GPU_MATERIAL_MEMBER)
#undef RTB_GPU_MATERIAL_MEMBER
};
#ifndef __cplusplus
#define ShadingMaterial GpuMaterial  // what common/shading/scatter.glsl.h reads a hit's material from
#endif

struct GpuLight {
  vec3 direction;  // distant: travel direction
  uint type;
  vec3 position;   // point
  vec3 emission;   // colour * intensity, multiplied once on the host (one rounding, as on the CPU)
};

// Per-render constants (uniform buffer).
struct FrameParams {
  vec3 camPos;
  float tanHalfFov;  // computed in double and rounded, as the CPU integrator does
  vec3 camRight;
  float aspect;      // float(width) / float(height), divided on the host (exactly rounded)
  vec3 camUp;
  float bias;
  vec3 camBack;
  float minWeight;
  vec3 background;
  uint width;
  uint height;
  uint spp;
  uint maxDepth;
  uint seed;
  uint offsetMode;
  uint lightCount;
  uint traceX, traceY;  // the pixel kSpecTracePixel records
  uint traceCapacity;   // GpuRayRecords the trace buffer holds; rays beyond it are counted, not written
};

// Per-submit push constants: the rows and the sample range one submit traces, and the columns of
// the render's window (the whole width, or a --crop's): invocation x traces column colBegin + x.
struct BatchPush {
  uint rowBegin;
  uint rowEnd;
  uint sppBegin;
  uint sppEnd;
  uint colBegin;
  uint colEnd;
};

// What the pipeline path's closest-hit and miss shaders return (ray payload, location 0).
struct HitRecord {
  float t;        // < 0: miss
  uint mesh;      // instance custom index
  uint prim;      // primitive index within the mesh
  vec2 bary;      // weights of vertices 1 and 2
};

// One traced ray of the --trace-pixel pixel, in the order the integrator traces (rtb/ray_record.h).
RTB_CONST(kNoTriangle, 0xffffffffu);  // a miss, or a shadow ray
struct GpuRayRecord {
  vec3 origin;
  uint kind;          // kRay*
  vec3 direction;
  uint depth;
  vec3 weight;        // the path's throughput
  float t;            // hit t or a point light's shadow bound; < 0: none (miss, distant light)
  vec3 contribution;  // what this ray adds to the sample itself
  uint triangle;      // flat triangle index; kNoTriangle for misses and shadow rays
  float b1, b2;
  uint sampleIndex;
  uint occluded;      // shadow rays: 1 when the query found a caster
};
// The trace buffer: the number of rays the pixel traced, then as many records as fit.
RTB_CONST(kTraceHeaderBytes, 4);

#ifdef __cplusplus
#define RTB_CHECK_FEATURE_ID(name, id, test) static_assert(id < kSpecCountRays, "feature ids come first");
RTB_SCENE_FEATURES(RTB_CHECK_FEATURE_ID)
#undef RTB_CHECK_FEATURE_ID
static_assert(sizeof(GpuRayRecord) == 80 && offsetof(GpuRayRecord, sampleIndex) == 72);
static_assert(sizeof(GpuMesh) == 8);
#define RTB_GPU_MATERIAL_SIZE(type, name, def) +sizeof(type)
static_assert(sizeof(GpuMaterial) == 36 RTB_MATERIAL_PARAMS(RTB_GPU_MATERIAL_SIZE) && offsetof(GpuMaterial, ior) == 32);
#undef RTB_GPU_MATERIAL_SIZE
static_assert(sizeof(GpuLight) == 40 && offsetof(GpuLight, emission) == 28);
static_assert(sizeof(FrameParams) == 116 && offsetof(FrameParams, width) == 76);
static_assert(sizeof(BatchPush) == 24 && sizeof(BatchPush) % 4 == 0);
static_assert(sizeof(HitRecord) == 20);
}  // namespace rtb::gpu
#endif
#undef RTB_CONST

#endif
