#include "vulkan_engine.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <optional>

#include "accel.h"
#include "debug_buffers.h"
#include "rtb/error.h"
#include "rtb/shading.h"
#include "../common/shading/host_device.h"
#include "vk_context.h"
#include "vk_descriptors.h"
#include "vk_pipeline.h"
#include "vk_pipeline_cache.h"

namespace rtb {
namespace {

using namespace vk;
using Clock = std::chrono::steady_clock;

static_assert(std::uint32_t(MaterialType::Diffuse) == gpu::kMaterialDiffuse);
static_assert(std::uint32_t(MaterialType::Mirror) == gpu::kMaterialMirror);
static_assert(std::uint32_t(MaterialType::Dielectric) == gpu::kMaterialDielectric);
static_assert(std::uint32_t(Pattern::Stripes) == gpu::kPatternStripes);
static_assert(std::uint32_t(LightType::Distant) == gpu::kLightDistant);
static_assert(std::uint32_t(LightType::Point) == gpu::kLightPoint);
static_assert(std::uint32_t(OffsetMode::Robust) == gpu::kOffsetRobust);

// Each submit is sized from the throughput measured on the previous ones to take about this much
// GPU time, far below any driver watchdog; the first one is tiny and each grows at most 4x.
constexpr double kSubmitTargetSeconds = 0.2;
constexpr std::uint64_t kFirstSubmitSamples = 16384;  // pixel-samples

// The shaders count rays by RayKind id (host_device.h's kRay*).
static_assert(gpu::kRayKinds == std::size(kRayKinds) && gpu::kRayPrimary == std::uint32_t(RayKind::Primary) &&
              gpu::kRayReflection == std::uint32_t(RayKind::Reflection) &&
              gpu::kRayRefraction == std::uint32_t(RayKind::Refraction) &&
              gpu::kRayShadow == std::uint32_t(RayKind::Shadow));

// The ray-counter buffer (kBindingCounters): a 64-bit counter per ray kind as (low, high) words.
constexpr VkDeviceSize kCounterBytes = 2 * gpu::kRayKinds * sizeof(std::uint32_t);
std::array<std::uint64_t, gpu::kRayKinds> rayCounters(const void* buffer) {
  std::uint32_t c[2 * gpu::kRayKinds];
  std::memcpy(c, buffer, sizeof c);
  std::array<std::uint64_t, gpu::kRayKinds> n;
  for (std::uint32_t kind = 0; kind < gpu::kRayKinds; ++kind)
    n[kind] = std::uint64_t(c[2 * kind + 1]) << 32 | c[2 * kind];
  return n;
}

class VulkanEngine final : public Engine {
 public:
  explicit VulkanEngine(const EngineOptions& options)
      : m_options(options), m_created(Clock::now()), m_ctx(options.device) {
    m_deviceSeconds = secondsSince(m_created);
    const auto& info = m_ctx.info;
    if (options.mode == "query") {
      if (!info.canQuery())
        throw Error("--mode query: Vulkan device " + info.name + " cannot run the ray-query path: " + info.queryWhyNot +
                    (info.canPipeline() ? " (use --mode pipeline)" : ""));
      m_query = true;
    } else if (options.mode == "pipeline") {
      if (!info.canPipeline())
        throw Error("--mode pipeline: Vulkan device " + info.name + " cannot run the ray-tracing-pipeline path: " +
                    info.pipelineWhyNot + (info.canQuery() ? " (use --mode query)" : ""));
      m_query = false;
    } else if (options.mode == "auto") {
      m_query = info.canQuery();
    } else {
      throw Error("--mode " + options.mode + ": expected auto, query or pipeline");
    }
    m_stages = m_query ? VK_SHADER_STAGE_COMPUTE_BIT : VK_SHADER_STAGE_RAYGEN_BIT_KHR;
    createLayouts();
    m_pipelineCache = std::make_unique<PipelineCacheFile>(m_ctx, engineShaderHash(), pipelineCacheDir());
    warnOnce();
  }

  ~VulkanEngine() override {
    if (m_ctx.device) vkDeviceWaitIdle(m_ctx.device);
  }

