// The secondary rays of mirror and dielectric hits (DESIGN §2), each with its path weight: the
// product of the tints and Fresnel weights above it, which the minWeight cut-off compares (0 traces
// every ray). Needs optics.glsl.h and surface.glsl.h.
#ifndef RTB_SHADING_SPECULAR
#define RTB_SHADING_SPECULAR

struct Branch {
  vec3r o;
  vec3r d;
  real weight;
  bool traced;  // false: no such ray (total internal reflection) or its weight is below minWeight
};

RTB_FN_HIT Branch branchTowards(bool exists, SurfacePoint s, vec3r dir, real side, real weight, real minWeight,
                            bool robust, real bias) {
  Branch b;
  b.d = dir;
  b.weight = weight;
  b.traced = exists && !(weight < minWeight);
  b.o = b.traced ? spawnOrigin(s, side, dir, robust, bias) : s.p;
  return b;
}

// A mirror of this tint, hit along d: the reflection leaves on the side d came from.
RTB_FN_HIT Branch mirrorBranch(vec3r d, SurfacePoint s, vec3r tint, real weight, real minWeight, bool robust,
                           real bias) {
  return branchTowards(true, s, reflectDir(d, s.n), dot(d, s.n) < real(0) ? real(1) : real(-1),
                       weight * max(tint.x, max(tint.y, tint.z)), minWeight, robust, bias);
}

// A dielectric's refraction (weight 1 - kr, through the surface; none when kr = 1) and its
// reflection (weight kr), from the interface f of the hit.
RTB_FN_HIT Branch refractionBranch(vec3r d, SurfacePoint s, Interface f, real weight, real minWeight, bool robust,
                               real bias) {
  return branchTowards(f.kr < real(1), s, f.refracted, dot(d, s.n) < real(0) ? real(-1) : real(1),
                       weight * (real(1) - f.kr), minWeight, robust, bias);
}
RTB_FN_HIT Branch dielectricReflectionBranch(vec3r d, SurfacePoint s, Interface f, real weight, real minWeight,
                                         bool robust, real bias) {
  return branchTowards(true, s, normalize(reflectDir(d, s.n)), dot(d, s.n) < real(0) ? real(1) : real(-1),
                       weight * f.kr, minWeight, robust, bias);
}

#endif
