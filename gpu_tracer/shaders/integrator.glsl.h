// The Whitted integrator of DESIGN §2 for the GPU, shared by the ray-query compute shader and the
// ray-tracing-pipeline raygen shader. The per-hit math is common/shading/'s, as in
// cpu_tracer/integrator.h, with the same counting and branch order. GLSL has no recursion, so
// trace() becomes a loop over one path and a stack of pending branches (a dielectric's reflection
// waits while its refraction subtree is traced, as the recursive version does); each path carries
// its throughput (the product of the tints and Fresnel weights above it) and adds throughput *
// local radiance.
//
// The including shader defines, after this file:
//   bool traceClosest(vec3 o, vec3 d, out HitRecord hit);     // closest hit, t in (0, inf), all instances
//   bool traceOccluded(vec3 o, vec3 d, float tMax);           // any shadow caster in (0, tMax)
// and calls accumulatePixel(i, j) from main(), then flushRayCounters() from every invocation.
#ifndef RTB_GPU_INTEGRATOR
#define RTB_GPU_INTEGRATOR

#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_scalar_block_layout : require
#extension GL_EXT_ray_query : enable

#include "../../common/shading/host_device.h"
#include "../../common/shading/prelude.glsl.h"
#include "../../common/shading/pcg.glsl.h"
#include "../../common/shading/shading.glsl.h"

// kHasMirror ... kHasStripes: the scene's features.
#define RTB_SPEC_HAS(name, id, test) layout(constant_id = kSpec##name) const bool kHas##name = true;
RTB_SCENE_FEATURES(RTB_SPEC_HAS)
#undef RTB_SPEC_HAS
// The features as the material dispatch takes them (kFeature<Name> bits); folded once specialized.
#define RTB_SPEC_MASK_BIT(name, id, test) | (kHas##name ? kFeature##name : 0u)
const uint kFeatureMask = 0u RTB_SCENE_FEATURES(RTB_SPEC_MASK_BIT);
#undef RTB_SPEC_MASK_BIT
layout(constant_id = kSpecCountRays) const bool kCountRays = true;
layout(constant_id = kSpecStackSize) const uint kStackSize = 1u;
// Debug paths, off in every normal render: the constants fold the branches away when the pipeline
// is specialized, so a render without --trace-pixel and --cost-image runs the code it ran before.
layout(constant_id = kSpecTracePixel) const bool kTracePixel = false;
layout(constant_id = kSpecCostImage) const bool kCostImage = false;

layout(set = 0, binding = kBindingTlas) uniform accelerationStructureEXT tlas;
layout(set = 0, binding = kBindingFrame, scalar) uniform FrameBlock { FrameParams frame; };
layout(set = 0, binding = kBindingPositions, scalar) readonly buffer PositionBlock { vec3 positions[]; };
layout(set = 0, binding = kBindingNormals, scalar) readonly buffer NormalBlock { vec3 normals[]; };
layout(set = 0, binding = kBindingUvs, scalar) readonly buffer UvBlock { vec2 uvs[]; };
layout(set = 0, binding = kBindingMeshes, scalar) readonly buffer MeshBlock { GpuMesh meshes[]; };
layout(set = 0, binding = kBindingMaterials, scalar) readonly buffer MaterialBlock { GpuMaterial materials[]; };
layout(set = 0, binding = kBindingLights, scalar) readonly buffer LightBlock { GpuLight lights[]; };
layout(set = 0, binding = kBindingAccum, scalar) buffer AccumBlock { float accum[]; };
layout(set = 0, binding = kBindingCounters, scalar) buffer CounterBlock { uint counters[]; };
layout(set = 0, binding = kBindingTrace, scalar) buffer TraceBlock {
  uint traceCount;
  GpuRayRecord traceRays[];
};
layout(set = 0, binding = kBindingCost, scalar) buffer CostBlock { uint costRays[]; };
layout(push_constant, scalar) uniform BatchBlock { BatchPush batch; };

// The CPU's infinite tMax, kept finite (and far from FLT_MAX, so traversal arithmetic on it
// cannot overflow): larger than any scene distance.
const float kFar = 1.0e30;
// The contract's hits are t in (0, tMax), as the CPU intersectors test; Vulkan accepts t >= tMin, so
// tMin = 0 would accept a hit at the ray's origin. The smallest normal float, not a denormal, which
// a device may flush to zero.
const float kTMin = 1.17549435e-38;

bool traceClosest(vec3 o, vec3 d, out HitRecord hit);
bool traceOccluded(vec3 o, vec3 d, float tMax);

