#include "rtbench_point.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <utility>

#include <sys/resource.h>
#include <unistd.h>

#include "rtb/flip.h"
#include "rtb/error.h"
#include "rtbench_pilot.h"
#include "rtbench_table.h"

namespace rtb::bench {

namespace {

void putCounter(benchmark::State& state, const std::string& name, double v) {
  if (std::isfinite(v)) state.counters[name] = benchmark::Counter(v);
}

// The process's CPU time so far, user + sys, every thread (the engine's workers included).
double processCpuSeconds() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0) return 0;
  auto s = [](const timeval& t) { return double(t.tv_sec) + double(t.tv_usec) * 1e-6; };
  return s(u.ru_utime) + s(u.ru_stime);
}

void noteLoad(PointState& st) {
  const double l = loadAverage1m();
  if (l >= 0) st.loadMax = std::max(st.loadMax, l);
  const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
  st.cpus = n > 0 ? std::uint32_t(n) : 0;
}

}  // namespace

double loadAverage1m() {
  std::ifstream f("/proc/loadavg");
  double l = -1;
  if (!(f >> l)) return -1;
  return l;
}

BusyVerdict busyVerdict(double cpuSeconds, double wallSeconds, double threads, double load, double cpus, bool gpu) {
  BusyVerdict v;
  const bool cpuKnown = !gpu && wallSeconds >= kBusyMinCallSeconds && cpuSeconds >= 0 && threads > 0;
  const bool loadKnown = load >= 0 && cpus > 0 && threads > 0;
  v.known = cpuKnown || loadKnown;
  // The point's own threads cannot use more cores than there are.
  const double own = cpus > 0 ? std::min(threads, cpus) : threads;
  auto add = [&v](const std::string& why) { v.busy = true, v.why += (v.why.empty() ? "" : "; ") + why; };
  if (cpuKnown && cpuSeconds / wallSeconds < kBusyCpuShare * own)
    add("CPU " + csvNumber(cpuSeconds, 3) + " s in " + csvNumber(wallSeconds, 3) + " s wall, " +
        csvNumber(cpuSeconds / wallSeconds, 3) + " of " + csvNumber(own, 3) + " threads");
  if (loadKnown) {
    // The load counts this point's running threads too; what exceeds them is other work, which
    // contends only beyond the cores the point left free.
    const double others = std::max(0.0, load - own), free = std::max(0.0, cpus - own);
    if (others > free + kBusyLoadMargin)
      add("load " + csvNumber(load, 3) + " on " + csvNumber(cpus, 3) + " CPUs: " + csvNumber(others, 3) +
          " beyond its own " + csvNumber(own, 3) + " threads, " + csvNumber(free, 3) + " cores free");
  }
  return v;
}

BusyVerdict busyVerdict(const PointState& st, bool gpu) {
  if (st.timedCalls == 0) return {};
  const double threads =
      gpu ? 1.0 : double(std::max<std::uint32_t>(st.threadsUsed, 1)) * std::max<std::uint32_t>(st.crops, 1);
  return busyVerdict(st.cpuSeconds / st.timedCalls, st.callSeconds / st.timedCalls, threads, st.loadMax,
                     double(st.cpus), gpu);
}

ErrorSet measureError(const Image& reference, const Image& test) {
  ErrorSet e;
  e.diff = compareImages(reference, test);
  e.flip = flipMean(reference, test);
  e.valid = true;
  return e;
}

TimedRenders timeRenders(benchmark::State& state, Engine& engine, bool gpu, PointState& st) {
  TimedRenders sums;
  noteLoad(st);
  for (auto _ : state) {
    RenderResult r;
    const double cpu0 = processCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    try {
      r = st.crops > 1 ? renderByCrops(engine, st.settings, st.crops) : engine.render(st.settings, {});
    } catch (const Error& e) {
      st.failure = e.what();
      state.SkipWithError(st.failure.c_str());
      break;
    }
    const double callSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.cpuSeconds += processCpuSeconds() - cpu0, st.callSeconds += callSeconds, ++st.timedCalls;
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
  noteLoad(st);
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
