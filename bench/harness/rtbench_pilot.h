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

// A naive point over the budget measured by `crops` crops instead: each timed render is the
// crops rendered concurrently (no warm-up: a long render is warm after its pilot), so the point
// waits about predicted x repetitions / crops; skipped only where that is still over the budget.
BudgetVerdict checkCropBudget(double predictedSeconds, const std::string& how, int repetitions, std::uint32_t crops,
                              double maxSecondsPerPoint);

// The point's plan: whole renders (crops 1, `whole` as checkBudget gave it), or, for a naive point
// over the budget whole (or every naive point, force), `crops` crops (checkCropBudget; skipped
// only where that is still over the budget). crops <= 1: never by crops.
struct CropPlan {
  BudgetVerdict budget;
  std::uint32_t crops = 1;
};
CropPlan planCrops(const BudgetVerdict& whole, double predictedSeconds, const std::string& how, int repetitions,
                   bool naive, std::uint32_t crops, bool force, double maxSecondsPerPoint);

// One render of `s` as `crops` bands of rows (rowBands), each on its own thread through the
// engine's own (single-threaded) loop: the stitched image and the summed rays are the whole
// render's exactly; renderSeconds and wallSeconds are the sums of the crops' (the CPU time a whole
// render in one process takes, within the overhead of the crops' edges). The engine must allow
// concurrent render() calls (the naive engine does: its render reads only what build() made).
RenderResult renderByCrops(Engine& engine, const RenderSettings& s, std::uint32_t crops);

// The crops of --crops N (0: the hardware threads).
std::uint32_t cropCount(std::uint32_t option);

}  // namespace rtb::bench
