#include "rtb/cost_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>

namespace rtb {

RenderSettings pilotSettings(const RenderSettings& s, bool fullSize) {
  RenderSettings pilot = s;
  if (!fullSize) {
    pilot.width = std::max<std::uint32_t>(4, s.width / 4);
    pilot.height = std::max<std::uint32_t>(3, s.height / 4);
  }
  pilot.spp = 1;
  return pilot;
}

CostEstimate predictCost(PilotSeries& series, const RenderSettings& s, const PilotPolicy& policy, const PilotFn& run) {
  const RenderSettings pilot = pilotSettings(s, policy.fullSize);
  const double scale = double(s.width) * s.height * s.spp / (double(pilot.width) * pilot.height * pilot.spp);
  auto scaled = [&](const PilotRun& p) { return CostEstimate{p.seconds * scale, double(p.rays) * scale, 0, ""}; };
  if (auto it = series.find(s.maxDepth); it != series.end()) return scaled(it->second);
  // A deep pilot can itself take hours: climb to it through shallower pilots, so that the two
  // nearest can stop it by extrapolation (a resumed sweep has pilots only for its unfinished points).
  if (policy.climb)
    for (std::uint32_t d : {0u, 1u, 2u, 3u, 5u, 8u, 12u, 16u, 24u}) {
      if (d >= s.maxDepth) break;
      if (series.count(d)) continue;
      RenderSettings shallower = s;
      shallower.maxDepth = d;
      predictCost(series, shallower, policy, run);
    }
  auto below = series.lower_bound(s.maxDepth);
  if (std::distance(series.begin(), below) >= 2) {
    const auto b = std::prev(below), a = std::prev(b);
    const double levels = double(b->first - a->first), ahead = double(s.maxDepth - b->first);
    const bool counted = a->second.rays > 0 && b->second.rays > 0;
    const double rayGrowth =
        counted ? std::max(1.0, std::pow(double(b->second.rays) / double(a->second.rays), 1.0 / levels)) : 0.0;
    const double growth = policy.growthFromRays && counted
                              ? rayGrowth
                              : std::max(1.0, std::pow(b->second.seconds / a->second.seconds, 1.0 / levels));
    const double estimate = b->second.seconds * std::pow(growth, ahead);
    if (estimate > policy.limitSeconds && b->second.seconds >= policy.minExtrapolateSeconds) {
      CostEstimate e;
      e.seconds = estimate * scale;
      e.growth = counted ? rayGrowth : growth;
      if (counted) e.rays = double(b->second.rays) * std::pow(rayGrowth, ahead) * scale;
      e.how = "extrapolated from pilots at depths " + std::to_string(a->first) + " and " + std::to_string(b->first);
      return e;
    }
  }
  PilotRun p = run(pilot);
  p.seconds = std::max(p.seconds, 1e-7);
  series[s.maxDepth] = p;
  return scaled(p);
}

double maxRaysPerSample(const SceneFeatures& f, std::size_t lights, std::uint32_t maxDepth) {
  // Segments of a path: 1 + depth with mirrors only, 2^(depth+1) - 1 when dielectrics split them.
  const double depth = f.specular() ? double(maxDepth) : 0.0;
  const double segments = f.dielectric ? std::exp2(std::min(depth + 1, 1000.0)) - 1 : depth + 1;
  return std::min(segments * double(1 + lights), 1e300);
}

std::string roughDuration(double seconds) {
  char buf[32];
  if (seconds < 1)
    std::snprintf(buf, sizeof buf, "%.0f ms", seconds * 1e3);
  else if (seconds < 90)
    std::snprintf(buf, sizeof buf, "%.0f s", seconds);
  else if (seconds < 5400)
    std::snprintf(buf, sizeof buf, "%.0f min", seconds / 60);
  else if (seconds < 2 * 86400)
    std::snprintf(buf, sizeof buf, "%.1f h", seconds / 3600);
  else
    std::snprintf(buf, sizeof buf, "%.3g days", seconds / 86400);
  return buf;
}

}  // namespace rtb
