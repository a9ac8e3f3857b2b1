// The ceiling benchmark's shaders (bench/micro/vulkan_ceiling.h): dumped rays in, one answer per ray
// out, nothing else, so their rate is what the driver's traversal allows on the engine's queries.
// Same TLAS, masks, flags and t bounds as the engine's traceClosest / traceOccluded.
#ifndef RTB_CEILING_GLSL_H
#define RTB_CEILING_GLSL_H
#extension GL_EXT_scalar_block_layout : require
#include "../../common/shading/host_device.h"

layout(set = 0, binding = 0) uniform accelerationStructureEXT tlas;
// Two vec4 per ray: origin and tMax, direction and 0.
layout(std430, set = 0, binding = 1) readonly buffer Rays { vec4 rays[]; };
// Per ray: closest hit (t bits, flat triangle) with kNoTriangle for a miss; shadow rays
// (0, kNoTriangle) when nothing occludes, (0, 0) when something does.
layout(std430, set = 0, binding = 2) writeonly buffer Answers { uvec2 answers[]; };
layout(std430, set = 0, binding = 3) readonly buffer FirstTri { uint firstTri[]; };  // by mesh

layout(push_constant) uniform CeilingPush {
  uint count;
  uint shadow;  // 1: the rays are shadow rays
} push;

const float kCeilTMin = 1.17549435e-38;  // the engine's kTMin
const float kCeilFar = 1.0e30;           // the engine's kFar

#endif
