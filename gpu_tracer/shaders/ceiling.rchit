// Ceiling: the hit's t and flat triangle index, nothing else.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_tracing : require
#include "ceiling.glsl.h"

layout(location = 0) rayPayloadInEXT uvec2 g_answer;

void main() { g_answer = uvec2(floatBitsToUint(gl_HitTEXT), firstTri[gl_InstanceCustomIndexEXT] + gl_PrimitiveID); }
