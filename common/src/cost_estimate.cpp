#include "rtb/cost_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>

namespace rtb {

RenderSettings pilotSettings(const RenderSettings& s, bool fullSize) {
  RenderSettings pilot = s;
  pilot.crop = {};  // a crop is priced by the whole image's pilot, by its share of the pixels
  if (!fullSize) {
    pilot.width = std::max<std::uint32_t>(4, s.width / 4);
    pilot.height = std::max<std::uint32_t>(3, s.height / 4);
  }
  pilot.spp = 1;
  return pilot;
}

namespace {

// Rays of a render at `depth` from pilots at depths a < b < c, by R(d) = A + B*g^d: the rays a
// level adds grow (or shrink) geometrically, while the rays of paths that have ended stay. A
// geometric growth of the total instead (R(d) = R(b)*g^d) extrapolates a scene where only glass
// pixels grow from the shallow levels' damped growth, many times too low (pen-glass at depth 10
// from depths 0 and 1: 4.5x). Returns the effective growth per level from c to depth in `growth`.
double extrapolateRays(std::uint32_t a, double ra, std::uint32_t b, double rb, std::uint32_t c, double rc,
                       std::uint32_t depth, double& growth) {
  const double d1 = rb - ra, d2 = rc - rb, l1 = b - a, l2 = c - b;
  double r = rc;
  if (d1 > 0 && d2 > 0) {
    // The ratio of the two increments is g^l1 (g^l2 - 1) / (g^l1 - 1), increasing in g: bisect.
    const double target = d2 / d1;
    auto ratio = [&](double g) {
      return std::abs(g - 1) < 1e-9 ? l2 / l1 : std::pow(g, l1) * (std::pow(g, l2) - 1) / (std::pow(g, l1) - 1);
    };
    double lo = 1e-3, hi = 64;
    for (int i = 0; i < 200; ++i) (ratio(0.5 * (lo + hi)) < target ? lo : hi) = 0.5 * (lo + hi);
    const double g = 0.5 * (lo + hi);
    if (std::abs(g - 1) < 1e-6) {
      r = rc + d2 / l2 * (depth - c);
    } else {
      const double bCoef = d2 / (std::pow(g, c) - std::pow(g, b));
      r = rc + bCoef * (std::pow(g, depth) - std::pow(g, c));
    }
  }
  r = std::max(r, rc);
  growth = std::pow(r / std::max(rc, 1.0), 1.0 / std::max(1.0, double(depth - c)));
  return r;
}

}  // namespace

CostEstimate predictCost(PilotSeries& series, const RenderSettings& s, const PilotPolicy& policy, const PilotFn& run) {
  const RenderSettings pilot = pilotSettings(s, policy.fullSize);
  const double scale =
      renderWindow(s).pixels() * s.spp / (double(pilot.width) * pilot.height * pilot.spp * policy.pilotFraction);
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
    double estimate = b->second.seconds * std::pow(growth, ahead);
    double rays = counted ? double(b->second.rays) * std::pow(rayGrowth, ahead) : 0.0;
    double effectiveGrowth = counted ? rayGrowth : growth;
    std::string depths = std::to_string(a->first) + " and " + std::to_string(b->first);
    // Three counted pilots from depth 2 on: the increments' growth, and time in proportion to the
    // rays. The first levels' increments are no guide (pen-glass: depth 1 adds more rays than depth
    // 2, diffuse hits' shadow rays, before the glass trees' growth of about 1.5x a level sets in).
    if (counted && std::distance(series.begin(), below) >= 3 && std::prev(a)->first >= 2 &&
        std::prev(a)->second.rays > 0) {
      const auto z = std::prev(a);
      rays = extrapolateRays(z->first, double(z->second.rays), a->first, double(a->second.rays), b->first,
                             double(b->second.rays), s.maxDepth, effectiveGrowth);
      if (policy.growthFromRays) estimate = b->second.seconds * rays / double(b->second.rays);
      depths = std::to_string(z->first) + ", " + depths;
    }
    if (estimate > policy.limitSeconds && b->second.seconds >= policy.minExtrapolateSeconds) {
      CostEstimate e;
      e.seconds = estimate * scale;
      e.growth = effectiveGrowth;
      e.rays = rays * scale;
      e.how = "extrapolated from pilots at depths " + depths;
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
