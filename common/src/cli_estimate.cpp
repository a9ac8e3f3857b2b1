#include "rtb/cli_estimate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "rtb/interrupt.h"

namespace rtb {

std::vector<PixelBounds> estimatePilotCrops(const RenderSettings& s) {
  const PixelBounds w = renderWindow(s);
  // One pixel in every block of 16x16 (1 in 256), at a place in the block drawn from the block's
  // position: a stratified sample of the picture. Single pixels, not runs of them: neighbours are
  // alike (a run of 4 in every 16x64 block estimated pen-glass's rays 1.8x high at 256x187, single
  // pixels within 2%). Each crop is a render call (Embree: tens of microseconds of set-up), so
  // larger images get larger blocks, at most kEstimateMaxCrops of them.
  std::uint32_t side = 16;
  static_assert(16 * 16 == kEstimatePixelShare);
  while (std::ceil(w.width() / double(side)) * std::ceil(w.height() / double(side)) > kEstimateMaxCrops) side *= 2;
  std::vector<PixelBounds> crops;
  for (std::uint32_t by = 0; w.y0 + by * side < w.y1; ++by)
    for (std::uint32_t bx = 0; w.x0 + bx * side < w.x1; ++bx) {
      std::uint32_t h = (by * 73856093u) ^ (bx * 19349663u);
      h *= 2654435761u, h ^= h >> 15, h *= 2246822519u, h ^= h >> 13;
      const std::uint32_t y = std::min(w.y1 - 1, w.y0 + by * side + h % side);
      const std::uint32_t x = std::min(w.x1 - 1, w.x0 + bx * side + (h >> 8) % side);
      crops.push_back({x, x + 1, y, y + 1});
    }
  return crops;
}

namespace {

// One pilot: on a CPU the render's own pixels `crops` at 1 spp (exactly the rays they get in the
// render), on a GPU the quarter-size pilot render.
PilotRun runPilot(Engine& engine, const RenderSettings& pilot, const std::vector<PixelBounds>& crops, bool gpu) {
  PilotRun run;
  if (!gpu) {
    for (const PixelBounds& c : crops) {
      if (InterruptGuard::received()) break;
      RenderSettings part = pilot;
      part.crop = c;
      const RenderResult r = engine.render(part, {});
      run.seconds += r.renderSeconds, run.rays += r.rays.total();
    }
    return run;
  }
  // A GPU driver may compile shaders at their first dispatch, inside the timestamps: a 4x3 render
  // at the same depth (the same pipeline) takes that cost first.
  RenderSettings warm = pilot;
  warm.width = 4, warm.height = 3;
  engine.render(warm, {});
  const RenderResult r = engine.render(pilot, {});
  return PilotRun{r.renderSeconds, r.rays.total()};
}

}  // namespace

RenderEstimate estimateRender(Engine& engine, const RenderSettings& s, const SceneFeatures& f, std::size_t lights,
                              float minWeight, bool gpu) {
  RenderEstimate e;
  const double pixelSamples = renderWindow(s).pixels() * s.spp;
  const double bound = pixelSamples * maxRaysPerSample(f, lights, s.maxDepth);
  if (bound <= kEstimateSmallRays) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "estimate: at most %.3g rays (the scene's bound): no pilot needed", bound);
    e.line = buf;
    return e;
  }
  e.ran = true;
  const auto t0 = std::chrono::steady_clock::now();
  PilotSeries series;
  // Only dielectrics make rays multiply with depth; elsewhere one pilot at the render's depth says it.
  PilotPolicy policy{kEstimatePilotSeconds, f.dielectric && !gpu, kEstimateMinExtrapolateSeconds, true};
  const std::vector<PixelBounds> crops = gpu ? std::vector<PixelBounds>{} : estimatePilotCrops(s);
  double cropPixels = 0;
  for (const PixelBounds& c : crops) cropPixels += c.pixels();
  if (!gpu) policy.fullSize = true, policy.pilotFraction = cropPixels / (double(s.width) * s.height);
  e.cost = predictCost(series, s, policy, [&](const RenderSettings& pilot) {
    if (InterruptGuard::received()) return PilotRun{};  // Ctrl-C: the remaining pilots are not worth running
    return runPilot(engine, pilot, crops, gpu);
  });
  e.pilotSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const RenderSettings pilot = pilotSettings(s);
  char buf[160];
  std::string rays = "rays not counted";
  if (e.cost.rays > 0) std::snprintf(buf, sizeof buf, "%.3g rays", e.cost.rays), rays = buf;
  if (gpu)
    std::snprintf(buf, sizeof buf, "%ux%u at 1 spp", pilot.width, pilot.height);
  else
    std::snprintf(buf, sizeof buf, "%.0f of its pixels at 1 spp", cropPixels);
  e.line = "estimate: about " + roughDuration(e.cost.seconds) + " of tracing, " + rays + " (pilots of " + buf + " in " +
           roughDuration(e.pilotSeconds) + (e.cost.how.empty() ? "" : "; " + e.cost.how) + ")";
  if (e.cost.seconds >= kEstimateWarnSeconds) {
    e.warning = "warning: this render is estimated at about " + roughDuration(e.cost.seconds);
    if (e.cost.growth > 1.01) {
      std::snprintf(buf, sizeof buf, "%.2fx", e.cost.growth);
      e.warning += std::string("; its cost grows about ") + buf + " per depth level (--depth " +
                   std::to_string(s.maxDepth) + ")";
    }
    std::snprintf(buf, sizeof buf, "%g", double(minWeight));
    if (f.specular())
      e.warning += minWeight > 0 ? "; a larger --min-weight (now " + std::string(buf) + ") prunes more branches"
                                 : "; --min-weight 1e-5 skips the branches that add less than 1e-5 to a pixel, "
                                   "usually at a small fraction of the cost";
    e.warning +=
        "; a lower --depth or --spp also helps, and Ctrl-C stops after the pass in flight, keeping the "
        "partial image (--no-estimate skips this estimate)";
  }
  return e;
}

}  // namespace rtb
