// What a render will cost, predicted before it runs: from the scene analysis (a bound on the rays
// a sample can trace) and from pilot renders (DESIGN §6). rtbench's per-point budget and the
// engine CLIs' estimate before a render share this model.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "rtb/render.h"
#include "rtb/scene.h"

namespace rtb {

// One pilot render: its tracing seconds and the rays it traced (0: not counted).
struct PilotRun {
  double seconds = 0;
  std::uint64_t rays = 0;
};
using PilotFn = std::function<PilotRun(const RenderSettings& pilot)>;

// The pilots of one configuration (engine, threads, min weight, pilot size), by max depth.
using PilotSeries = std::map<std::uint32_t, PilotRun>;

struct PilotPolicy {
  // A pilot that the two nearest shallower ones extrapolate beyond this many seconds is not run:
  // the extrapolation is the prediction.
  double limitSeconds = 2;
  // Climb to the depth through shallower pilots, so that a deep pilot can be stopped by
  // extrapolation; needless where rays cannot multiply with depth (no dielectric splits them).
  bool climb = true;
  // Pilots shorter than this are too noisy in time to extrapolate from: the climb runs the next one.
  double minExtrapolateSeconds = 0;
  // Extrapolate by the growth of the rays traced (exact, where the pilots count them) rather than
  // of the seconds (noisy for short pilots).
  bool growthFromRays = false;
  // Pilots at the render's full size (still 1 spp): a GPU's time is far from linear in pixels below
  // a few million rays (H100: 20 ms at 256x186, 22 ms at 1024x747, depth 10), so a quarter-size
  // pilot there predicts many times too long.
  bool fullSize = false;
  // The share of the pilot settings' pixels a pilot traces (a sample of them, as crops: the CLI's
  // estimate), by which its seconds and rays are scaled up.
  double pilotFraction = 1;
};

struct CostEstimate {
  double seconds = 0;
  double rays = 0;    // 0: the pilots counted none
  double growth = 0;  // per depth level, where extrapolated (else 0)
  std::string how;    // empty, or how it was extrapolated ("extrapolated from pilots at depths 12 and 16")
};

// The pilot of a render: one sample per pixel, at a quarter of its width and height (at least 4x3)
// unless fullSize.
RenderSettings pilotSettings(const RenderSettings& s, bool fullSize = false);

// One render's predicted time and rays, from the pilot of `s` scaled by pixels x samples (rays per
// sample barely depend on where in the pixel it lands; time is not exactly linear in spp either,
// since each sample's ray tree differs). A Whitted tree through glass grows geometrically with
// depth, so a pilot can itself be too long: pilots are kept per depth in `series`, and when the
// nearest lower depths extrapolate to a pilot over the policy's limit, the extrapolation is the
// prediction (`how` says so): from three counted pilots at depths 2 and deeper, the rays each
// level adds grow geometrically (R(d) = A + B*g^d) and time follows the rays (growthFromRays);
// otherwise the total grows geometrically, from the two nearest. `run` renders a pilot; its errors propagate.
CostEstimate predictCost(PilotSeries& series, const RenderSettings& s, const PilotPolicy& policy, const PilotFn& run);

// An upper bound on the rays one sample can trace, from the scene analysis: a path of 1 + max_depth
// segments (mirrors), a full binary tree of them (dielectrics split every ray in two), each hit
// with one shadow ray per light. Saturates at about 1e300.
double maxRaysPerSample(const SceneFeatures& f, std::size_t lights, std::uint32_t maxDepth);

// "850 ms", "42 s", "14 min", "3.2 h" for an estimate.
std::string roughDuration(double seconds);

}  // namespace rtb
