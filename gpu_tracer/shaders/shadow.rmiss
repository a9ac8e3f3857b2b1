// Shadow ray reached the light: no caster in (0, tMax).
#version 460
#extension GL_EXT_ray_tracing : require

layout(location = 1) rayPayloadInEXT uint g_occluded;

void main() { g_occluded = 0u; }