  std::string name() const override { return m_query ? "vulkan:query" : "vulkan:pipeline"; }
  std::string deviceName() const override { return m_ctx.info.name; }
  // A node's GPUs share one name: the shards of a Slurm array are told apart by UUID and PCI address.
  std::string deviceId() const override {
    const DeviceInfo& i = m_ctx.info;
    return std::to_string(i.index) + ": " + i.name + "; UUID " + i.uuid + (i.pciBus.empty() ? "" : "; PCI " + i.pciBus);
  }

  void build(const FlatScene& scene) override {
    const auto t0 = Clock::now();
    // Nothing of the scene before survives a build that throws: no statistics, no render.
    m_built = false;
    m_scene = nullptr;
    m_accel.reset();
    m_features = analyzeScene(scene);
    const std::size_t tris = scene.triangleCount();
    if (tris == 0) throw Error("vulkan: the scene has no triangles");
    if (scene.meshFirstTri.size() - 1 > (1u << 24))
      throw Error("vulkan: more than 2^24 meshes (the TLAS custom index has 24 bits)");

    constexpr VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    m_positions = m_ctx.upload(scene.p.data(), scene.p.size() * sizeof(glm::vec3),
                               storage | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT |
                                   VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR,
                               "triangle positions");
    m_normals = m_ctx.upload(scene.n.data(), scene.n.size() * sizeof(glm::vec3), storage, "normals");
    m_uvs = m_ctx.upload(scene.uv.data(), scene.uv.size() * sizeof(glm::vec2), storage, "uvs");
    std::vector<gpu::GpuMesh> meshes;
    for (std::size_t m = 0; m + 1 < scene.meshFirstTri.size(); ++m)
      meshes.push_back({scene.meshFirstTri[m], scene.meshMaterial[m]});
    m_meshes = m_ctx.upload(meshes.data(), meshes.size() * sizeof(meshes[0]), storage, "meshes");
    std::vector<gpu::GpuMaterial> materials;
    for (const Material& m : scene.materials) {
      const glm::vec2 cs = stripeCosSin(m);
      materials.push_back(
          {m.albedo, std::uint32_t(m.type), std::uint32_t(m.pattern), cs.x, cs.y, m.stripeScale, m.ior});
#define RTB_COPY_MATERIAL_PARAM(type, name, def) materials.back().name = m.name;
      RTB_MATERIAL_PARAMS(RTB_COPY_MATERIAL_PARAM)
#undef RTB_COPY_MATERIAL_PARAM
    }
    m_materials = m_ctx.upload(materials.data(), materials.size() * sizeof(materials[0]), storage, "materials");
    std::vector<gpu::GpuLight> lights;
    for (const Light& l : scene.lights)
      lights.push_back({l.direction, std::uint32_t(l.type), l.position, l.color * l.intensity});
    m_lights = m_ctx.upload(lights.data(), lights.size() * sizeof(gpu::GpuLight), storage, "lights");
    const double upload = secondsSince(t0);

    m_accel.emplace(m_ctx, m_positions, scene);
    const AccelStats& a = m_accel->stats();
    m_buildStats = {a.blasSeconds * 1e3,
                    a.compactSeconds * 1e3,
                    a.tlasSeconds * 1e3,
                    upload * 1e3,
                    a.blasBytes,
                    a.compactedBytes,
                    a.tlasBytes,
                    a.blasCount,
                    tris};
    m_scene = &scene;
    m_built = true;
    // The whole build() as in the CPU engines: uploads, acceleration structures and their waits.
    m_buildSeconds = secondsSince(t0);
  }

