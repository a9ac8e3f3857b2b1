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

// What shading needs of a hit: point p, geometric normal ng, shading normal n (normalized).
struct SurfacePoint {
  vec3r p;
  vec3r ng;
  vec3r n;
};

// The hit at t of the ray (o, d) on the triangle of vertices p0..p2 and vertex normals n0..n2.
// Only robust offsets read ng (spawnOrigin), so bias mode skips its normalize, and takes the point
// along the ray rather than from the barycentrics.
RTB_FN_HIT SurfacePoint surfacePoint(bool robust, vec3r o, vec3r d, real t, vec3r p0, vec3r p1, vec3r p2, vec3r n0,
                                 vec3r n1, vec3r n2, real b1, real b2) {
  SurfacePoint s;
  s.ng = robust ? normalize(cross(p1 - p0, p2 - p0)) : vec3r(real(0));
  s.p = robust ? interpolate3(p0, p1, p2, b1, b2) : o + d * t;
  s.n = normalize(interpolate3(n0, n1, n2, b1, b2));
  return s;
}

// Origin for a new ray leaving the surface towards dir. bias: p + n*bias*side, the side chosen
// by the caller per DESIGN §2; robust: ULP offset along ng turned towards dir.
RTB_FN_HIT vec3r spawnOrigin(SurfacePoint s, real side, vec3r dir, bool robust, real bias) {
  if (robust) return offsetRobust(s.p, dot(s.ng, dir) < real(0) ? -s.ng : s.ng);
  return offsetBias(s.p, s.n, side, bias);
}

#endif
