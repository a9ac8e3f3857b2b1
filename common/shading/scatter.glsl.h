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
#undef RTB_SCATTER_CONST
// The material ids of RTB_MATERIAL_TYPES (scene_features.glsl.h); GLSL has them from host_device.h.
#ifdef __cplusplus
#define RTB_MATERIAL_ID(name, id, json) inline constexpr uint kMaterial##name = id;
RTB_MATERIAL_TYPES(RTB_MATERIAL_ID)
#undef RTB_MATERIAL_ID
#endif

// A hit's child rays in the order the recursion traces them (a dielectric's refraction first),
// only those traced (minWeight cut, total internal reflection). pastDepth: they are deeper than
// max_depth, so each answers the background without being traced or counted.
struct Scatter {
  uint type;
  uint n;
  bool pastDepth;
  Branch child[2];
  bool refracts[2];  // the child's kind: refraction, else reflection
  vec3r factor[2];   // what the child's radiance is scaled by: the tint, 1 - kr or kr
  vec3r tint;        // mirror
  real kr;           // dielectric
};

// The hit of a ray along d of path weight `weight` at depth `depth` on a material of this type
// (kMaterial* / rtb::MaterialType), tint albedo and index ior; has* say which materials the
// engine compiled in (constants, so the other cases fold away).
RTB_FN_HIT Scatter scatter(uint type, vec3r albedo, real ior, vec3r d, SurfacePoint s, real weight, uint depth,
                           uint maxDepth, real minWeight, bool robust, real bias, bool hasMirror,
                           bool hasDielectric) {
  Scatter sc;
  sc.type = kScatterBackground;
  sc.n = 0u;
  sc.pastDepth = depth + 1u > maxDepth;
  sc.tint = albedo;
  sc.kr = real(0);
  if (type == kMaterialDiffuse) {
    sc.type = kScatterDiffuse;
  } else if (type == kMaterialMirror && hasMirror) {
    sc.type = kScatterMirror;
    sc.child[0] = mirrorBranch(d, s, albedo, weight, minWeight, robust, bias);
    sc.refracts[0] = false;
    sc.factor[0] = albedo;
    sc.n = sc.child[0].traced ? 1u : 0u;
  } else if (type == kMaterialDielectric && hasDielectric) {
    sc.type = kScatterDielectric;
    Interface f = dielectricInterface(d, s.n, ior);
    sc.kr = f.kr;
    Branch refr = refractionBranch(d, s, f, weight, minWeight, robust, bias);
    Branch refl = dielectricReflectionBranch(d, s, f, weight, minWeight, robust, bias);
    // The refraction first when traced; the reflection after it (or first without it).
    sc.child[0] = refr.traced ? refr : refl;
    sc.refracts[0] = refr.traced;
    sc.factor[0] = refr.traced ? vec3r(real(1) - f.kr) : vec3r(f.kr);
    sc.child[1] = refl;
    sc.refracts[1] = false;
    sc.factor[1] = vec3r(f.kr);
    sc.n = (refr.traced ? 1u : 0u) + (refl.traced ? 1u : 0u);
  }
  return sc;
}

// The radiance of a mirror or dielectric hit from its children's, r0 and r1 (child 0 and 1); the
// background for a material not compiled in. The recursion and the packet tracers combine this way;
// the GPU loop carries the same factors down its path as throughput instead.
RTB_FN_HIT vec3r combineChildren(Scatter sc, vec3r r0, vec3r r1, vec3r background) {
  if (sc.type == kScatterMirror) return sc.n > 0u ? sc.tint * r0 : vec3r(real(0));
  if (sc.type != kScatterDielectric) return background;
  // Child 0 is the refraction when it is traced; the reflection is the other (or the only) one.
  bool haveRefr = sc.n > 0u && sc.refracts[0];
  vec3r refr = haveRefr ? r0 : vec3r(real(0));
  vec3r refl = sc.n > (haveRefr ? 1u : 0u) ? (haveRefr ? r1 : r0) : vec3r(real(0));
  return refl * sc.kr + refr * (real(1) - sc.kr);
}

#endif
