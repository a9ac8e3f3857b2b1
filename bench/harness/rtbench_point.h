// One sweep point under Google Benchmark: what is kept of it across the calls Google Benchmark
// makes (iteration-count probing and repetitions), its timed renders, its errors against the
// reference and the naive engine, and the counters it publishes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <benchmark/benchmark.h>

#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/render.h"

namespace rtb::bench {

// Errors of one image against another: the metrics module's statistics plus FLIP.
struct ErrorSet {
  bool valid = false;
  ImageDiff diff;
  double flip = 0;
};
ErrorSet measureError(const Image& reference, const Image& test);

// The one list of image-error metrics: each is a column ref_NAME and naive_NAME of rtbench.csv
// (rtbench_table.cpp), a field of the row (rtbench_row.cpp) and a benchmark counter (rtbench_point.cpp).
struct ErrorMetric {
  const char* name;
  double (*of)(const ErrorSet&);
};
inline constexpr ErrorMetric kErrorMetrics[] = {
    {"rmse", [](const ErrorSet& e) { return e.diff.rmse; }},
    {"psnr", [](const ErrorSet& e) { return e.diff.psnr; }},
    {"max_abs", [](const ErrorSet& e) { return e.diff.maxAbs; }},
    {"mean_abs", [](const ErrorSet& e) { return e.diff.meanAbs; }},
    {"flip", [](const ErrorSet& e) { return e.flip; }},
};

struct PointState {
  bool prepared = false;
  bool skipped = false;  // by the time budget
  std::string failure;   // skip or error message
  double predictedSeconds = -1;
  RenderSettings settings;
  std::size_t triangles = 0;
  double buildSeconds = 0;
  RayCounts rays;
  bool raysKnown = false;
  bool raysStable = true;  // every render traced the same rays
  std::string engineName, device, deviceId;
  std::uint32_t threadsUsed = 0;
  // 1: timed as whole renders; N > 1: each timed render is N crops rendered concurrently, its
  // time their sum and its image and rays the stitched ones (renderByCrops, rtbench_pilot.h).
  std::uint32_t crops = 1;
  Image image;            // the latest render
  bool measured = false;  // errors computed and images written
  ErrorSet vsReference, vsNaive;
  std::string referenceHash, referenceEngine;
  RenderSettings referenceSettings;
  std::string naiveRaysMatch;
  std::string naiveNote;  // why the naive image was rendered again, if it was
  std::size_t nonFinite = 0;
  std::string imagePath, imageChecksum, heatmapRefPath, heatmapNaivePath;
  // Contention over the point's timed render calls (all of Google Benchmark's calls, summed): the
  // process's CPU time (user + sys) and the calls' wall time, the highest 1-minute load average seen
  // before and after them (< 0: unreadable) and the online CPUs.
  double cpuSeconds = 0, callSeconds = 0, loadMax = -1;
  std::uint32_t timedCalls = 0, cpus = 0;
};

// Whether a timed point ran on a contended machine (docs/harness.md, "The busy rule"). known: the
// inputs sufficed for a verdict; why: the evidence of a busy one.
struct BusyVerdict {
  bool known = false, busy = false;
  std::string why;
};
// The threshold of each test: CPU engines below this share of the CPU their threads could use are
// busy; other processes' load above the cores the point left free by this many cores is busy.
inline constexpr double kBusyCpuShare = 0.75;
inline constexpr double kBusyLoadMargin = 0.5;
// The CPU share is judged only on render calls at least this long: a shorter one cannot start work
// on every thread (a 32x24 Embree render of 0.3 ms keeps about 1 of 2 busy).
inline constexpr double kBusyMinCallSeconds = 0.02;
// cpuSeconds over wallSeconds of one timed call (means over the calls); threads: those the point ran concurrently
// (engine threads x crops; a GPU engine's submitting thread: 1); load: 1-minute load average (< 0 unknown); cpus:
// online CPUs (0 unknown). GPU engines are judged by the load alone.
BusyVerdict busyVerdict(double cpuSeconds, double wallSeconds, double threads, double load, double cpus, bool gpu);
// busyVerdict of a point's state (its engine's threads, crops and GPU-ness).
BusyVerdict busyVerdict(const PointState& st, bool gpu);
// The 1-minute load average (/proc/loadavg), or -1 when it cannot be read.
double loadAverage1m();

// Sums over one repetition's timed renders.
struct TimedRenders {
  double renderSeconds = 0, wallSeconds = 0;
  bool gpu = false;  // renderSeconds are the GPU's timestamps
};

// Google Benchmark's loop over renders of `st.settings`: manual time, the render call's wall time for
// every engine (a GPU's timestamps go to their own counter), so that names end alike ("/manual_time"),
// compare.py pairs engines and every ratio of two points' times has one basis. CPU renders' rays are kept (and checked
// to repeat); a GPU's are counted apart. A render error skips the repetition with its message (state.error_occurred()).
TimedRenders timeRenders(benchmark::State& state, Engine& engine, bool gpu, PointState& st);

// The repetition's counters: engine threads, build, render and wall times (GPU: gpu_ms, the
// timestamps), rays, Mrays/s and the
// errors (Google Benchmark's JSON has no infinity: only finite errors are published).
void publishCounters(benchmark::State& state, const PointState& st, const TimedRenders& sums);

}  // namespace rtb::bench