uint g_rays[kRayKinds] = uint[](0u, 0u, 0u, 0u);

void countRay(uint kind) {
  if (kCountRays || kCostImage) g_rays[kind] += 1u;
}

// --trace-pixel: only the invocation of the traced pixel writes, so plain stores suffice.
bool g_tracing = false;
uint g_sample = 0u;

// Appends a record (its contribution added later by addContribution); returns its position.
uint recordRay(uint kind, uint depth, vec3 o, vec3 d, vec3 weight, float t, uint occluded, vec3 contribution) {
  const uint idx = traceCount;
  traceCount = idx + 1u;
  if (idx < frame.traceCapacity)
    traceRays[idx] = GpuRayRecord(o, kind, d, depth, weight, t, contribution, kNoTriangle, 0.0, 0.0, g_sample, occluded);
  return idx;
}
void addContribution(uint idx, vec3 c) {
  if (idx < frame.traceCapacity) traceRays[idx].contribution += c;
}

// One pending branch (or the path's current ray): a ray still to trace and the weights its
// radiance is scaled by.
struct PendingRay {
  vec3 o;
  vec3 d;
  vec3 throughput;
  float weight;  // scalar path weight for the minWeight cut-off
  uint depth;
  uint kind;
};
PendingRay g_stack[kStackSize];

// Child c of a hit reached with this throughput at this depth, as a pending branch.
PendingRay pendingChild(Scatter sc, uint c, vec3 throughput, uint depth) {
  return PendingRay(sc.child[c].o, sc.child[c].d, throughput * scatterFactor(sc, c), sc.child[c].weight, depth + 1u,
                    scatterRefracts(sc, c) ? kRayRefraction : kRayReflection);
}

// The albedo of a diffuse hit at triangle t3 with barycentric weights (b1, b2).
vec3 diffuseAlbedo(GpuMaterial m, uint t3, float b1, float b2) {
  vec3 albedo = m.albedo;
  if (kHasStripes && m.pattern == kPatternStripes) {
    const vec2 uv = interpolate2(uvs[t3], uvs[t3 + 1u], uvs[t3 + 2u], b1, b2);
    albedo *= stripes(uv, m.stripeCos, m.stripeSin, m.stripeScale);
  }
  return albedo;
}

// A diffuse hit's radiance: its unoccluded lights' terms, each found by a shadow query.
vec3 diffuseRadiance(SurfacePoint s, vec3 albedo, bool robust, bool record, uint depth, vec3 throughput) {
  vec3 sum = vec3(0.0);
  if (!kHasLights) return sum;
  for (uint l = 0u; l < frame.lightCount; ++l) {
    const GpuLight light = lights[l];
    const bool point = kHasPointLight && light.type == kLightPoint;
    const LightIncidence li = lightIncidence(point, light.position, light.direction, light.emission, kFar, s);
    if (!(li.lam > 0.0)) continue;
    countRay(kRayShadow);
    const ShadowRay q = shadowRay(s, li, point, light.position, albedo, robust, frame.bias);
    const bool occluded = traceOccluded(q.o, q.d, q.tMax);
    if (record)
      recordRay(kRayShadow, depth, q.o, q.d, throughput, point ? q.tMax : -1.0, occluded ? 1u : 0u,
                occluded ? vec3(0.0) : throughput * q.contrib);
    if (occluded) continue;
    sum += q.contrib;
  }
  return sum;
}

// --trace-pixel: the hit of record rec.
void recordHit(uint rec, float t, uint tri, float b1, float b2) {
  if (rec >= frame.traceCapacity) return;
  traceRays[rec].t = t;
  traceRays[rec].triangle = tri;
  traceRays[rec].b1 = b1;
  traceRays[rec].b2 = b2;
}

