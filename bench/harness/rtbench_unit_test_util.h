// Helpers of the harness pieces' unit tests: an engine that renders nothing, reports what the test
// sets and remembers what it was asked; and one point run under Google Benchmark in this process.
#pragma once

#include <chrono>
#include <functional>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include "rtb/error.h"
#include "rtb/render.h"
#include "rtbench_gbench.h"

namespace rtb::bench {

// Engine::render is the fixed wrapper, so the fake reports through it as every engine does: its
// device, threads and build time; its wall time is real when the render sleeps `wallSleep`, else
// the modelled `seconds`.
struct FakeEngine : Engine {
  std::function<double(int render)> seconds = [](int) { return 0.01; };  // renderSeconds
  std::function<RayCounts(int render)> rays = [](int) { return RayCounts{100, 10, 5, 20}; };
  double wallSleep = 0;                 // seconds each render takes on the clock
  int failAt = -1;                      // the render (0-based) that throws rtb::Error
  std::vector<RenderSettings> renders;  // every render's settings, in order

  FakeEngine() { m_buildSeconds = 0.5; }
  std::string name() const override { return "fake"; }
  void build(const FlatScene&) override {}
  std::vector<RayRecord> tracePixel(const RenderSettings&, std::uint32_t, std::uint32_t,
                                    std::optional<std::uint32_t>) override {
    return {};
  }

 protected:
  std::uint32_t renderSamples(const RenderSettings& s, const ProgressFn&, RenderResult& r) override {
    const int n = int(renders.size());
    renders.push_back(s);
    if (n == failAt) throw Error("fake device lost");
    if (wallSleep > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wallSleep));
    r.renderSeconds = seconds(n);
    // Without a sleep the modelled time is the wall time too (what the harness times and predicts).
    if (wallSleep == 0) r.wallSeconds = seconds(n);
    r.rays = rays(n);
    r.image = Image(s.width, s.height);
    return s.spp;
  }
  std::string deviceName() const override { return "fake device"; }
  std::uint32_t threadCount() const override { return 3; }
};

using GbRun = benchmark::BenchmarkReporter::Run;

struct CaptureReporter : benchmark::BenchmarkReporter {
  std::vector<GbRun> runs;
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<GbRun>& r) override { runs.insert(runs.end(), r.begin(), r.end()); }
};

// Runs `body` as the only benchmark, registered as rtbench registers a point; returns every run
// reported (repetitions, then aggregates).
inline std::vector<GbRun> runPoint(int repetitions, std::function<void(benchmark::State&)> body) {
  benchmark::ClearRegisteredBenchmarks();
  registerPoint("point", repetitions, 0, std::move(body));
  CaptureReporter capture;
  benchmark::RunSpecifiedBenchmarks(&capture);
  benchmark::ClearRegisteredBenchmarks();
  return capture.runs;
}

}  // namespace rtb::bench
