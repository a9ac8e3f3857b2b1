#include "rtbench_point.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "rtb/flip.h"
#include "rtb/error.h"
#include "rtbench_pilot.h"

namespace rtb::bench {

namespace {

void putCounter(benchmark::State& state, const std::string& name, double v) {
  if (std::isfinite(v)) state.counters[name] = benchmark::Counter(v);
}

}  // namespace

ErrorSet measureError(const Image& reference, const Image& test) {
  ErrorSet e;
  e.diff = compareImages(reference, test);
  e.flip = flipMean(reference, test);
  e.valid = true;
  return e;
}

TimedRenders timeRenders(benchmark::State& state, Engine& engine, bool gpu, PointState& st) {
  TimedRenders sums;
  for (auto _ : state) {
    RenderResult r;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      r = st.crops > 1 ? renderByCrops(engine, st.settings, st.crops) : engine.render(st.settings, {});
    } catch (const Error& e) {
      st.failure = e.what();
      state.SkipWithError(st.failure.c_str());
      break;
    }
    const double callSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // One basis for every engine: what a caller of render() waits for. A GPU's timestamps are
    // published on their own (gpu_ms), never as the point's time. By crops: the sum of the crops'
    // render calls (they ran concurrently), not the wall time of the whole.
    state.SetIterationTime(std::max(st.crops > 1 ? r.wallSeconds : callSeconds, 1e-9));
    sums.renderSeconds += r.renderSeconds, sums.wallSeconds += r.wallSeconds, sums.gpu = gpu;
    if (!gpu) {
      if (st.raysKnown && !(r.rays == st.rays)) st.raysStable = false;
      st.rays = r.rays, st.raysKnown = true;
    }
    st.buildSeconds = r.buildSeconds, st.engineName = r.engine, st.device = r.device, st.deviceId = r.deviceId,
    st.threadsUsed = r.threads;
    st.image = std::move(r.image);
  }
  return sums;
}

void publishCounters(benchmark::State& state, const PointState& st, const TimedRenders& sums) {
  const double n = double(state.iterations());
  // Google Benchmark's own "threads" is its thread count (1); the engine's is this counter.
  state.counters["threads_used"] = double(st.threadsUsed);
  state.counters["build_ms"] = st.buildSeconds * 1e3;
  state.counters["render_ms"] = sums.renderSeconds / n * 1e3;
  state.counters["wall_ms"] = sums.wallSeconds / n * 1e3;
  if (sums.gpu) state.counters["gpu_ms"] = sums.renderSeconds / n * 1e3;
  for (const RayKindInfo& k : kRayKinds) state.counters[std::string("rays_") + k.name] = double(st.rays.*k.count);
  state.counters["Mrays"] = benchmark::Counter(double(st.rays.total()) * n / 1e6, benchmark::Counter::kIsRate);
  for (const auto& [prefix, e] : {std::pair{"ref_", &st.vsReference}, {"naive_", &st.vsNaive}}) {
    if (!e->valid) continue;
    for (const ErrorMetric& m : kErrorMetrics) putCounter(state, std::string(prefix) + m.name, m.of(*e));
  }
}

}  // namespace rtb::bench