// One hit's part of the path p: adds its local radiance to color and, where a specular hit
// continues the path, moves p to its first child (pushing the others); false where the path ends.
bool shadeHit(inout PendingRay p, HitRecord hit, bool record, uint rec, inout vec3 color, inout uint sp) {
  const uint tri = meshes[hit.mesh].firstTri + hit.prim;
  const uint t3 = tri * 3u;
  const float b1 = hit.bary.x, b2 = hit.bary.y;
  if (record) recordHit(rec, hit.t, tri, b1, b2);
  const bool robust = frame.offsetMode == kOffsetRobust;
  const SurfacePoint s = surfacePoint(robust, p.o, p.d, hit.t, positions[t3], positions[t3 + 1u], positions[t3 + 2u],
                                      normals[t3], normals[t3 + 1u], normals[t3 + 2u], b1, b2);
  const GpuMaterial m = materials[meshes[hit.mesh].material];
  const Scatter sc =
      scatter(m, p.d, s, p.weight, p.depth, frame.maxDepth, frame.minWeight, robust, frame.bias, kFeatureMask);
  if (sc.type == kScatterDiffuse) {
    color += p.throughput * diffuseRadiance(s, diffuseAlbedo(m, t3, b1, b2), robust, record, p.depth, p.throughput);
    return false;
  }
  if (sc.pastDepth) {
    // trace() at depth > max_depth returns the background, uncounted.
    for (uint c = sc.first; c < sc.end; ++c) {
      const vec3 add = p.throughput * scatterFactor(sc, c) * frame.background;
      color += add;
      if (record) addContribution(rec, add);
    }
    return false;
  }
  if (sc.end == sc.first) return false;
  // The first child continues this path (a dielectric's refraction, DESIGN §2); the others wait on
  // the stack (at most one entry per depth level, so kStackSize = max_depth suffices).
  for (uint c = sc.end - 1u; c > sc.first; --c) g_stack[sp++] = pendingChild(sc, c, p.throughput, p.depth);
  p = pendingChild(sc, sc.first, p.throughput, p.depth);
  return true;
}

// Radiance along one camera ray: trace(o, d, 0) of the recursive integrator.
vec3 traceSample(vec3 o, vec3 d) {
  vec3 color = vec3(0.0);
  PendingRay p = PendingRay(o, d, vec3(1.0), 1.0, 0u, kRayPrimary);
  uint sp = 0u;
  for (;;) {
    // Here depth <= maxDepth always: deeper children add the background without being traced.
    countRay(p.kind);
    HitRecord hit;
    const bool found = traceClosest(p.o, p.d, hit);
    const bool record = kTracePixel && g_tracing;
    uint rec = 0u;
    if (record) rec = recordRay(p.kind, p.depth, p.o, p.d, p.throughput, -1.0, 0u, vec3(0.0));
    bool continues = false;
    if (!found) {
      color += p.throughput * frame.background;
      if (record) addContribution(rec, p.throughput * frame.background);
    } else {
      continues = shadeHit(p, hit, record, rec, color, sp);
    }
    if (!continues) {
      if (sp == 0u) break;
      p = g_stack[--sp];
    }
  }
  return color;
}

// Adds samples [batch.sppBegin, batch.sppEnd) of pixel (i, j) to its running sum; the host divides
// by spp at the end, so the mean is formed as the CPU engines form it.
void accumulatePixel(uint i, uint j) {
  const uint pixel = j * frame.width + i;
  vec3 sum = vec3(accum[3u * pixel], accum[3u * pixel + 1u], accum[3u * pixel + 2u]);
  g_tracing = kTracePixel && i == frame.traceX && j == frame.traceY;
  for (uint k = batch.sppBegin; k < batch.sppEnd; ++k) {
    g_sample = k;
    const vec2 off = sampleOffset(pixel, k, frame.seed, frame.spp);
    const vec3 c = cameraSpaceDir(i, j, off, frame.width, frame.height, frame.tanHalfFov, frame.aspect);
    const vec3 d = primaryDir(c, frame.camRight, frame.camUp, frame.camBack);
    sum += traceSample(frame.camPos, d);
  }
  accum[3u * pixel] = sum.x;
  accum[3u * pixel + 1u] = sum.y;
  accum[3u * pixel + 2u] = sum.z;
  // One invocation per pixel: g_rays holds this pixel's rays of this submit.
  if (kCostImage) costRays[pixel] += g_rays[0] + g_rays[1] + g_rays[2] + g_rays[3];
}

// 64-bit counters from 32-bit atomics: the low word's wrap-around carries into the high word.
void addRays(uint kind, uint n) {
  const uint old = atomicAdd(counters[2u * kind], n);
  if (old + n < old) atomicAdd(counters[2u * kind + 1u], 1u);
}

// Called by every invocation (also those outside the image) in uniform control flow. With
// RTB_SUBGROUP_COUNT, one atomic per subgroup and kind instead of one per invocation.
void flushRayCounters() {
  if (!kCountRays) return;
  for (uint k = 0u; k < kRayKinds; ++k) {
#ifdef RTB_SUBGROUP_COUNT
    const uint total = subgroupAdd(g_rays[k]);
    if (subgroupElect() && total != 0u) addRays(k, total);
#else
    if (g_rays[k] != 0u) addRays(k, g_rays[k]);
#endif
  }
}

#endif
