#include "rtbench_pilot.h"

#include <algorithm>
#include <exception>
#include <sstream>
#include <thread>
#include <vector>

#include "rtb/error.h"

#include "rtbench_table.h"

namespace rtb::bench {

double Pilots::predict(const std::string& spec, std::uint32_t threads, bool gpu, bool raysMultiply,
                       const RenderSettings& s, float minWeight, double maxSecondsPerPoint,
                       const std::function<Engine&()>& engine, std::string& how) {
  const RenderSettings pilot = pilotSettings(s, gpu);
  std::ostringstream key;
  key << spec << "|" << threads << "|" << pilot.width << "x" << pilot.height << "|" << int(s.offset) << "|" << s.bias
      << "|" << s.seed << "|" << minWeight;
  // Extrapolated over depth by the CLIs' rule (rtb/cost_estimate.h): time follows the counted rays,
  // and the climb runs only where rays multiply with depth (a dielectric splits them).
  PilotPolicy policy{std::max(2.0, maxSecondsPerPoint / 4.0), raysMultiply, 0, true};
  policy.fullSize = gpu;
  // The growth of the rays counted (exact) rather than of the seconds (noisy for short pilots); GPU
  // pilots count none and fall back to the seconds.
  policy.growthFromRays = true;
  const CostEstimate e = predictCost(m_series[key.str()], s, policy, [&](const RenderSettings& ps) {
    Engine& eng = engine();
    // A GPU driver may compile the pipeline's shaders lazily, at their first dispatch (lavapipe
    // does, inside the timestamps): that render warms up, the second is timed.
    if (gpu) eng.render(ps, {});
    const RenderResult r = eng.render(ps, {});
    // Points are timed by the render call's wall time (GPU timestamps are a column of their own),
    // so their prediction is too; an engine that reports no wall time falls back to its render time.
    return PilotRun{r.wallSeconds > 0 ? r.wallSeconds : r.renderSeconds, r.rays.total()};
  });
  how = e.how;
  return e.seconds;
}

BudgetVerdict checkBudget(double predictedSeconds, const std::string& how, int repetitions, bool gpu,
                          double maxSecondsPerPoint) {
  BudgetVerdict v;
  v.fullWarmUp = predictedSeconds <= 1.0;
  v.seconds = predictedSeconds * (repetitions + (v.fullWarmUp ? 1 : 0) + (gpu ? 1 : 0));
  if (v.seconds > maxSecondsPerPoint)
    v.skipped = "skipped: predicted " + csvNumber(predictedSeconds, 3) + " s per render" +
                (how.empty() ? "" : " (" + how + ")") + ", " + csvNumber(v.seconds, 3) + " s for the point > budget " +
                csvNumber(maxSecondsPerPoint, 3) + " s";
  return v;
}

BudgetVerdict checkCropBudget(double predictedSeconds, const std::string& how, int repetitions, std::uint32_t crops,
                              double maxSecondsPerPoint) {
  BudgetVerdict v;
  v.fullWarmUp = false;
  v.seconds = predictedSeconds * repetitions / std::max<std::uint32_t>(crops, 1);
  if (v.seconds > maxSecondsPerPoint)
    v.skipped = "skipped: predicted " + csvNumber(predictedSeconds, 3) + " s per render" +
                (how.empty() ? "" : " (" + how + ")") + ", " + csvNumber(v.seconds, 3) + " s for the point in " +
                std::to_string(crops) + " concurrent crops > budget " + csvNumber(maxSecondsPerPoint, 3) + " s";
  return v;
}

CropPlan planCrops(const BudgetVerdict& whole, double predictedSeconds, const std::string& how, int repetitions,
                   bool naive, std::uint32_t crops, bool force, double maxSecondsPerPoint) {
  CropPlan plan{whole, 1};
  if (!naive || crops <= 1 || (whole.skipped.empty() && !force)) return plan;
  const BudgetVerdict byCrops = checkCropBudget(predictedSeconds, how, repetitions, crops, maxSecondsPerPoint);
  if (!byCrops.skipped.empty() && !force) {
    plan.budget.skipped = byCrops.skipped;
    return plan;
  }
  // A forced point that fits whole keeps its whole warm-up: the crops' rays are checked against it.
  if (!whole.skipped.empty()) plan.budget = byCrops;
  plan.budget.skipped.clear();
  plan.crops = crops;
  return plan;
}

RenderResult renderByCrops(Engine& engine, const RenderSettings& s, std::uint32_t crops) {
  const std::vector<PixelBounds> bands = rowBands(s, crops);
  std::vector<RenderResult> parts(bands.size());
  std::vector<std::string> errors(bands.size());
  std::vector<std::thread> threads;
  for (std::size_t b = 0; b < bands.size(); ++b)
    threads.emplace_back([&, b] {
      RenderSettings part = s;
      part.crop = bands[b];
      try {
        parts[b] = engine.render(part, {});
      } catch (const std::exception& e) {
        errors[b] = e.what();
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors)
    if (!e.empty()) throw Error(e);
  RenderResult r = parts.front();
  r.image = Image(s.width, s.height);
  r.rays = {};
  r.renderSeconds = r.wallSeconds = 0;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    pasteImage(r.image, parts[b].image, bands[b]);
    r.rays += parts[b].rays;
    r.renderSeconds += parts[b].renderSeconds, r.wallSeconds += parts[b].wallSeconds;
    r.samplesDone = std::min(r.samplesDone, parts[b].samplesDone);
  }
  return r;
}

std::uint32_t cropCount(std::uint32_t option) {
  return option ? option : std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace rtb::bench
