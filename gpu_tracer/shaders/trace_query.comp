// Query path: one invocation per pixel, closest hits and shadow queries with VK_KHR_ray_query.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_query : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#define RTB_SUBGROUP_COUNT 1
#include "integrator.glsl.h"

layout(local_size_x = kWorkgroupX, local_size_y = kWorkgroupY, local_size_z = 1) in;

bool traceClosest(vec3 o, vec3 d, out HitRecord hit) {
  rayQueryEXT rq;
  rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, kMaskAll, o, kTMin, d, kFar);
  while (rayQueryProceedEXT(rq)) {
  }
  if (rayQueryGetIntersectionTypeEXT(rq, true) == gl_RayQueryCommittedIntersectionNoneEXT) {
    hit.t = -1.0;
    return false;
  }
  hit.t = rayQueryGetIntersectionTEXT(rq, true);
  hit.mesh = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
  hit.prim = uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true));
  hit.bary = rayQueryGetIntersectionBarycentricsEXT(rq, true);
  return true;
}

bool traceOccluded(vec3 o, vec3 d, float tMax) {
  rayQueryEXT rq;
  rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsTerminateOnFirstHitEXT,
                        kMaskShadowCaster, o, kTMin, d, tMax);
  while (rayQueryProceedEXT(rq)) {
  }
  return rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionNoneEXT;
}

void main() {
  const uint i = batch.colBegin + gl_GlobalInvocationID.x;
  const uint j = batch.rowBegin + gl_GlobalInvocationID.y;
  if (i < batch.colEnd && j < batch.rowEnd) accumulatePixel(i, j);
  flushRayCounters();
}
