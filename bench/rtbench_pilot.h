// Pilot renders and the per-point time budget: what a point will cost, predicted before it is
// measured (rtb/cost_estimate.h), and whether it fits --max-seconds-per-point.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "rtb/cost_estimate.h"
#include "rtb/render.h"

namespace rtb::bench {

// The pilot series of one scene, by engine configuration and pilot size.
class Pilots {
 public:
  // One render's predicted seconds (how: the extrapolation, if any). CPU pilots are a quarter of
  // the width and height; GPU pilots keep the full size (a quarter-size pilot predicts a GPU many
  // times too slow: rtb/cost_estimate.h). `engine` gives the engine to render pilots with, asked
  // for only when a pilot runs. Render errors propagate. `raysMultiply` (the scene has dielectrics,
  // whose rays split in two at every hit) is when a deep point climbs through shallower pilots and
  // may be extrapolated geometrically, as the engine CLIs' estimate does (rtb/cli_estimate.h);
  // elsewhere rays grow at most linearly with depth and one pilot at the point's depth says it.
  double predict(const std::string& spec, std::uint32_t threads, bool gpu, bool raysMultiply, const RenderSettings& s,
                 float minWeight, double maxSecondsPerPoint, const std::function<Engine&()>& engine, std::string& how);
  void forget() { m_series.clear(); }

 private:
  std::map<std::string, PilotSeries> m_series;
};

// A point against the budget: the renders it costs are the timed repetitions, a full warm-up for
// short renders (a long one is warm after its pilot) and, on a GPU, the render that counts rays.
struct BudgetVerdict {
  bool fullWarmUp = true;
  double seconds = 0;   // predicted for the whole point
  std::string skipped;  // why it is skipped; empty: it fits
};
BudgetVerdict checkBudget(double predictedSeconds, const std::string& how, int repetitions, bool gpu,
                          double maxSecondsPerPoint);

}  // namespace rtb::bench
