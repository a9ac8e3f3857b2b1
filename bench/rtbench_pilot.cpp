#include "rtbench_pilot.h"

#include <algorithm>
#include <sstream>

#include "rtbench_table.h"

namespace rtb::bench {

double Pilots::predict(const std::string& spec, std::uint32_t threads, bool gpu, bool raysMultiply,
                       const RenderSettings& s, float minWeight, double maxSecondsPerPoint,
                       const std::function<Engine&()>& engine, std::string& how) {
  const RenderSettings pilot = pilotSettings(s, gpu);
  std::ostringstream key;
  key << spec << "|" << threads << "|" << pilot.width << "x" << pilot.height << "|" << int(s.offset) << "|" << s.bias
      << "|" << s.seed << "|" << minWeight;
  PilotPolicy policy{std::max(2.0, maxSecondsPerPoint / 4.0), raysMultiply};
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
    return PilotRun{r.renderSeconds, r.rays.total()};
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

}  // namespace rtb::bench
