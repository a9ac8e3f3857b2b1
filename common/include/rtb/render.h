// What every engine takes and returns: render settings in, an image, ray counts and timings out.
// Engines are created by name (rtb/engine_registry.h) so the CLIs and the harness drive them alike.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <iterator>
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
  std::uint64_t total() const;
  RayCounts& operator+=(const RayCounts& o);
  bool operator==(const RayCounts&) const = default;
};

// The one list of ray kinds, in RayKind order: the name of each (ray records, the stats JSON's
// "rays", rtbench's rays_NAME columns and counters, the lock file's order) and its count.
struct RayKindInfo {
  RayKind kind;
  const char* name;
  std::uint64_t RayCounts::*count;
};
inline constexpr RayKindInfo kRayKinds[] = {{RayKind::Primary, "primary", &RayCounts::primary},
                                            {RayKind::Reflection, "reflection", &RayCounts::reflection},
                                            {RayKind::Refraction, "refraction", &RayCounts::refraction},
                                            {RayKind::Shadow, "shadow", &RayCounts::shadow}};
static_assert(std::size(kRayKinds) == 4 && kRayKinds[3].kind == RayKind::Shadow, "kRayKinds in RayKind order");

inline std::uint64_t RayCounts::total() const {
  std::uint64_t t = 0;
  for (const RayKindInfo& k : kRayKinds) t += this->*k.count;
  return t;
}
inline RayCounts& RayCounts::operator+=(const RayCounts& o) {
  for (const RayKindInfo& k : kRayKinds) this->*k.count += o.*k.count;
  return *this;
}

struct RenderResult {
  Image image;
  RayCounts rays;
  // The same intervals in every engine (docs/harness.md "rtbench.csv column dictionary"):
  double buildSeconds = 0;   // the whole build() call: acceleration structures (GPU: and the buffer uploads)
  double renderSeconds = 0;  // tracing only (CPU: the render call to the finished image; GPU: timestamp queries)
  double wallSeconds = 0;    // the whole render() call as its caller waits for it; never the build
  std::string engine;        // e.g. "naive", "embree", "vulkan:pipeline"
  std::string device;        // CPU model or GPU name
  std::string deviceId;      // which physical device, where a model names several (GPU: index, UUID, PCI)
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
  // RenderResult::deviceId: empty unless the engine renders on one of several identical devices.
  virtual std::string deviceId() const { return {}; }
  virtual std::uint32_t threadCount() const { return 1; }

  double m_buildSeconds = 0;  // the whole last build() call, set by build() (RenderResult::buildSeconds)
};

// The window's pixels of a full-size image (or cost image), as an image of the window's size.
inline Image cropImage(const Image& full, const PixelBounds& w) {
  Image out(w.width(), w.height());
  for (std::uint32_t j = 0; j < out.height; ++j)
    for (std::uint32_t i = 0; i < out.width; ++i) out.set(i, j, full.at(w.x0 + i, w.y0 + j));
  return out;
}
inline CostImage cropCostImage(const CostImage& full, const PixelBounds& w) {
  CostImage out;
  out.width = w.width(), out.height = w.height();
  for (std::uint32_t j = w.y0; j < w.y1; ++j)
    for (std::uint32_t i = w.x0; i < w.x1; ++i) {
      const std::size_t p = std::size_t(j) * full.width + i;
      out.rays.push_back(full.rays[p]);
      if (!full.seconds.empty()) out.seconds.push_back(full.seconds[p]);
    }
  return out;
}
// Copies a window's image (a crop render) into its place in the full image.
inline void pasteImage(Image& full, const Image& crop, const PixelBounds& w) {
  RTB_CHECK(crop.width == w.width() && crop.height == w.height() && w.x1 <= full.width && w.y1 <= full.height);
  for (std::uint32_t j = 0; j < crop.height; ++j)
    for (std::uint32_t i = 0; i < crop.width; ++i) full.set(w.x0 + i, w.y0 + j, crop.at(i, j));
}
// The image cut into n bands of whole rows (as equal as rows allow; fewer when it has fewer rows):
// the crops of a render measured piecewise, which stitched give the whole render.
inline std::vector<PixelBounds> rowBands(const RenderSettings& s, std::uint32_t n) {
  n = std::max<std::uint32_t>(1, std::min(n, s.height));
  std::vector<PixelBounds> bands;
  for (std::uint32_t b = 0; b < n; ++b)
    bands.push_back({0, s.width, std::uint32_t(std::uint64_t(s.height) * b / n),
                     std::uint32_t(std::uint64_t(s.height) * (b + 1) / n)});
  return bands;
}

inline RenderResult Engine::render(const RenderSettings& settings, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  RenderResult r;
  const PixelBounds window = renderWindow(settings);
  RTB_CHECK(window.x0 < window.x1 && window.x1 <= settings.width && window.y0 < window.y1 &&
            window.y1 <= settings.height);
  r.samplesDone = renderSamples(settings, progress, r);
  RTB_CHECK(r.samplesDone <= settings.spp);
  // Engines trace only the window's pixels (at the full image's pixel indices); one that keeps
  // full-size buffers (the GPU's) is cut to the window here, so every result is the window alone.
  if (r.image.width == settings.width && r.image.height == settings.height && !settings.crop.whole())
    r.image = cropImage(r.image, window);
  if (r.cost.width == settings.width && r.cost.height == settings.height && !settings.crop.whole())
    r.cost = cropCostImage(r.cost, window);
  RTB_CHECK(r.image.width == window.width() && r.image.height == window.height());
  r.engine = name();
  r.device = deviceName();
  r.deviceId = deviceId();
  r.threads = threadCount();
  r.buildSeconds = m_buildSeconds;
  // The whole call as the caller waits for it; never the build. Engines leave it to this wrapper;
  // only the tests' fake engines report one of their own (a modelled time).
  if (r.wallSeconds == 0) r.wallSeconds = secondsSince(t0);
  return r;
}

}  // namespace rtb
