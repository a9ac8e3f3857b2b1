// Sample passes, the schedule every CPU engine renders in: passes of samples [k0, k1) over every
// pixel, each adding into per-pixel sums kept in the integrator's precision. A finished render adds
// the same samples in the same order as one loop over all spp (the same image, bit for bit, and the
// same rays); a render stopped by its progress callback keeps its complete passes, so every pixel
// holds the same number of samples (RenderResult::samplesDone).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include "rtb/host.h"
#include "rtb/image.h"
#include "rtb/render.h"

namespace rtb {

// The length a pass aims for: short enough for live progress and a prompt stop on Ctrl-C, long
// enough that scheduling it (a parallel loop over tiles) costs nothing beside it.
inline constexpr double kPassTargetSeconds = 0.25;

// Reported by a pass as its parts (rows, tiles) finish: the pixel-samples of the part.
using PassPartFn = std::function<void(double pixelSamples)>;

// Runs passes until spp samples or until `progress` returns false, and returns the samples done.
// tracePass(k0, k1, part) traces samples [k0, k1) of every pixel, calls part() one thread at a time,
// and returns the rays it traced (added to `rays`). The first pass is one sample; each next one is
// sized from the last one's rate to take about kPassTargetSeconds, growing at most 2x.
template <class TracePass>
std::uint32_t runSamplePasses(const RenderSettings& s, const ProgressFn& progress, RayCounts& rays,
                              TracePass&& tracePass) {
  const auto t0 = std::chrono::steady_clock::now();
  const double pixels = renderWindow(s).pixels(), total = pixels * s.spp;  // the window's
  std::uint32_t k = 0, batch = 1;
  bool stop = false;
  auto report = [&](double pixelSamplesDone) {
    const double seconds = secondsSince(t0);
    if (progress && !progress(RenderProgress{std::min(1.0, pixelSamplesDone / total), k, rays.total(), seconds}))
      stop = true;  // honoured once the pass in flight is complete
  };
  while (k < s.spp && !stop) {
    const std::uint32_t k0 = k, k1 = k + std::min(batch, s.spp - k);
    const auto tPass = std::chrono::steady_clock::now();
    double partDone = 0;
    rays += tracePass(k0, k1, PassPartFn([&](double part) { report(k0 * pixels + (partDone += part)); }));
    const double seconds = secondsSince(tPass);
    k = k1;
    report(k * pixels);
    const double perSample = std::max(seconds, 1e-6) / double(k1 - k0);
    batch = std::clamp<std::uint32_t>(std::uint32_t(std::min(kPassTargetSeconds / perSample, 1e9)), 1, 2 * batch);
  }
  return k;
}

// The image of per-pixel sums of `samples` samples: the mean, formed as renderPixel forms it.
template <class Vec3>
Image meanImage(const std::vector<Vec3>& sums, std::uint32_t width, std::uint32_t height, std::uint32_t samples) {
  using Real = typename Vec3::value_type;
  Image image(width, height);
  const Real n = Real(std::max<std::uint32_t>(samples, 1));
  for (std::uint32_t j = 0; j < height; ++j)
    for (std::uint32_t i = 0; i < width; ++i) image.set(i, j, glm::vec3(sums[std::size_t(j) * width + i] / n));
  return image;
}

}  // namespace rtb
