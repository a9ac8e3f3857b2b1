// What every engine takes and returns: render settings in, an image, ray counts and timings out.
// Engines are created by name (rtb/engines.h) so the CLIs and the harness drive them alike.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "rtb/image.h"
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
  // Engine-specific figures for --stats, name -> value (e.g. embree's "bvh_bytes_per_triangle").
  std::vector<std::pair<std::string, double>> extra;
};

// Called from the rendering thread with the fraction done in [0, 1]; may be empty.
using ProgressFn = std::function<void(double)>;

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
};

class Engine {
 public:
  virtual ~Engine() = default;
  virtual std::string name() const = 0;
  // Builds acceleration structures for the scene; throws rtb::Error (e.g. out of memory). The
  // scene must outlive every render() after it: CPU engines read it while tracing.
  virtual void build(const FlatScene& scene) = 0;
  // Renders the built scene; throws rtb::Error on device failure. Fills buildSeconds from build().
  virtual RenderResult render(const RenderSettings& settings, const ProgressFn& progress) = 0;
  // Host memory the engine will allocate for a scene of `triangles` triangles beyond the scene
  // itself (acceleration structure, per-thread state), so a run that cannot fit is refused before
  // it starts. GPU engines check device memory themselves.
  virtual std::uint64_t estimateHostBytes(std::uint64_t triangles, const RenderSettings& settings) const {
    (void)triangles, (void)settings;
    return 0;
  }
};

}  // namespace rtb
