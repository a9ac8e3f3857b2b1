// The one material dispatch of every engine (DESIGN §3): what a hit of each material does, for
// the CPU integrator's recursion, the Embree packet wavefront and the GPU loop alike. A diffuse
// hit's term comes from its shadow queries (the caller casts them: how it finds hits is its own);
// a mirror's or dielectric's from its child rays, returned here with the factors that scale their
// radiance, and the depth cut. Needs optics.glsl.h and specular.glsl.h.
#ifndef RTB_SHADING_SCATTER
#define RTB_SHADING_SCATTER

#ifdef __cplusplus
#define RTB_SCATTER_CONST(name, value) inline constexpr uint name = value
#else
#define RTB_SCATTER_CONST(name, value) const uint name = value
#endif
// What answers a hit: the background (its material is not compiled in), its diffuse term, or its
// children combined as tint * reflection (mirror) or kr * reflection + (1 - kr) * refraction.
RTB_SCATTER_CONST(kScatterBackground, 0u);
RTB_SCATTER_CONST(kScatterDiffuse, 1u);
RTB_SCATTER_CONST(kScatterMirror, 2u);
RTB_SCATTER_CONST(kScatterDielectric, 3u);
// The material ids of RTB_MATERIAL_TYPES (scene_features.glsl.h); GLSL has them from host_device.h.
#ifdef __cplusplus
#define RTB_MATERIAL_ID(name, id, json) inline constexpr uint kMaterial##name = id;
RTB_MATERIAL_TYPES(RTB_MATERIAL_ID)
#undef RTB_MATERIAL_ID
#endif
// A bit per scene feature, 1 << id (RTB_SCENE_FEATURES): which materials an engine compiled in.
#define RTB_FEATURE_MASK_BIT(name, id, test) RTB_SCATTER_CONST(kFeature##name, 1u << id);
RTB_SCENE_FEATURES(RTB_FEATURE_MASK_BIT)
#undef RTB_FEATURE_MASK_BIT
#undef RTB_SCATTER_CONST

// A hit's child rays: slots [first, end) of child, in the order the recursion traces them (a
// dielectric's refraction in slot 0, its reflection in slot 1; a mirror's reflection in slot 0),
// only those traced (minWeight cut, total internal reflection). pastDepth: they are deeper than
// max_depth, so each answers the background without being traced or counted.
struct Scatter {
  uint type;
  uint first;
  uint end;
  bool pastDepth;
  Branch child[2];
  vec3r tint;  // mirror, conductor
  real kr;     // dielectric
};

// Whether slot c is a refraction (else a reflection), and what its radiance is scaled by.
RTB_FN_HIT bool scatterRefracts(RTB_IN(Scatter) sc, uint c) { return sc.type == kScatterDielectric && c == 0u; }
RTB_FN_HIT vec3r scatterFactor(RTB_IN(Scatter) sc, uint c) {
  if (sc.type != kScatterDielectric) return sc.tint;
  return vec3r(c == 0u ? real(1) - sc.kr : sc.kr);
}

// Unpolarized reflectance of a conductor of complex index eta + i k (the outside's index 1) at
// incidence cosine c, from the exact Fresnel equations for an absorbing medium (Born and Wolf,
// "Principles of Optics", 7th ed., section 14.2; the a, b form of S. Lagarde, "Memo on Fresnel
// equations", 2013): a^2 + b^2 = sqrt((eta^2 - k^2 - sin^2)^2 + 4 eta^2 k^2),
// a^2 = (a^2 + b^2 + eta^2 - k^2 - sin^2) / 2, Rs = (a^2 + b^2 - 2 a c + c^2) / (a^2 + b^2 + 2 a c + c^2),
// Rp = Rs (c^2 (a^2 + b^2) - 2 a c sin^2 + sin^4) / (c^2 (a^2 + b^2) + 2 a c sin^2 + sin^4). At c = 1
// it is ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2); at c = 0 it is 1. k > 0 (the loaders check it)
// keeps every denominator positive.
RTB_FN real conductorFresnel(real c, real eta, real k) {
  real c2 = c * c;
  real s2 = real(1) - c2;
  real t = eta * eta - k * k - s2;
  real ab2 = sqrt(t * t + real(4) * eta * eta * k * k);
  real a = sqrt(max(real(0), real(0.5) * (ab2 + t)));
  real rs = (ab2 - real(2) * a * c + c2) / (ab2 + real(2) * a * c + c2);
  real rp = rs * (c2 * ab2 - real(2) * a * c * s2 + s2 * s2) / (c2 * ab2 + real(2) * a * c * s2 + s2 * s2);
  return real(0.5) * (rs + rp);
}
RTB_FN vec3r conductorReflectance(vec3r d, vec3r n, vec3r eta, vec3r k) {
  real c = min(abs(dot(d, n)) / length(d), real(1));
  return vec3r(conductorFresnel(c, eta.x, k.x), conductorFresnel(c, eta.y, k.y), conductorFresnel(c, eta.z, k.z));
}

