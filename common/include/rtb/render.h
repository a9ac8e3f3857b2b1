// What every engine takes and returns: render settings in, an image, ray counts and timings out.
// Engines are created by name (rtb/engines.h) so the CLIs and the harness drive them alike.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rtb/error.h"
#include "rtb/host.h"
#include "rtb/image.h"
#include "rtb/ray_record.h"
#include "rtb/scene.h"

namespace rtb {

// Queries traced, by kind (DESIGN §2 "Ray accounting").
struct RayCounts {
  std::uint64_t primary = 0, reflection = 0, refraction = 0, shadow = 0;
  std::uint64_t total() const { return primary + reflection + refraction + shadow; }
  RayCounts& operator+=(const RayCounts& o) {
    primary += o.primary, reflection += o.reflection, refraction += o.refraction, shadow += o.shadow;
    return *this;
  }
  bool operator==(const RayCounts&) const = default;
};

struct RenderResult {
  Image image;
  RayCounts rays;
  // The same intervals in every engine (README "rtbench.csv column dictionary"):
  double buildSeconds = 0;   // the whole build() call: acceleration structures (GPU: and the buffer uploads)
  double renderSeconds = 0;  // tracing only (CPU: the render call to the finished image; GPU: timestamp queries)
  double wallSeconds = 0;    // the whole render() call as its caller waits for it; never the build
  std::string engine;        // e.g. "naive", "embree", "vulkan:pipeline"
  std::string device;        // CPU model or GPU name
  std::uint32_t threads = 1;
  // Samples every pixel holds: settings.spp when the render finished, fewer when the progress
  // callback stopped it early (the image is then the mean of these samples, a partial render).
  std::uint32_t samplesDone = 0;
  // Engine-specific figures for --stats, name -> value (e.g. embree's "bvh_bytes_per_triangle").
  std::vector<std::pair<std::string, double>> extra;
  CostImage cost;  // per-pixel rays (and CPU time) when EngineOptions::costImage; empty otherwise
};

// Where a render stands, reported during each sample pass and at its end (GPU: after each submit).
struct RenderProgress {
  double fraction = 0;            // pixel-samples traced / width x height x spp, in [0, 1]
  std::uint32_t samplesDone = 0;  // complete sample passes: every pixel holds this many samples
  std::uint64_t rays = 0;         // traced so far; 0 when the engine does not count them
  double seconds = 0;             // tracing time so far
};

// Called from a rendering thread (one at a time), possibly several times per pass; may be empty.
// Returning false asks the engine to stop once the pass in flight has finished: render() then
// returns the samples of the complete passes (RenderResult::samplesDone < spp).
using ProgressFn = std::function<bool(const RenderProgress&)>;

// Per-engine options the front end forwards (engines ignore what does not concern them).
struct EngineOptions {
  std::uint32_t threads = 0;     // CPU engines; 0 = all cores
  bool doublePrecision = false;  // naive engine: --real double
  bool watertight = false;       // naive engine: Woop-Benthin-Wald triangle test (--watertight)
  std::string mode = "auto";     // vulkan: auto | query | pipeline
  int device = -1;               // vulkan: device index, -1 = first with ray tracing
  bool specialize = true;        // compile only the scene's features: Vulkan specialization constants,
                                 // CPU integrator template variants (--no-specialize)
  bool countRays = true;         // vulkan: ray counters (timing runs turn them off)
  bool robustBuild = false;      // embree: RTC_SCENE_FLAG_ROBUST
  std::string trace = "packet";  // embree: packet | wavefront | single (--trace)
  float minWeight = 0.0f;        // skip secondary branches whose path weight falls below it
  bool costImage = false;        // fill RenderResult::cost (--cost-image); off, renders pay nothing for it
};

class Engine {
 public:
  virtual ~Engine() = default;
  virtual std::string name() const = 0;
  // Builds acceleration structures for the scene; throws rtb::Error (e.g. out of memory). The
  // scene must outlive every render() after it: CPU engines read it while tracing.
  virtual void build(const FlatScene& scene) = 0;
  // Renders the built scene; throws rtb::Error on device failure. The same in every engine: its
  // renderSamples() step, timed (wallSeconds), and what every result carries around it.
  RenderResult render(const RenderSettings& settings, const ProgressFn& progress);
  // The ray tree of pixel (x, y) in canonical order (rtb/ray_record.h): every sample, or only
  // `sample`; settings as for render(), within whose image and spp the caller has checked the pixel
  // and the sample to lie. Throws rtb::Error where the engine cannot trace one pixel.
  virtual std::vector<RayRecord> tracePixel(const RenderSettings& settings, std::uint32_t x, std::uint32_t y,
                                            std::optional<std::uint32_t> sample) = 0;
  // Vulkan: whether the next renders count rays (the counters cost GPU time); CPU engines always count.
  virtual void setCountRays(bool on) { (void)on; }
  // Host memory the engine will allocate for a scene of `triangles` triangles beyond the scene
  // itself (acceleration structure, per-thread state), so a run that cannot fit is refused before
  // it starts. GPU engines check device memory themselves.
  virtual std::uint64_t estimateHostBytes(std::uint64_t triangles, const RenderSettings& settings) const {
    (void)triangles, (void)settings;
    return 0;
  }

 protected:
  // The engine's own step: traces settings.spp samples of every pixel, or the complete passes
  // before `progress` asked to stop, and fills r.image (their mean), r.rays, r.renderSeconds and
  // its own r.extra and r.cost. Returns the samples every pixel holds (RenderResult::samplesDone).
  virtual std::uint32_t renderSamples(const RenderSettings& settings, const ProgressFn& progress, RenderResult& r) = 0;
  // RenderResult::device: the host CPU's model unless the engine renders elsewhere.
  virtual std::string deviceName() const {
    const std::string model = cpuModelName();
    return model.empty() ? "CPU" : model;
  }
  virtual std::uint32_t threadCount() const { return 1; }

  double m_buildSeconds = 0;  // the whole last build() call, set by build() (RenderResult::buildSeconds)
};

inline RenderResult Engine::render(const RenderSettings& settings, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  RenderResult r;
  r.samplesDone = renderSamples(settings, progress, r);
  RTB_CHECK(r.samplesDone <= settings.spp);
  r.engine = name();
  r.device = deviceName();
  r.threads = threadCount();
  r.buildSeconds = m_buildSeconds;
  r.wallSeconds = secondsSince(t0);  // the whole call as the caller waits for it; never the build
  return r;
}

}  // namespace rtb
