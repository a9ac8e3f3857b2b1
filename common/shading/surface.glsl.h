// Hit-point reconstruction and ray-origin offsets (DESIGN §2, "Offset modes").
// Barycentrics (b1, b2) weight vertices 1 and 2; vertex 0 gets 1 - b1 - b2.
#ifndef RTB_SHADING_SURFACE
#define RTB_SHADING_SURFACE

RTB_FN vec3r interpolate3(vec3r a0, vec3r a1, vec3r a2, real b1, real b2) {
  return a0 * (real(1) - b1 - b2) + a1 * b1 + a2 * b2;
}
RTB_FN vec2r interpolate2(vec2r a0, vec2r a1, vec2r a2, real b1, real b2) {
  return a0 * (real(1) - b1 - b2) + a1 * b1 + a2 * b2;
}

// Offset mode "bias": the lesson's constant epsilon along the normal n (side: +1 or -1).
RTB_FN vec3r offsetBias(vec3r p, vec3r n, real side, real bias) { return p + n * (bias * side); }

// Offset mode "robust": Waechter and Binder, "A Fast and Robust Method for Avoiding
// Self-Intersection", Ray Tracing Gems (2019), ch. 6. Moves p by a fixed number of ULPs along the
// geometric normal ng (already oriented towards the side the new ray leaves on); near the origin,
// where ULPs are tiny, by a small absolute distance instead. Published constants: origin 1/32,
// float scale 1/65536, int scale 256.
RTB_FN real offsetComponent(real p, real n) {
  realbits of = realbits(real(256) * n);
  real pi = bitsToReal(realToBits(p) + (p < real(0) ? -of : of));
  return abs(p) < real(1.0 / 32.0) ? p + real(1.0 / 65536.0) * n : pi;
}
RTB_FN vec3r offsetRobust(vec3r p, vec3r ng) {
  return vec3r(offsetComponent(p.x, ng.x), offsetComponent(p.y, ng.y), offsetComponent(p.z, ng.z));
}

#endif
