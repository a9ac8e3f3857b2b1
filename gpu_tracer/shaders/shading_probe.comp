// Evaluates the shared contract math (common/shading/) on the GPU for a table of inputs, so a test
// can hold the GLSL versions to the same edge-case tables and error bounds as the C++ ones
// (gpu_tracer/shading_probe_test.cpp). One invocation per record.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "../../common/shading/prelude.glsl.h"
#include "../../common/shading/pcg.glsl.h"
#include "../../common/shading/optics.glsl.h"
#include "../../common/shading/surface.glsl.h"

layout(local_size_x = 64) in;

struct ProbeIn {
  vec4 dIor;    // incoming direction, ior
  vec4 nEta;    // normal, eta for transmittedCos2
  vec4 pCos;    // point for offsetRobust, cos i for transmittedCos2
  uvec4 hash;   // pixel, sample index, seed, spp
};
struct ProbeOut {
  vec4 kr;         // dielectricInterface kr, fresnel, transmittedCos2, 0
  vec4 refracted;  // dielectricInterface direction
  vec4 reflected;
  vec4 robust;     // offsetRobust(p, n)
  uvec4 hash;      // pcgHash(pixel), sampleHash, bits of sampleOffset x and y
};
layout(std430, binding = 0) readonly buffer Inputs { ProbeIn inputs[]; };
layout(std430, binding = 1) writeonly buffer Outputs { ProbeOut outputs[]; };
layout(push_constant) uniform Push { uint count; } push;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= push.count) return;
  ProbeIn r = inputs[i];
  vec3 d = r.dIor.xyz, n = r.nEta.xyz;
  Interface f = dielectricInterface(d, n, r.dIor.w);
  ProbeOut o;
  o.kr = vec4(f.kr, fresnel(d, n, r.dIor.w), transmittedCos2(r.nEta.w, r.pCos.w), 0.0);
  o.refracted = vec4(f.refracted, 0.0);
  o.reflected = vec4(reflectDir(d, n), 0.0);
  o.robust = vec4(offsetRobust(r.pCos.xyz, n), 0.0);
  vec2 s = sampleOffset(r.hash.x, r.hash.y, r.hash.z, r.hash.w);
  o.hash = uvec4(pcgHash(r.hash.x), sampleHash(r.hash.x, r.hash.y, r.hash.z), floatBitsToUint(s.x), floatBitsToUint(s.y));
  outputs[i] = o;
}