  std::uint32_t renderSamples(const RenderSettings& settings, const ProgressFn& progress, RenderResult& r) override {
    if (!m_built) throw Error("vulkan: no scene is built (render() needs a successful build() first)");
    if (settings.width == 0 || settings.height == 0 || settings.spp == 0)
      throw Error("vulkan: width, height and spp must be at least 1");
    const std::uint64_t pixels = std::uint64_t(settings.width) * settings.height;
    // A --crop traces the window's pixels only, at their full-image pixel indices (the same seeds);
    // the buffers stay full-size and Engine::render cuts the window out.
    const PixelBounds w = renderWindow(settings);
    const std::uint64_t windowPixels = std::uint64_t(w.width()) * w.height();

    const auto tPipeline = Clock::now();
    m_traceCapacity = 0;
    const VkPipeline pipeline = pipelineFor(settings);
    const double pipelineSeconds = secondsSince(tPipeline);
    prepareFrame(settings, pixels);

    // Bounded submits: a band of rows of one sample, or whole frames of several samples. A frame
    // is complete (a sample pass, in the CPU engines' words) whenever `row` is back at 0: only
    // there may a stop asked for by `progress` end the render.
    std::uint32_t k = 0, row = w.y0;
    std::uint64_t work = kFirstSubmitSamples, done = 0;
    const std::uint64_t total = windowPixels * settings.spp;
    bool first = true, stop = false;
    const bool liveRays = progress && m_options.countRays;
    while (k < settings.spp && !(stop && row == w.y0)) {
      gpu::BatchPush b{};
      if (row == w.y0 && work >= windowPixels) {
        b = {w.y0, w.y1, k, k + std::uint32_t(std::min<std::uint64_t>(settings.spp - k, work / windowPixels))};
      } else {
        const std::uint64_t rows = std::max<std::uint64_t>(1, work / w.width());
        b = {row, std::uint32_t(std::min<std::uint64_t>(w.y1, row + rows)), k, k + 1};
      }
      b.colBegin = w.x0, b.colEnd = w.x1;
      const double seconds = submitBatch(pipeline, b, first, liveRays);
      first = false;
      const std::uint64_t samples = std::uint64_t(b.rowEnd - b.rowBegin) * w.width() * (b.sppEnd - b.sppBegin);
      r.renderSeconds += seconds;
      done += samples;
      if (b.rowBegin == w.y0 && b.rowEnd == w.y1) {
        k = b.sppEnd;
      } else if ((row = b.rowEnd) == w.y1) {
        row = w.y0, ++k;
      }
      const double rate = double(samples) / std::max(seconds, 1e-6);
      work = std::clamp<std::uint64_t>(std::uint64_t(rate * kSubmitTargetSeconds), w.width(), 4 * work);
      if (progress &&
          !progress(RenderProgress{double(done) / double(total), k, liveRays ? countersTotal() : 0, r.renderSeconds}))
        stop = true;
    }

    // Read back the sums and the counters; the mean is formed here as the CPU engines form it.
    const auto tReadback = Clock::now();
    const VkDeviceSize accumBytes = pixels * 3 * sizeof(float);
    Buffer readback = m_ctx.createBuffer(accumBytes + kCounterBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                         MemoryKind::HostVisible, "image readback");
    m_ctx.submitAndWait([&](VkCommandBuffer cmd) {
      VkBufferCopy a{0, 0, accumBytes};
      vkCmdCopyBuffer(cmd, m_accum.handle, readback.handle, 1, &a);
      VkBufferCopy c{0, accumBytes, kCounterBytes};
      vkCmdCopyBuffer(cmd, m_counters.handle, readback.handle, 1, &c);
    });
    const float* sums = static_cast<const float*>(readback.mapped);
    r.image = Image(settings.width, settings.height);
    const float spp = float(k);
    for (std::size_t i = 0; i < pixels * 3; ++i) r.image.rgb[i] = sums[i] / spp;
    const auto counter = rayCounters(static_cast<const char*>(readback.mapped) + accumBytes);
    for (const RayKindInfo& k : kRayKinds) r.rays.*k.count = counter[std::uint32_t(k.kind)];
    if (m_options.costImage) r.cost = {settings.width, settings.height, m_debug.costRays(pixels), {}};
    const double readbackSeconds = secondsSince(tReadback);
    // Where a cold start goes (scripts/cold_start.py): device creation happens once per engine, the
    // pipeline compiles on the first render of each specialization, the rest on every render.
    r.extra = {{"phase_device_seconds", m_deviceSeconds},
               {"phase_upload_seconds", m_buildStats.uploadMs * 1e-3},
               {"phase_blas_seconds", m_accel->stats().blasSeconds},
               {"phase_compact_seconds", m_accel->stats().compactSeconds},
               {"phase_tlas_seconds", m_accel->stats().tlasSeconds},
               {"phase_pipeline_seconds", pipelineSeconds},
               {"phase_readback_seconds", readbackSeconds}};
    return k;
  }

