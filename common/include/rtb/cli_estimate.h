// The estimate the engine CLIs print before a render (docs/cli.md, "Cost estimate"): rays and time from
// the scene analysis and cheap pilot renders (rtb/cost_estimate.h), and a warning, naming the
// cheaper settings, when the render is far beyond a minute.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "rtb/cost_estimate.h"
#include "rtb/render.h"
#include "rtb/scene.h"

namespace rtb {

// Renders whose rays the scene analysis bounds below this get no pilot: they are over in moments.
inline constexpr double kEstimateSmallRays = 1e6;
// No pilot predicted to take longer than this runs (the extrapolation stands in for it), so that
// the estimate costs seconds at most however deep the render. A pilot traces 1/256 of the render's
// pixels at 1 spp, so it costs under 1/256 of the render (rays only grow with depth): the limit
// bounds the wait for an estimate of a render of minutes or more, not the estimate's share.
inline constexpr double kEstimatePilotSeconds = 1.0;
// Pilots shorter than this are timing noise: the estimate extrapolates only from longer ones.
inline constexpr double kEstimateMinExtrapolateSeconds = 0.02;
// CPU pilots trace 1 in this many of the render's pixels (a square): with up to ~8 pilots climbing
// to the depth, each at most the render's cost per pixel, the estimate stays within 3% of a render.
inline constexpr std::uint32_t kEstimatePixelShare = 256;
// At most this many pixels (each a render call of its own) per pilot: an image over 512x256 is
// sampled more thinly than 1 in 256.
inline constexpr double kEstimateMaxCrops = 512;
// Renders estimated beyond this get the warning.
inline constexpr double kEstimateWarnSeconds = 300;

struct RenderEstimate {
  bool ran = false;  // false: obviously small, no pilot rendered (line gives the bound)
  CostEstimate cost;
  double pilotSeconds = 0;  // wall time the pilots took
  std::string line;         // "estimate: about 1.2e+09 rays, 14 min (...)"
  std::string warning;      // empty unless the estimate passes kEstimateWarnSeconds
};

// The render's pixels a CPU pilot traces: a stratified sample of about 1 in kEstimatePixelShare of
// the window's pixels, one pixel (a 1x1 crop) in every block of 16x16 (32x32, 64x64, ... where
// that would be over kEstimateMaxCrops pixels).
std::vector<PixelBounds> estimatePilotCrops(const RenderSettings& s);

// Estimates a render of `s` with `engine` (built for the scene). Pilot renders are the engine's
// own, so their errors propagate (rtb::Error). `gpu`: every depth is a pipeline of its own to
// compile, so only the render's depth is piloted (its pipeline is then ready for the render).
RenderEstimate estimateRender(Engine& engine, const RenderSettings& s, const SceneFeatures& f, std::size_t lights,
                              float minWeight, bool gpu);

}  // namespace rtb
