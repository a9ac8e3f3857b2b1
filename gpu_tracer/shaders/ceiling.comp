// Ceiling, ray-query path: one invocation per dumped ray, 64 to a workgroup, the groups laid out in
// 2D when there are more than a dispatch's x dimension allows.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_query : require
#include "ceiling.glsl.h"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

void main() {
  const uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 64u + gl_LocalInvocationID.x;
  if (i >= push.count) return;
  const vec4 a = rays[2 * i], b = rays[2 * i + 1];
  const bool shadow = push.shadow != 0u;
  rayQueryEXT rq;
  if (shadow)
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsTerminateOnFirstHitEXT, kMaskShadowCaster,
                          a.xyz, kCeilTMin, b.xyz, a.w);
  else
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, kMaskAll, a.xyz, kCeilTMin, b.xyz, kCeilFar);
  while (rayQueryProceedEXT(rq)) {
  }
  const bool hit = rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionNoneEXT;
  if (shadow) {
    answers[i] = uvec2(0u, hit ? 0u : kNoTriangle);
  } else if (!hit) {
    answers[i] = uvec2(floatBitsToUint(-1.0), kNoTriangle);
  } else {
    const uint mesh = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
    answers[i] = uvec2(floatBitsToUint(rayQueryGetIntersectionTEXT(rq, true)),
                       firstTri[mesh] + uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true)));
  }
}