  // One submit of row y for the samples asked, by the pipeline specialized to record pixel (x, y);
  // again with room for every ray when the first buffer was too small.
  std::vector<RayRecord> tracePixel(const RenderSettings& settings, std::uint32_t x, std::uint32_t y,
                                    std::optional<std::uint32_t> sample) override {
    if (!m_built) throw Error("vulkan: no scene is built (tracePixel() needs a successful build() first)");
    const std::uint64_t pixels = std::uint64_t(settings.width) * settings.height;
    const gpu::BatchPush b{y, y + 1, sample.value_or(0), sample ? *sample + 1 : settings.spp, 0, settings.width};
    m_traceX = x, m_traceY = y;
    for (std::uint32_t capacity = 4096;;) {
      m_traceCapacity = capacity;
      const VkPipeline pipeline = pipelineFor(settings);
      prepareFrame(settings, pixels);
      submitBatch(pipeline, b, true, false);
      const std::uint32_t n = m_debug.traceCount();
      if (n <= capacity) {
        m_traceCapacity = 0;
        return m_debug.traceRecords();
      }
      capacity = n;
    }
  }

  // Both counter variants are pipelines of their own (kSpecCountRays), compiled on first use and
  // kept, so switching costs no device, no BVH and no recompile.
  void setCountRays(bool on) override { m_options.countRays = on; }

  const VulkanBuildStats* buildStats() const { return m_built ? &m_buildStats : nullptr; }

 private:
  void createLayouts() {
    const VkDevice dev = m_ctx.device;
    m_descriptors = DescriptorSet(dev, m_stages);
    m_layout = pipelineLayout(dev, m_descriptors.layout(), VkPushConstantRange{m_stages, 0, sizeof(gpu::BatchPush)});
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = 2;
    VkQueryPool qp;
    RTB_VK(vkCreateQueryPool(dev, &qi, nullptr, &qp));
    m_timestamps = QueryPool(dev, qp);
  }

  // Specialization constants for these settings: the scene's features (all on with
  // --no-specialize), the counters, and the stack size from max_depth.
  std::array<std::uint32_t, gpu::kSpecCount> specValues(const RenderSettings& s) const {
    const bool all = !m_options.specialize;
    std::array<std::uint32_t, gpu::kSpecCount> v{};
    for (unsigned id = 0; id < kSceneFeatureCount; ++id) v[id] = all || m_features.uses(id);  // id == kSpec<Name>
    v[gpu::kSpecCountRays] = m_options.countRays;
    // DFS keeps at most one pending reflection per depth level; only dielectrics leave one.
    v[gpu::kSpecStackSize] = (all || m_features.dielectric) ? std::max<std::uint32_t>(1, s.maxDepth) : 1;
    v[gpu::kSpecTracePixel] = m_traceCapacity > 0;
    v[gpu::kSpecCostImage] = m_options.costImage;
    return v;
  }

  VkPipeline pipelineFor(const RenderSettings& s) {
    const auto values = specValues(s);
    std::vector<std::uint32_t> key(values.begin(), values.end());
    if (auto it = m_pipelines.find(key); it != m_pipelines.end()) {
      m_current = &it->second;
      return it->second.pipeline;
    }
    const VkPipelineCache cache = m_pipelineCache->get();
    TracePipeline p = m_query ? createQueryPipeline(m_ctx, m_layout, key, cache)
                              : createRayTracingPipeline(m_ctx, m_layout, key, cache);
    m_pipelineCache->save();  // the next process starts from these binaries
    warnOnce();
    auto [it, _] = m_pipelines.emplace(std::move(key), std::move(p));
    m_current = &it->second;
    return it->second.pipeline;
  }

