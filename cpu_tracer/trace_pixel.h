// --trace-pixel and --cost-image for the CPU engines, written once for the naive and the Embree
// engine: the recording integrator over the engine's own intersector, and the cost image's buffers.
#pragma once

#include <optional>
#include <vector>

#include "integrator.h"
#include "ray_recorder.h"

namespace rtb {

// The ray tree of pixel (x, y): every sample, or only `sample`. The full feature variant, which
// traces exactly the rays of every specialized one (integrator.h), so tracing costs one more
// instantiation per intersector, not three.
template <class Real, class Intersector>
std::vector<RayRecord> traceCpuPixel(const FlatScene& scene, const Intersector& isect, const RenderSettings& settings,
                                     float minWeight, std::uint32_t x, std::uint32_t y,
                                     std::optional<std::uint32_t> sample) {
  RayTreeRecorder rec;
  const WhittedIntegrator<Real, Intersector, features::kAll, true> integrator(scene, isect, settings, minWeight, &rec);
  RayCounts rays;
  for (std::uint32_t k = sample.value_or(0); k < (sample ? *sample + 1 : settings.spp); ++k) {
    rec.startSample(k);
    integrator.sampleRadiance(x, y, k, rays);
  }
  linkRayTree(rec.records);
  return std::move(rec.records);
}

// An empty cost image of the render window's size, or none when not asked for.
inline CostImage makeCostImage(const RenderSettings& s, bool wanted) {
  CostImage c;
  if (!wanted) return c;
  const PixelBounds w = renderWindow(s);
  c.width = w.width(), c.height = w.height();
  c.rays.assign(std::size_t(c.width) * c.height, 0);
  c.seconds.assign(c.rays.size(), 0.0f);
  return c;
}

}  // namespace rtb
