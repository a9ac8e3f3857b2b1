// Returns the hit record; all shading happens in raygen.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_scalar_block_layout : require
#include "../../common/shading/host_device.h"

layout(location = 0) rayPayloadInEXT HitRecord g_hit;
hitAttributeEXT vec2 g_bary;

void main() {
  g_hit.t = gl_HitTEXT;
  g_hit.mesh = uint(gl_InstanceCustomIndexEXT);
  g_hit.prim = uint(gl_PrimitiveID);
  g_hit.bary = g_bary;
}