  // A pipeline cache that could not be used is worth one line, not an error.
  void warnOnce() {
    if (m_pipelineCache->warning().empty() || m_warned) return;
    std::fprintf(stderr, "vulkan: warning: %s\n", m_pipelineCache->warning().c_str());
    m_warned = true;
  }

  // Frame constants, accumulation and counter buffers, descriptor set.
  void prepareFrame(const RenderSettings& s, std::uint64_t pixels) {
    const FlatScene& scene = *m_scene;
    gpu::FrameParams f{};
    f.camPos = scene.camPos, f.camRight = scene.camRight, f.camUp = scene.camUp, f.camBack = scene.camBack;
    const CameraConstants<float> cam = cameraConstants<float>(scene.fovDeg, s.width, s.height);
    f.tanHalfFov = cam.tanHalfFov, f.aspect = cam.aspect;
    f.bias = s.bias;
    f.minWeight = m_options.minWeight;
    f.background = scene.background;
    f.width = s.width, f.height = s.height, f.spp = s.spp, f.maxDepth = s.maxDepth, f.seed = s.seed;
    f.offsetMode = std::uint32_t(s.offset);
    f.lightCount = std::uint32_t(scene.lights.size());
    f.traceX = m_traceX, f.traceY = m_traceY, f.traceCapacity = m_traceCapacity;
    m_debug.prepare(m_ctx, m_options.costImage ? pixels : 0, m_traceCapacity);
    if (!m_frame.handle)
      m_frame =
          m_ctx.createBuffer(sizeof f, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, MemoryKind::HostVisible, "frame constants");
    std::memcpy(m_frame.mapped, &f, sizeof f);
    const VkDeviceSize accumBytes = pixels * 3 * sizeof(float);
    if (m_accum.size != accumBytes)
      m_accum = m_ctx.createBuffer(
          accumBytes,
          VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
          MemoryKind::DeviceLocal, "image accumulation buffer");
    if (!m_counters.handle)
      m_counters = m_ctx.createBuffer(
          kCounterBytes,
          VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
          MemoryKind::DeviceLocal, "ray counters");
    if (!m_countersHost.handle)
      m_countersHost = m_ctx.createBuffer(kCounterBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryKind::HostVisible,
                                          "ray counters for progress");

    BindingBuffers buffers{};
    buffers[gpu::kBindingFrame] = &m_frame;
    buffers[gpu::kBindingPositions] = &m_positions;
    buffers[gpu::kBindingNormals] = &m_normals;
    buffers[gpu::kBindingUvs] = &m_uvs;
    buffers[gpu::kBindingMeshes] = &m_meshes;
    buffers[gpu::kBindingMaterials] = &m_materials;
    buffers[gpu::kBindingLights] = &m_lights;
    buffers[gpu::kBindingAccum] = &m_accum;
    buffers[gpu::kBindingCounters] = &m_counters;
    buffers[gpu::kBindingTrace] = &m_debug.trace();
    buffers[gpu::kBindingCost] = &m_debug.cost();
    m_descriptors.write(m_accel->tlas(), buffers);
  }

  // The ray counters as the last submit with copyCounters left them.
  std::uint64_t countersTotal() const {
    std::uint64_t sum = 0;
    for (const std::uint64_t n : rayCounters(m_countersHost.mapped)) sum += n;
    return sum;
  }

