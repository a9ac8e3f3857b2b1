// Ceiling: no hit (closest-hit rays), or not occluded (shadow rays).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_tracing : require
#include "ceiling.glsl.h"

layout(location = 0) rayPayloadInEXT uvec2 g_answer;

void main() { g_answer = uvec2(floatBitsToUint(-1.0), kNoTriangle); }
