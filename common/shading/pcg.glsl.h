// Integer-only random numbers, so that C++ and GLSL produce bit-identical sample positions.
// The PCG hash of Jarzynski and Olano, "Hash Functions for GPU Rendering", JCGT 9(3), 2020.
// Precision independent: C++ includes it once, outside the per-precision namespaces.
#ifndef RTB_SHADING_PCG
#define RTB_SHADING_PCG

RTB_FN uint pcgHash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// Per-sample hash of DESIGN §2: h = pcg(p + pcg(k + pcg(seed))), p = j*width + i.
RTB_FN uint sampleHash(uint pixel, uint sampleIndex, uint seed) {
  return pcgHash(pixel + pcgHash(sampleIndex + pcgHash(seed)));
}

// 24 random bits mapped exactly to a float in [0, 1).
RTB_FN float hashToUnit(uint h) { return float(h >> 8u) * (1.0f / 16777216.0f); }

// Sub-pixel offset of sample k; spp == 1 takes the pixel centre, as the Scratchapixel lesson does.
RTB_FN vec2 sampleOffset(uint pixel, uint sampleIndex, uint seed, uint spp) {
  if (spp == 1u) return vec2(0.5f, 0.5f);
  uint h = sampleHash(pixel, sampleIndex, seed);
  return vec2(hashToUnit(h), hashToUnit(pcgHash(h)));
}

#endif
