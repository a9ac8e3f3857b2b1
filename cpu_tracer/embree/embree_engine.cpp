#include "embree/embree_engine.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <optional>
#include <sstream>
#include <vector>

#include "embree/embree_device.h"
#include "embree/embree_intersector.h"
#include "embree/embree_packet_tracer.h"
#include "rtb/error.h"
#include "tile_scheduler.h"
#include "trace_pixel.h"

namespace rtb {
namespace {

std::string mib(std::uint64_t bytes) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(0);
  s << double(bytes) / double(1 << 20) << " MiB";
  return s.str();
}

class EmbreeEngine final : public Engine {
 public:
  EmbreeEngine(const EngineOptions& options, const EmbreeConfig& config) : m_options(options), m_config(config) {
    if (options.doublePrecision) throw Error("--real double: the embree engine traces float rays only");
    RTB_CHECK(config.tileSize > 0);
    RTB_CHECK(config.packetWidth == 0 || config.packetWidth == 4 || config.packetWidth == 8 ||
              config.packetWidth == 16);
    if (options.trace != "packet" && options.trace != "wavefront" && options.trace != "single")
      throw Error("--trace: expected packet, wavefront or single, got '" + options.trace + "'");
    m_threads = options.threads ? options.threads : std::uint32_t(tbb::info::default_concurrency());
  }
  std::string name() const override { return "embree"; }

  void build(const FlatScene& scene) override {
    const auto t0 = std::chrono::steady_clock::now();
    m_isect.reset();
    m_scene = nullptr;
    if (!m_device) m_device.emplace();
    m_packetWidth = m_options.trace == "single" ? 1
                    : m_config.packetWidth      ? m_config.packetWidth
                                                : nativePacketWidth(m_device->handle());

    const std::uint64_t available =
        m_config.memoryLimitBytes ? m_config.memoryLimitBytes : memInfoBytes("MemAvailable").value_or(0);
    EmbreeBuildOptions build;
    build.robust = m_options.robustBuild;
    build.shadows = m_config.shadowMode;
    if (build.shadows == EmbreeShadowMode::Auto)
      build.shadows = m_device->rayMaskSupported() ? EmbreeShadowMode::Masks : EmbreeShadowMode::Scene;
    const std::uint64_t need = EmbreeIntersector::estimatePeakBytes(scene, build.shadows == EmbreeShadowMode::Scene);
    if (available && need > available)
      throw Error("scene too large: " + std::to_string(scene.triangleCount()) + " triangles need about " + mib(need) +
                  " for the Embree BVH, but only " + mib(available) + " of memory is available" +
                  (m_config.memoryLimitBytes ? "" : " (MemAvailable in /proc/meminfo)"));
    m_device->setLimit(available);

    tbb::global_control threads(tbb::global_control::max_allowed_parallelism, m_threads);
    tbb::task_arena arena{int(m_threads)};
    arena.execute([&] { m_isect.emplace(*m_device, scene, build); });
    m_scene = &scene;
    m_variant = featureVariant(analyzeScene(scene), m_options.specialize);
    m_buildSeconds = secondsSince(t0);
  }

  // On the calling thread: one pixel is no work to spread over tiles.
  std::vector<RayRecord> tracePixel(const RenderSettings& settings, std::uint32_t x, std::uint32_t y,
                                    std::optional<std::uint32_t> sample) override {
    RTB_CHECK(m_scene != nullptr);
    std::vector<RayRecord> rays = traceCpuPixel<float>(*m_scene, *m_isect, settings, m_options.minWeight, x, y, sample);
    m_device->throwIfError("tracing a pixel");
    return rays;
  }

 protected:
  std::uint32_t threadCount() const override { return m_threads; }

  std::uint32_t renderSamples(const RenderSettings& settings, const ProgressFn& progress, RenderResult& r) override {
    RTB_CHECK(m_scene != nullptr);
    r.cost = makeCostImage(settings, m_options.costImage);
    CostImage* cost = r.cost.empty() ? nullptr : &r.cost;

    tbb::global_control threads(tbb::global_control::max_allowed_parallelism, m_threads);
    tbb::task_arena arena{int(m_threads)};
    const TileGrid grid(settings, m_config.tileSize, m_config.tileSize);
    std::uint32_t samples = 0;
    auto tbbLoop = [](std::uint32_t n, const auto& body) {
      tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 1),
                        [&](const tbb::blocked_range<std::uint32_t>& range) {
                          for (std::uint32_t t = range.begin(); t != range.end(); ++t) body(t);
                        });
    };
    withFeatureVariant(m_variant, [&](auto variant) {
      using Integrator = WhittedIntegrator<float, EmbreeIntersector, variant.value>;
      const Integrator integrator(*m_scene, *m_isect, settings, m_options.minWeight);
      tbb::enumerable_thread_specific<PacketScratch<Integrator>> scratch;
      const bool wavefront = m_options.trace == "wavefront";
      const auto single = integratorTiles(integrator, cost);
      auto renderTile = [&](const Tile& t, std::uint32_t k0, std::uint32_t k1, glm::vec3* sums, RayCounts& rays) {
        // The cost image times each pixel alone, which packets cannot: it takes the single-ray path.
        switch (cost ? 1 : m_packetWidth) {
          case 4:
            return renderTilePackets<4>(integrator, *m_isect, t.x0, t.x1, t.y0, t.y1, k0, k1, sums, rays,
                                        scratch.local(), wavefront);
          case 8:
            return renderTilePackets<8>(integrator, *m_isect, t.x0, t.x1, t.y0, t.y1, k0, k1, sums, rays,
                                        scratch.local(), wavefront);
          case 16:
            return renderTilePackets<16>(integrator, *m_isect, t.x0, t.x1, t.y0, t.y1, k0, k1, sums, rays,
                                         scratch.local(), wavefront);
          default:
            return single(t, k0, k1, sums, rays);
        }
      };
      arena.execute([&] { samples = renderTiles<float>(settings, grid, m_threads, progress, r, renderTile, tbbLoop); });
    });
    m_device->throwIfError("rendering");

    const EmbreeBuildStats& s = m_isect->stats();
    r.extra = {{"bvh_bytes", double(s.bvhBytes)},
               {"bvh_bytes_per_triangle", s.triangles ? double(s.bvhBytes) / double(s.triangles) : 0.0},
               {"embree_buffer_bytes", double(s.bufferBytes)},
               {"embree_peak_bytes", double(s.peakBytes)},
               {"shadow_masks", s.masks ? 1.0 : 0.0},
               {"packet_width", cost ? 1.0 : double(m_packetWidth)}};
    return samples;
  }

 private:
  EngineOptions m_options;
  EmbreeConfig m_config;
  std::uint32_t m_threads = 1;
  int m_packetWidth = 1;  // 1: single rays
  std::optional<EmbreeDevice> m_device;
  std::optional<EmbreeIntersector> m_isect;  // destroyed before m_device (declared after it)
  const FlatScene* m_scene = nullptr;
  unsigned m_variant = features::kAll;
};

}  // namespace

std::unique_ptr<Engine> makeEmbreeEngine(const EngineOptions& options) {
  return makeEmbreeEngine(options, EmbreeConfig{});
}

std::unique_ptr<Engine> makeEmbreeEngine(const EngineOptions& options, const EmbreeConfig& config) {
  return std::make_unique<EmbreeEngine>(options, config);
}

}  // namespace rtb
