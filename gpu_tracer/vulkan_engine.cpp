#include "vulkan_engine.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>

#include "accel.h"
#include "debug_buffers.h"
#include "rtb/error.h"
#include "shaders/host_device.h"
#include "spirv/closest_hit_rchit.h"
#include "spirv/miss_rmiss.h"
#include "spirv/shadow_rmiss.h"
#include "spirv/trace_pipeline_rgen.h"
#include "spirv/trace_pipeline_subgroup_rgen.h"
#include "spirv/trace_query_comp.h"
#include "vk_context.h"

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

VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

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
  }

  ~VulkanEngine() override {
    if (m_ctx.device) vkDeviceWaitIdle(m_ctx.device);
  }

  std::string name() const override { return m_query ? "vulkan:query" : "vulkan:pipeline"; }
  std::string deviceName() const override { return m_ctx.info.name; }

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
      materials.push_back({m.albedo, std::uint32_t(m.type), std::uint32_t(m.pattern), cs.x, cs.y, m.stripeScale, m.ior});
    }
    m_materials = m_ctx.upload(materials.data(), materials.size() * sizeof(materials[0]), storage, "materials");
    std::vector<gpu::GpuLight> lights;
    for (const Light& l : scene.lights)
      lights.push_back({l.direction, std::uint32_t(l.type), l.position, l.color * l.intensity});
    m_lights = m_ctx.upload(lights.data(), lights.size() * sizeof(gpu::GpuLight), storage, "lights");
    const double upload = secondsSince(t0);

    m_accel.emplace(m_ctx, m_positions, scene);
    const AccelStats& a = m_accel->stats();
    m_buildStats = {a.blasSeconds * 1e3, a.compactSeconds * 1e3, a.tlasSeconds * 1e3, upload * 1e3,
                    a.blasBytes,         a.compactedBytes,       a.tlasBytes,         a.blasCount, tris};
    m_scene = &scene;
    m_built = true;
    // The whole build() as in the CPU engines: uploads, acceleration structures and their waits.
    m_buildSeconds = secondsSince(t0);
  }

  std::uint32_t renderSamples(const RenderSettings& settings, const ProgressFn& progress, RenderResult& r) override {
    if (!m_built) throw Error("vulkan: no scene is built (render() needs a successful build() first)");
    if (settings.width == 0 || settings.height == 0 || settings.spp == 0)
      throw Error("vulkan: width, height and spp must be at least 1");
    const FlatScene& scene = *m_scene;
    const std::uint64_t pixels = std::uint64_t(settings.width) * settings.height;

    const auto tPipeline = Clock::now();
    m_traceCapacity = 0;
    const VkPipeline pipeline = pipelineFor(settings);
    const double pipelineSeconds = secondsSince(tPipeline);
    prepareFrame(settings, pixels);

    // Bounded submits: a band of rows of one sample, or whole frames of several samples. A frame
    // is complete (a sample pass, in the CPU engines' words) whenever `row` is back at 0: only
    // there may a stop asked for by `progress` end the render.
    std::uint32_t k = 0, row = 0;
    std::uint64_t work = kFirstSubmitSamples, done = 0;
    const std::uint64_t total = pixels * settings.spp;
    bool first = true, stop = false;
    const bool liveRays = progress && m_options.countRays;
    while (k < settings.spp && !(stop && row == 0)) {
      gpu::BatchPush b{};
      if (row == 0 && work >= pixels) {
        b = {0, settings.height, k, k + std::uint32_t(std::min<std::uint64_t>(settings.spp - k, work / pixels))};
      } else {
        const std::uint64_t rows = std::max<std::uint64_t>(1, work / settings.width);
        b = {row, std::uint32_t(std::min<std::uint64_t>(settings.height, row + rows)), k, k + 1};
      }
      const double seconds = submitBatch(pipeline, b, settings, first, liveRays);
      first = false;
      const std::uint64_t samples = std::uint64_t(b.rowEnd - b.rowBegin) * settings.width * (b.sppEnd - b.sppBegin);
      r.renderSeconds += seconds;
      done += samples;
      if (b.rowBegin == 0 && b.rowEnd == settings.height) {
        k = b.sppEnd;
      } else if ((row = b.rowEnd) == settings.height) {
        row = 0, ++k;
      }
      const double rate = double(samples) / std::max(seconds, 1e-6);
      work = std::clamp<std::uint64_t>(std::uint64_t(rate * kSubmitTargetSeconds), settings.width, 4 * work);
      if (progress && !progress(RenderProgress{double(done) / double(total), k, liveRays ? countersTotal() : 0,
                                               r.renderSeconds}))
        stop = true;
    }

    // Read back the sums and the counters; the mean is formed here as the CPU engines form it.
    const auto tReadback = Clock::now();
    const VkDeviceSize accumBytes = pixels * 3 * sizeof(float);
    Buffer readback = m_ctx.createBuffer(accumBytes + 8 * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                         MemoryKind::HostVisible, "image readback");
    m_ctx.submitAndWait([&](VkCommandBuffer cmd) {
      VkBufferCopy a{0, 0, accumBytes};
      vkCmdCopyBuffer(cmd, m_accum.handle, readback.handle, 1, &a);
      VkBufferCopy c{0, accumBytes, 8 * sizeof(std::uint32_t)};
      vkCmdCopyBuffer(cmd, m_counters.handle, readback.handle, 1, &c);
    });
    const float* sums = static_cast<const float*>(readback.mapped);
    r.image = Image(settings.width, settings.height);
    const float spp = float(k);
    for (std::size_t i = 0; i < pixels * 3; ++i) r.image.rgb[i] = sums[i] / spp;
    std::uint32_t c[8];
    std::memcpy(c, static_cast<const char*>(readback.mapped) + accumBytes, sizeof c);
    auto counter = [&](std::uint32_t kind) { return std::uint64_t(c[2 * kind + 1]) << 32 | c[2 * kind]; };
    r.rays.primary = counter(gpu::kRayPrimary);
    r.rays.reflection = counter(gpu::kRayReflection);
    r.rays.refraction = counter(gpu::kRayRefraction);
    r.rays.shadow = counter(gpu::kRayShadow);
    if (m_options.costImage) r.cost = {settings.width, settings.height, m_debug.costRays(pixels), {}};
    (void)scene;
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
    const gpu::BatchPush b{y, y + 1, sample.value_or(0), sample ? *sample + 1 : settings.spp};
    m_traceX = x, m_traceY = y;
    for (std::uint32_t capacity = 4096;;) {
      m_traceCapacity = capacity;
      const VkPipeline pipeline = pipelineFor(settings);
      prepareFrame(settings, pixels);
      submitBatch(pipeline, b, settings, true, false);
      const std::uint32_t n = m_debug.traceCount();
      if (n <= capacity) {
        m_traceCapacity = 0;
        return m_debug.traceRecords();
      }
      capacity = n;
    }
  }

  const VulkanBuildStats* buildStats() const { return m_built ? &m_buildStats : nullptr; }

 private:
  struct RtPipeline {
    Pipeline pipeline;
    Buffer sbt;
    VkStridedDeviceAddressRegionKHR raygen{}, miss{}, hit{}, callable{};
  };

  void createLayouts() {
    const VkDevice dev = m_ctx.device;
    std::array<VkDescriptorSetLayoutBinding, gpu::kBindingCount> b{};
    for (std::uint32_t i = 0; i < gpu::kBindingCount; ++i) {
      b[i].binding = i;
      b[i].descriptorCount = 1;
      b[i].stageFlags = m_stages;
      b[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    }
    b[gpu::kBindingTlas].descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR;
    b[gpu::kBindingFrame].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    li.bindingCount = std::uint32_t(b.size());
    li.pBindings = b.data();
    VkDescriptorSetLayout setLayout;
    RTB_VK(vkCreateDescriptorSetLayout(dev, &li, nullptr, &setLayout));
    m_setLayout = DescriptorSetLayout(dev, setLayout);
    m_layout = pipelineLayout(dev, setLayout, VkPushConstantRange{m_stages, 0, sizeof(gpu::BatchPush)});
    const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, 1},
                                          {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1},
                                          {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, gpu::kBindingCount - 2}};
    VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpi.maxSets = 1;
    dpi.poolSizeCount = 3;
    dpi.pPoolSizes = sizes;
    VkDescriptorPool pool;
    RTB_VK(vkCreateDescriptorPool(dev, &dpi, nullptr, &pool));
    m_descriptorPool = DescriptorPool(dev, pool);
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pool;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &setLayout;
    RTB_VK(vkAllocateDescriptorSets(dev, &ai, &m_set));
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
    v[gpu::kSpecMirror] = all || m_features.mirror;
    v[gpu::kSpecDielectric] = all || m_features.dielectric;
    v[gpu::kSpecLights] = all || m_features.lights();
    v[gpu::kSpecPointLight] = all || m_features.pointLight;
    v[gpu::kSpecStripes] = all || m_features.stripes;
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
    std::array<VkSpecializationMapEntry, gpu::kSpecCount> entries;
    for (std::uint32_t i = 0; i < gpu::kSpecCount; ++i) entries[i] = {i, i * 4u, 4};
    VkSpecializationInfo spec{gpu::kSpecCount, entries.data(), values.size() * 4, values.data()};
    const VkDevice dev = m_ctx.device;
    RtPipeline p;
    if (m_query) {
      ShaderModule module = shaderModule(dev, trace_query_comp);
      VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
      ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
      ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
      ci.stage.module = module;
      ci.stage.pName = "main";
      ci.stage.pSpecializationInfo = &spec;
      ci.layout = m_layout;
      VkPipeline pl;
      RTB_VK(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &ci, nullptr, &pl));
      p.pipeline = Pipeline(dev, pl);
    } else {
      createRtPipeline(p, spec);
    }
    auto [it, _] = m_pipelines.emplace(std::move(key), std::move(p));
    m_current = &it->second;
    return it->second.pipeline;
  }

  void createRtPipeline(RtPipeline& p, const VkSpecializationInfo& spec) {
    const VkDevice dev = m_ctx.device;
    ShaderModule rgen = m_ctx.subgroupArithmeticRaygen ? shaderModule(dev, trace_pipeline_subgroup_rgen)
                                                       : shaderModule(dev, trace_pipeline_rgen);
    ShaderModule miss = shaderModule(dev, miss_rmiss), shadow = shaderModule(dev, shadow_rmiss);
    ShaderModule chit = shaderModule(dev, closest_hit_rchit);
    std::array<VkPipelineShaderStageCreateInfo, 4> stages{};
    const std::pair<VkShaderStageFlagBits, VkShaderModule> mods[] = {{VK_SHADER_STAGE_RAYGEN_BIT_KHR, rgen},
                                                                     {VK_SHADER_STAGE_MISS_BIT_KHR, miss},
                                                                     {VK_SHADER_STAGE_MISS_BIT_KHR, shadow},
                                                                     {VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR, chit}};
    for (std::size_t i = 0; i < 4; ++i) {
      stages[i] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
      stages[i].stage = mods[i].first;
      stages[i].module = mods[i].second;
      stages[i].pName = "main";
    }
    stages[0].pSpecializationInfo = &spec;
    std::array<VkRayTracingShaderGroupCreateInfoKHR, 4> groups{};
    for (std::uint32_t i = 0; i < 4; ++i) {
      groups[i] = {VK_STRUCTURE_TYPE_RAY_TRACING_SHADER_GROUP_CREATE_INFO_KHR};
      groups[i].type = VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR;
      groups[i].generalShader = i;
      groups[i].closestHitShader = groups[i].anyHitShader = groups[i].intersectionShader = VK_SHADER_UNUSED_KHR;
    }
    groups[3].type = VK_RAY_TRACING_SHADER_GROUP_TYPE_TRIANGLES_HIT_GROUP_KHR;
    groups[3].generalShader = VK_SHADER_UNUSED_KHR;
    groups[3].closestHitShader = 3;
    VkRayTracingPipelineCreateInfoKHR ci{VK_STRUCTURE_TYPE_RAY_TRACING_PIPELINE_CREATE_INFO_KHR};
    ci.stageCount = 4;
    ci.pStages = stages.data();
    ci.groupCount = 4;
    ci.pGroups = groups.data();
    ci.maxPipelineRayRecursionDepth = 1;  // raygen traces; hit and miss shaders never do
    ci.layout = m_layout;
    VkPipeline pl;
    RTB_VK(vkCreateRayTracingPipelinesKHR(dev, VK_NULL_HANDLE, VK_NULL_HANDLE, 1, &ci, nullptr, &pl));
    p.pipeline = Pipeline(dev, pl);

    // Shader binding table: raygen | miss, shadow miss | hit group, each region base-aligned.
    const auto& rp = m_ctx.rtProps;
    const VkDeviceSize handle = rp.shaderGroupHandleSize;
    const VkDeviceSize stride = alignUp(handle, rp.shaderGroupHandleAlignment);
    const VkDeviceSize base = rp.shaderGroupBaseAlignment;
    const VkDeviceSize rgenSize = alignUp(stride, base), missSize = alignUp(2 * stride, base), hitSize = alignUp(stride, base);
    std::vector<std::uint8_t> handles(4 * handle);
    RTB_VK(vkGetRayTracingShaderGroupHandlesKHR(dev, p.pipeline, 0, 4, handles.size(), handles.data()));
    std::vector<std::uint8_t> table(rgenSize + missSize + hitSize + base, 0);
    p.sbt = m_ctx.createBuffer(table.size(),
                               VK_BUFFER_USAGE_SHADER_BINDING_TABLE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT |
                                   VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               MemoryKind::DeviceLocal, "shader binding table");
    const VkDeviceAddress start = alignUp(p.sbt.address, base);
    const VkDeviceSize shift = start - p.sbt.address;
    std::memcpy(&table[shift], &handles[0], handle);
    std::memcpy(&table[shift + rgenSize], &handles[handle], handle);
    std::memcpy(&table[shift + rgenSize + stride], &handles[2 * handle], handle);
    std::memcpy(&table[shift + rgenSize + missSize], &handles[3 * handle], handle);
    Buffer staging = m_ctx.createBuffer(table.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryKind::HostVisible, "SBT staging");
    std::memcpy(staging.mapped, table.data(), table.size());
    m_ctx.submitAndWait([&](VkCommandBuffer cmd) {
      VkBufferCopy c{0, 0, table.size()};
      vkCmdCopyBuffer(cmd, staging.handle, p.sbt.handle, 1, &c);
    });
    p.raygen = {start, rgenSize, rgenSize};
    p.miss = {start + rgenSize, stride, missSize};
    p.hit = {start + rgenSize + missSize, stride, hitSize};
  }

  // Frame constants, accumulation and counter buffers, descriptor set.
  void prepareFrame(const RenderSettings& s, std::uint64_t pixels) {
    const FlatScene& scene = *m_scene;
    gpu::FrameParams f{};
    f.camPos = scene.camPos, f.camRight = scene.camRight, f.camUp = scene.camUp, f.camBack = scene.camBack;
    f.tanHalfFov = float(std::tan(double(scene.fovDeg) * 3.14159265358979323846 / 360.0));
    f.aspect = float(s.width) / float(s.height);
    f.bias = s.bias;
    f.minWeight = m_options.minWeight;
    f.background = scene.background;
    f.width = s.width, f.height = s.height, f.spp = s.spp, f.maxDepth = s.maxDepth, f.seed = s.seed;
    f.offsetMode = std::uint32_t(s.offset);
    f.lightCount = std::uint32_t(scene.lights.size());
    f.traceX = m_traceX, f.traceY = m_traceY, f.traceCapacity = m_traceCapacity;
    m_debug.prepare(m_ctx, m_options.costImage ? pixels : 0, m_traceCapacity);
    if (!m_frame.handle)
      m_frame = m_ctx.createBuffer(sizeof f, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, MemoryKind::HostVisible, "frame constants");
    std::memcpy(m_frame.mapped, &f, sizeof f);
    const VkDeviceSize accumBytes = pixels * 3 * sizeof(float);
    if (m_accum.size != accumBytes)
      m_accum = m_ctx.createBuffer(accumBytes,
                                   VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                       VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   MemoryKind::DeviceLocal, "image accumulation buffer");
    if (!m_counters.handle)
      m_counters = m_ctx.createBuffer(8 * sizeof(std::uint32_t),
                                      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                          VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                      MemoryKind::DeviceLocal, "ray counters");
    if (!m_countersHost.handle)
      m_countersHost = m_ctx.createBuffer(8 * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                          MemoryKind::HostVisible, "ray counters for progress");

    const VkAccelerationStructureKHR tlas = m_accel->tlas();
    VkWriteDescriptorSetAccelerationStructureKHR asw{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
    asw.accelerationStructureCount = 1;
    asw.pAccelerationStructures = &tlas;
    const Buffer* buffers[gpu::kBindingCount] = {nullptr,    &m_frame,     &m_positions, &m_normals,
                                                 &m_uvs,     &m_meshes,    &m_materials, &m_lights,
                                                 &m_accum,   &m_counters,  &m_debug.trace(), &m_debug.cost()};
    std::array<VkDescriptorBufferInfo, gpu::kBindingCount> infos{};
    std::array<VkWriteDescriptorSet, gpu::kBindingCount> writes{};
    for (std::uint32_t i = 0; i < gpu::kBindingCount; ++i) {
      writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      writes[i].dstSet = m_set;
      writes[i].dstBinding = i;
      writes[i].descriptorCount = 1;
      if (i == gpu::kBindingTlas) {
        writes[i].descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR;
        writes[i].pNext = &asw;
      } else {
        writes[i].descriptorType =
            i == gpu::kBindingFrame ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        infos[i] = {buffers[i]->handle, 0, VK_WHOLE_SIZE};
        writes[i].pBufferInfo = &infos[i];
      }
    }
    vkUpdateDescriptorSets(m_ctx.device, gpu::kBindingCount, writes.data(), 0, nullptr);
  }

  // The ray counters as the last submit with copyCounters left them.
  std::uint64_t countersTotal() const {
    std::uint32_t c[8];
    std::memcpy(c, m_countersHost.mapped, sizeof c);
    std::uint64_t sum = 0;
    for (std::uint32_t kind = 0; kind < 4; ++kind) sum += std::uint64_t(c[2 * kind + 1]) << 32 | c[2 * kind];
    return sum;
  }

  // One bounded submit; returns its GPU time from the timestamp pair around the trace. With
  // copyCounters, the ray counters also land in host memory (countersTotal) for live progress.
  double submitBatch(VkPipeline pipeline, const gpu::BatchPush& b, const RenderSettings& s, bool clear,
                     bool copyCounters) {
    const VkPipelineBindPoint bind = m_query ? VK_PIPELINE_BIND_POINT_COMPUTE : VK_PIPELINE_BIND_POINT_RAY_TRACING_KHR;
    m_ctx.submitAndWait([&](VkCommandBuffer cmd) {
      vkCmdResetQueryPool(cmd, m_timestamps, 0, 2);
      if (clear) {
        vkCmdFillBuffer(cmd, m_accum.handle, 0, VK_WHOLE_SIZE, 0);
        vkCmdFillBuffer(cmd, m_counters.handle, 0, VK_WHOLE_SIZE, 0);
        VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                             m_query ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR,
                             0, 1, &mb, 0, nullptr, 0, nullptr);
      }
      vkCmdBindPipeline(cmd, bind, pipeline);
      vkCmdBindDescriptorSets(cmd, bind, m_layout, 0, 1, &m_set, 0, nullptr);
      vkCmdPushConstants(cmd, m_layout, m_stages, 0, sizeof b, &b);
      const std::uint32_t rows = b.rowEnd - b.rowBegin;
      vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, m_timestamps, 0);
      if (m_query) {
        vkCmdDispatch(cmd, (s.width + gpu::kWorkgroupX - 1) / gpu::kWorkgroupX,
                      (rows + gpu::kWorkgroupY - 1) / gpu::kWorkgroupY, 1);
      } else {
        vkCmdTraceRaysKHR(cmd, &m_current->raygen, &m_current->miss, &m_current->hit, &m_current->callable, s.width,
                          rows, 1);
      }
      vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, m_timestamps, 1);
      if (copyCounters) {
        VkMemoryBarrier toCopy{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        toCopy.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        toCopy.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        vkCmdPipelineBarrier(cmd, m_query ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR,
                             VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &toCopy, 0, nullptr, 0, nullptr);
        VkBufferCopy c{0, 0, 8 * sizeof(std::uint32_t)};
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

  EngineOptions m_options;
  Clock::time_point m_created;
  double m_deviceSeconds = 0;
  Context m_ctx;
  bool m_query = true;
  VkShaderStageFlags m_stages = 0;
  DescriptorSetLayout m_setLayout;
  PipelineLayout m_layout;
  DescriptorPool m_descriptorPool;
  VkDescriptorSet m_set = VK_NULL_HANDLE;
  QueryPool m_timestamps;
  std::map<std::vector<std::uint32_t>, RtPipeline> m_pipelines;
  RtPipeline* m_current = nullptr;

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
