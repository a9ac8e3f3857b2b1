// Closest-hit query missed everything.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_scalar_block_layout : require
#include "../../common/shading/host_device.h"

layout(location = 0) rayPayloadInEXT HitRecord g_hit;

void main() { g_hit.t = -1.0; }