  // One bounded submit; returns its GPU time from the timestamp pair around the trace. With
  // copyCounters, the ray counters also land in host memory (countersTotal) for live progress.
  double submitBatch(VkPipeline pipeline, const gpu::BatchPush& b, bool clear, bool copyCounters) {
    const VkPipelineBindPoint bind = m_query ? VK_PIPELINE_BIND_POINT_COMPUTE : VK_PIPELINE_BIND_POINT_RAY_TRACING_KHR;
    const VkPipelineStageFlags trace =
        m_query ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR;
    m_ctx.submitAndWait([&](VkCommandBuffer cmd) {
      vkCmdResetQueryPool(cmd, m_timestamps, 0, 2);
      if (clear) {
        vkCmdFillBuffer(cmd, m_accum.handle, 0, VK_WHOLE_SIZE, 0);
        vkCmdFillBuffer(cmd, m_counters.handle, 0, VK_WHOLE_SIZE, 0);
        VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, trace, 0, 1, &mb, 0, nullptr, 0, nullptr);
      }
      vkCmdBindPipeline(cmd, bind, pipeline);
      const VkDescriptorSet set = m_descriptors.get();
      vkCmdBindDescriptorSets(cmd, bind, m_layout, 0, 1, &set, 0, nullptr);
      vkCmdPushConstants(cmd, m_layout, m_stages, 0, sizeof b, &b);
      const std::uint32_t rows = b.rowEnd - b.rowBegin;
      vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, m_timestamps, 0);
      if (m_query) {
        vkCmdDispatch(cmd, (b.colEnd - b.colBegin + gpu::kWorkgroupX - 1) / gpu::kWorkgroupX,
                      (rows + gpu::kWorkgroupY - 1) / gpu::kWorkgroupY, 1);
      } else {
        const ShaderBindingTable& t = m_current->sbt;
        vkCmdTraceRaysKHR(cmd, &t.raygen, &t.miss, &t.hit, &t.callable, b.colEnd - b.colBegin, rows, 1);
      }
      vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, m_timestamps, 1);
      if (copyCounters) {
        VkMemoryBarrier toCopy{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        toCopy.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        toCopy.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        vkCmdPipelineBarrier(cmd, trace, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &toCopy, 0, nullptr, 0, nullptr);
        VkBufferCopy c{0, 0, kCounterBytes};
        vkCmdCopyBuffer(cmd, m_counters.handle, m_countersHost.handle, 1, &c);
        VkMemoryBarrier toHost{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        toHost.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        toHost.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &toHost, 0, nullptr,
                             0, nullptr);
      }
    });
    std::uint64_t ts[2];
    RTB_VK(vkGetQueryPoolResults(m_ctx.device, m_timestamps, 0, 2, sizeof ts, ts, sizeof(std::uint64_t),
                                 VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    return m_ctx.ticksToSeconds(ts[0], ts[1]);
  }

  EngineOptions m_options;  // countRays: as setCountRays last set it
  Clock::time_point m_created;
  double m_deviceSeconds = 0;
  Context m_ctx;
  bool m_query = true;
  VkShaderStageFlags m_stages = 0;
  DescriptorSet m_descriptors;
  PipelineLayout m_layout;
  QueryPool m_timestamps;
  std::unique_ptr<PipelineCacheFile> m_pipelineCache;
  bool m_warned = false;
  std::map<std::vector<std::uint32_t>, TracePipeline> m_pipelines;
  TracePipeline* m_current = nullptr;

  const FlatScene* m_scene = nullptr;
  SceneFeatures m_features;
  Buffer m_positions, m_normals, m_uvs, m_meshes, m_materials, m_lights;
  std::optional<SceneAccel> m_accel;
  Buffer m_frame, m_accum, m_counters, m_countersHost;
  DebugBuffers m_debug;
  std::uint32_t m_traceX = 0, m_traceY = 0, m_traceCapacity = 0;  // capacity 0: not tracing
  VulkanBuildStats m_buildStats;
  bool m_built = false;
};

}  // namespace

std::unique_ptr<Engine> makeVulkanEngine(const EngineOptions& options) {
  return std::make_unique<VulkanEngine>(options);
}

std::vector<std::string> listVulkanDevices(std::vector<std::string>* skipped) {
  std::vector<std::string> lines;
  for (const DeviceInfo& d : Context::listDevices(skipped)) lines.push_back(d.describe());
  return lines;
}

const VulkanBuildStats* vulkanBuildStats(const Engine& engine) {
  const auto* v = dynamic_cast<const VulkanEngine*>(&engine);
  return v ? v->buildStats() : nullptr;
}

std::uint64_t vulkanValidationMessages() { return validationMessageCount(); }

}  // namespace rtb