// The hit of a ray along d of path weight `weight` at depth `depth` on material m; `features`
// (kFeature* bits) says which materials the engine compiled in: a constant, so the other cases
// fold away.
// The dispatch of a hit that is not diffuse (cpu_tracer/integrator.h may keep it out of line, per
// feature set, so that `features` still folds).
RTB_FN_HIT Scatter specularScatter(RTB_IN(ShadingMaterial) m, vec3r d, RTB_IN(SurfacePoint) s, real weight, uint depth,
                                     uint maxDepth, real minWeight, bool robust, real bias, uint features) {
  const uint type = uint(m.type);
  Scatter sc;
  sc.type = kScatterBackground;
  sc.first = 0u;
  sc.end = 0u;
  sc.pastDepth = depth + 1u > maxDepth;
  if (type == kMaterialMirror && (features & kFeatureMirror) != 0u) {
    sc.type = kScatterMirror;
    sc.tint = vec3r(m.albedo);
    sc.child[0] = mirrorBranch(d, s, sc.tint, weight, minWeight, robust, bias);
    sc.end = sc.child[0].traced ? 1u : 0u;
  } else if (type == kMaterialConductor && (features & kFeatureConductor) != 0u) {
    // A mirror whose tint is its Fresnel reflectance, per channel (albedo is not used).
    sc.type = kScatterMirror;
    sc.tint = conductorReflectance(d, s.n, vec3r(m.eta), vec3r(m.k));
    sc.child[0] = mirrorBranch(d, s, sc.tint, weight, minWeight, robust, bias);
    sc.end = sc.child[0].traced ? 1u : 0u;
  } else if (type == kMaterialDielectric && (features & kFeatureDielectric) != 0u) {
    sc.type = kScatterDielectric;
    Interface f = dielectricInterface(d, s.n, real(m.ior));
    sc.kr = f.kr;
    sc.child[0] = refractionBranch(d, s, f, weight, minWeight, robust, bias);
    sc.child[1] = dielectricReflectionBranch(d, s, f, weight, minWeight, robust, bias);
    // The traced slots are contiguous: [0, 2), [0, 1), [1, 2) or none.
    sc.first = sc.child[0].traced ? 0u : 1u;
    sc.end = sc.child[1].traced ? 2u : (sc.child[0].traced ? 1u : 0u);
    if (sc.end == 0u) sc.first = 0u;
  }
  return sc;
}
RTB_FN_HIT Scatter diffuseScatter() {
  Scatter sc;
  sc.type = kScatterDiffuse;
  sc.first = 0u;
  sc.end = 0u;
  return sc;
}
RTB_FN_HIT Scatter scatter(RTB_IN(ShadingMaterial) m, vec3r d, RTB_IN(SurfacePoint) s, real weight, uint depth, uint maxDepth,
                           real minWeight, bool robust, real bias, uint features) {
  if (uint(m.type) != kMaterialDiffuse)
    return specularScatter(m, d, s, weight, depth, maxDepth, minWeight, robust, bias, features);
  return diffuseScatter();
}

// The radiance of a mirror or dielectric hit from its children's, r0 and r1 (slots 0 and 1); the
// background for a material not compiled in. The recursion and the packet tracers combine this way;
// the GPU loop carries the same factors down its path as throughput instead.
RTB_FN_HIT vec3r combineChildren(RTB_IN(Scatter) sc, vec3r r0, vec3r r1, vec3r background) {
  if (sc.type == kScatterMirror) return sc.end > 0u ? sc.tint * r0 : vec3r(real(0));
  if (sc.type != kScatterDielectric) return background;
  vec3r refr = sc.first == 0u && sc.end > 0u ? r0 : vec3r(real(0));
  vec3r refl = sc.end == 2u ? r1 : vec3r(real(0));
  return refl * sc.kr + refr * (real(1) - sc.kr);
}

#endif
