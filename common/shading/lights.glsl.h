// One light's term at a diffuse hit (DESIGN §2): where its light travels, how much arrives, and
// the shadow query that decides whether it does. Needs material.glsl.h and surface.glsl.h.
#ifndef RTB_SHADING_LIGHTS
#define RTB_SHADING_LIGHTS

// A light as seen from a surface point: travel direction, irradiance e, distance tMax and the
// Lambert factor lam (the light faces the surface when lam > 0).
struct LightIncidence {
  vec3r travel;
  vec3r e;
  real tMax;
  real lam;
};

// emission = colour * intensity; a point light falls off with 1/(4 pi r^2), a distant one is at
// distance farT (the caller's "unbounded").
RTB_FN_HIT LightIncidence lightIncidence(bool point, vec3r position, vec3r direction, vec3r emission, real farT,
                                     SurfacePoint s) {
  LightIncidence li;
  li.travel = direction;
  li.e = emission;
  li.tMax = farT;
  if (point) {
    vec3r toP = s.p - position;
    real dist2 = dot(toP, toP);
    li.tMax = sqrt(dist2);
    li.travel = toP / li.tMax;
    li.e *= pointFalloff(dist2);
  }
  li.lam = lambert(s.n, li.travel);
  return li;
}

// The shadow query towards a light that faces the surface, and what it adds when unoccluded.
// A point light bounds the query by its distance from the offset origin, not from the hit.
struct ShadowRay {
  vec3r o;
  vec3r d;
  real tMax;
  vec3r contrib;
};
RTB_FN_HIT ShadowRay shadowRay(SurfacePoint s, LightIncidence li, bool point, vec3r position, vec3r albedo, bool robust,
                           real bias) {
  ShadowRay q;
  q.o = spawnOrigin(s, real(1), -li.travel, robust, bias);
  q.d = -li.travel;
  q.tMax = point ? length(position - q.o) : li.tMax;
  q.contrib = albedo * li.e * li.lam;
  return q;
}

#endif
