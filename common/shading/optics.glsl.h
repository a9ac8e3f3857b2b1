// Reflection, refraction and unpolarized Fresnel, with the Scratchapixel lesson's conventions:
// d is the incoming direction, n the surface normal (either side), ior the material's index with
// the outside at 1. The normal's orientation selects the side: dot(d, n) < 0 means entering.
#ifndef RTB_SHADING_OPTICS
#define RTB_SHADING_OPTICS

RTB_FN_HIT vec3r reflectDir(vec3r d, vec3r n) { return d - real(2) * dot(d, n) * n; }

// cos^2 of the transmitted angle for relative index eta = n_i / n_t and incident cosine cosi:
// 1 - eta^2 sin^2(i), evaluated as (1 - eta^2) + eta^2 cos^2(i). That form keeps its precision at
// grazing incidence and for eta near 1, where 1 - eta^2 (1 - cos^2) cancels catastrophically.
// Negative past the critical angle. Fresnel and refraction both use it, so they agree on TIR.
RTB_FN real transmittedCos2(real eta, real cosi) { return (real(1) - eta * eta) + eta * eta * cosi * cosi; }

// Refracted direction (not normalized), or the zero vector on total internal reflection.
RTB_FN vec3r refractDir(vec3r d, vec3r n, real ior) {
  real cosi = clamp(dot(d, n), real(-1), real(1));
  real etai = real(1);
  real etat = ior;
  vec3r nn = n;
  if (cosi < real(0)) {
    cosi = -cosi;
  } else {
    etai = ior;
    etat = real(1);
    nn = -n;
  }
  real eta = etai / etat;
  real k = transmittedCos2(eta, cosi);
  if (k < real(0)) return vec3r(real(0));
  return eta * d + (eta * cosi - sqrt(k)) * nn;
}

// Fraction of light reflected, kr in [0, 1]; 1 on total internal reflection (the transmitted
// fraction is 1 - kr). Unpolarized: the mean of the s and p reflectances (Fresnel equations).
RTB_FN real fresnel(vec3r d, vec3r n, real ior) {
  real cosi = clamp(dot(d, n), real(-1), real(1));
  real etai = real(1);
  real etat = ior;
  if (cosi > real(0)) {
    etai = ior;
    etat = real(1);
  }
  if (etai == etat) return real(0);  // no interface: nothing is reflected
  real k = transmittedCos2(etai / etat, cosi);
  if (k <= real(0)) return real(1);  // total internal reflection (k == 0: exactly critical)
  real cost = sqrt(k);
  cosi = abs(cosi);
  real ds = etat * cosi + etai * cost;
  real dp = etai * cosi + etat * cost;
  if (ds <= real(0) || dp <= real(0)) return real(1);
  real rs = (etat * cosi - etai * cost) / ds;
  real rp = (etai * cosi - etat * cost) / dp;
  return clamp((rs * rs + rp * rp) * real(0.5), real(0), real(1));
}

// Fresnel and refraction decided together, so they always agree on total internal reflection
// (near the critical angle the two tests can round differently): when no refracted direction
// exists, kr is 1; otherwise the direction is normalized.
struct Interface {
  real kr;
  vec3r refracted;
};
RTB_FN Interface dielectricInterface(vec3r d, vec3r n, real ior) {
  Interface r;
  r.kr = fresnel(d, n, ior);
  r.refracted = refractDir(d, n, ior);
  real len2 = dot(r.refracted, r.refracted);
  if (r.kr >= real(1) || !(len2 > real(0))) {
    r.kr = real(1);
    r.refracted = vec3r(real(0));
  } else {
    r.refracted = r.refracted / sqrt(len2);
  }
  return r;
}

#endif
