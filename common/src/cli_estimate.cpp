#include "rtb/cli_estimate.h"

#include <chrono>
#include <cstdio>

#include "rtb/interrupt.h"

namespace rtb {

RenderEstimate estimateRender(Engine& engine, const RenderSettings& s, const SceneFeatures& f, std::size_t lights,
                              float minWeight, bool gpu) {
  RenderEstimate e;
  const double pixelSamples = double(s.width) * s.height * s.spp;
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
  const PilotPolicy policy{kEstimatePilotSeconds, f.dielectric && !gpu, kEstimateMinExtrapolateSeconds, true};
  e.cost = predictCost(series, s, policy, [&](const RenderSettings& pilot) {
    // A GPU driver may compile shaders at their first dispatch, inside the timestamps: a 4x3 render
    // at the same depth (the same pipeline) takes that cost first; on a CPU it costs nothing.
    if (InterruptGuard::received()) return PilotRun{};  // Ctrl-C: the remaining pilots are not worth running
    RenderSettings warm = pilot;
    warm.width = 4, warm.height = 3;
    engine.render(warm, {});
    const RenderResult r = engine.render(pilot, {});
    return PilotRun{r.renderSeconds, r.rays.total()};
  });
  e.pilotSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const RenderSettings pilot = pilotSettings(s);
  char buf[160];
  std::string rays = "rays not counted";
  if (e.cost.rays > 0) std::snprintf(buf, sizeof buf, "%.3g rays", e.cost.rays), rays = buf;
  std::snprintf(buf, sizeof buf, "%ux%u at 1 spp", pilot.width, pilot.height);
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
