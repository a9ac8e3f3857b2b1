// Surface patterns and diffuse shading terms (DESIGN §2).
#ifndef RTB_SHADING_MATERIAL
#define RTB_SHADING_MATERIAL

// The lesson's stripes: s = u cos(a) - v sin(a); 1 where fract(s * scale) < 0.5, else 0.
// cosA and sinA are the cosine and sine of the stripe angle, which the scene precomputes.
RTB_FN real stripes(vec2r uv, real cosA, real sinA, real scale) {
  real s = uv.x * cosA - uv.y * sinA;
  return fract(s * scale) < real(0.5) ? real(1) : real(0);
}

// Lambert factor for a light travelling along lightDir: max(0, dot(n, -lightDir)).
RTB_FN real lambert(vec3r n, vec3r lightDir) { return max(real(0), -dot(n, lightDir)); }

// Irradiance of a point light of power colour*intensity at squared distance dist2: 1/(4 pi r^2).
RTB_FN real pointFalloff(real dist2) { return real(1) / (real(4) * real(kPi) * dist2); }

#endif
