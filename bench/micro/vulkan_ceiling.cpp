#include "vulkan_ceiling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <optional>

#include "common/shading/host_device.h"
#include "gpu_tracer/vk_shader_binding_table.h"
#include "rtb/error.h"
#include "spirv/ceiling_comp.h"
#include "spirv/ceiling_rchit.h"
#include "spirv/ceiling_rgen.h"
#include "spirv/ceiling_rmiss.h"

namespace rtb::bench {

using namespace vk;

const char* gpuPathName(GpuPath p) { return p == GpuPath::Pipeline ? "pipeline" : "query"; }

namespace {

constexpr std::uint32_t kBindings = 4;                         // tlas, rays, answers, firstTri (ceiling.glsl.h)
constexpr std::uint32_t kLaunchWidth = 4096;                   // rays per launch row (pipeline path)
constexpr std::uint32_t kGroupSize = 64, kMaxGroupsX = 65535;  // compute path
constexpr float kFar = 1.0e30f;                                // the engine's kFar

struct Push {
  std::uint32_t count, shadow;
};

VkPipelineShaderStageCreateInfo stage(VkShaderStageFlagBits s, VkShaderModule m) {
  VkPipelineShaderStageCreateInfo i{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  i.stage = s, i.module = m, i.pName = "main";
  return i;
}

// raygen | miss | hit, one shader per group (makeShaderBindingTable's layout).
TracePipeline rayTracingPipeline(Context& ctx, VkPipelineLayout layout) {
  const VkDevice dev = ctx.device;
  ShaderModule rgen = shaderModule(dev, ceiling_rgen), miss = shaderModule(dev, ceiling_rmiss),
               chit = shaderModule(dev, ceiling_rchit);
  const std::array<VkPipelineShaderStageCreateInfo, 3> stages = {stage(VK_SHADER_STAGE_RAYGEN_BIT_KHR, rgen),
                                                                 stage(VK_SHADER_STAGE_MISS_BIT_KHR, miss),
                                                                 stage(VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR, chit)};
  std::array<VkRayTracingShaderGroupCreateInfoKHR, 3> groups{};
  for (std::uint32_t i = 0; i < 3; ++i) {
    groups[i] = {VK_STRUCTURE_TYPE_RAY_TRACING_SHADER_GROUP_CREATE_INFO_KHR};
    groups[i].type = i == 2 ? VK_RAY_TRACING_SHADER_GROUP_TYPE_TRIANGLES_HIT_GROUP_KHR
                            : VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR;
    groups[i].generalShader = i == 2 ? VK_SHADER_UNUSED_KHR : i;
    groups[i].closestHitShader = i == 2 ? 2 : VK_SHADER_UNUSED_KHR;
    groups[i].anyHitShader = groups[i].intersectionShader = VK_SHADER_UNUSED_KHR;
  }
  VkRayTracingPipelineCreateInfoKHR ci{VK_STRUCTURE_TYPE_RAY_TRACING_PIPELINE_CREATE_INFO_KHR};
  ci.stageCount = 3, ci.pStages = stages.data();
  ci.groupCount = 3, ci.pGroups = groups.data();
  ci.maxPipelineRayRecursionDepth = 1;
  ci.layout = layout;
  VkPipeline pl;
  RTB_VK(vkCreateRayTracingPipelinesKHR(dev, VK_NULL_HANDLE, VK_NULL_HANDLE, 1, &ci, nullptr, &pl));
  TracePipeline p;
  p.pipeline = Pipeline(dev, pl);
  p.sbt = makeShaderBindingTable(ctx, p.pipeline, 1, 1);
  return p;
}

TracePipeline queryPipeline(Context& ctx, VkPipelineLayout layout) {
  ShaderModule comp = shaderModule(ctx.device, ceiling_comp);
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = stage(VK_SHADER_STAGE_COMPUTE_BIT, comp);
  ci.layout = layout;
  VkPipeline pl;
  RTB_VK(vkCreateComputePipelines(ctx.device, VK_NULL_HANDLE, 1, &ci, nullptr, &pl));
  TracePipeline p;
  p.pipeline = Pipeline(ctx.device, pl);
  return p;
}

}  // namespace

struct VulkanCeiling::Impl {
  explicit Impl(Context& c) : ctx(c) {}
  Context& ctx;
  Buffer positions, firstTri;
  std::optional<SceneAccel> accel;
  VkShaderStageFlags stages = 0;
  DescriptorSetLayout setLayout;
  DescriptorPool pool;
  PipelineLayout layout;
  std::optional<TracePipeline> rt, query;
  QueryPool timestamps;
  struct Kind {
    Buffer rays, answers;
    std::uint32_t count = 0;
    VkDescriptorSet set = VK_NULL_HANDLE;
  };
  std::array<Kind, std::size_t(RayKind::Count)> kinds;

  void createLayouts();
  void writeSet(Kind& k);
};

void VulkanCeiling::Impl::createLayouts() {
  const VkDevice dev = ctx.device;
  if (ctx.info.canQuery()) stages |= VK_SHADER_STAGE_COMPUTE_BIT;
  if (ctx.info.canPipeline())
    stages |= VK_SHADER_STAGE_RAYGEN_BIT_KHR | VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR | VK_SHADER_STAGE_MISS_BIT_KHR;
  std::array<VkDescriptorSetLayoutBinding, kBindings> b{};
  for (std::uint32_t i = 0; i < kBindings; ++i)
    b[i] = {i, i == 0 ? VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, stages,
            nullptr};
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = kBindings, li.pBindings = b.data();
  VkDescriptorSetLayout sl;
  RTB_VK(vkCreateDescriptorSetLayout(dev, &li, nullptr, &sl));
  setLayout = DescriptorSetLayout(dev, sl);
  const std::uint32_t sets = std::uint32_t(kinds.size());
  const std::array<VkDescriptorPoolSize, 2> sizes = {
      VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, sets},
      VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, (kBindings - 1) * sets}};
  VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pi.maxSets = sets, pi.poolSizeCount = 2, pi.pPoolSizes = sizes.data();
  VkDescriptorPool dp;
  RTB_VK(vkCreateDescriptorPool(dev, &pi, nullptr, &dp));
  pool = DescriptorPool(dev, dp);
  for (Kind& k : kinds) {
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = dp, ai.descriptorSetCount = 1, ai.pSetLayouts = &sl;
    RTB_VK(vkAllocateDescriptorSets(dev, &ai, &k.set));
  }
  layout = pipelineLayout(dev, sl, VkPushConstantRange{stages, 0, sizeof(Push)});
  VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  qi.queryType = VK_QUERY_TYPE_TIMESTAMP, qi.queryCount = 2;
  VkQueryPool qp;
  RTB_VK(vkCreateQueryPool(dev, &qi, nullptr, &qp));
  timestamps = QueryPool(dev, qp);
}

void VulkanCeiling::Impl::writeSet(Kind& k) {
  const VkAccelerationStructureKHR tlas = accel->tlas();
  VkWriteDescriptorSetAccelerationStructureKHR asw{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
  asw.accelerationStructureCount = 1, asw.pAccelerationStructures = &tlas;
  const std::array<const Buffer*, kBindings> buffers = {nullptr, &k.rays, &k.answers, &firstTri};
  std::array<VkDescriptorBufferInfo, kBindings> infos{};
  std::array<VkWriteDescriptorSet, kBindings> w{};
  for (std::uint32_t i = 0; i < kBindings; ++i) {
    w[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w[i].dstSet = k.set, w[i].dstBinding = i, w[i].descriptorCount = 1;
    if (i == 0) {
      w[i].descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, w[i].pNext = &asw;
    } else {
      infos[i] = {buffers[i]->handle, 0, VK_WHOLE_SIZE};
      w[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, w[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(ctx.device, kBindings, w.data(), 0, nullptr);
}

VulkanCeiling::VulkanCeiling(Context& ctx, const FlatScene& scene) : m(std::make_unique<Impl>(ctx)) {
  m->positions = ctx.upload(scene.p.data(), scene.p.size() * sizeof(glm::vec3),
                            VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT |
                                VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR,
                            "triangle positions");
  m->firstTri = ctx.upload(scene.meshFirstTri.data(), scene.meshFirstTri.size() * sizeof(std::uint32_t),
                           VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "first triangle by mesh");
  m->accel.emplace(ctx, m->positions, scene);
  m->createLayouts();
  if (ctx.info.canPipeline()) m->rt.emplace(rayTracingPipeline(ctx, m->layout));
  if (ctx.info.canQuery()) m->query.emplace(queryPipeline(ctx, m->layout));
}

VulkanCeiling::~VulkanCeiling() {
  if (m && m->ctx.device) vkDeviceWaitIdle(m->ctx.device);
}

bool VulkanCeiling::has(GpuPath p) const { return p == GpuPath::Pipeline ? m->rt.has_value() : m->query.has_value(); }

void VulkanCeiling::upload(RayKind kind, const RayList& rays) {
  Impl::Kind& k = m->kinds[std::size_t(kind)];
  std::vector<glm::vec4> packed(2 * rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    packed[2 * i] = glm::vec4(rays.o[i], std::min(rays.tMax[i], kFar));  // a distant light's infinity
    packed[2 * i + 1] = glm::vec4(rays.d[i], 0.0f);
  }
  k.count = std::uint32_t(rays.size());
  k.rays = m->ctx.upload(packed.data(), packed.size() * sizeof(glm::vec4), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                         "ceiling rays");
  k.answers = m->ctx.createBuffer(std::max<VkDeviceSize>(8, VkDeviceSize(k.count) * sizeof(GpuAnswer)),
                                  VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                                  MemoryKind::DeviceLocal, "ceiling answers");
  m->writeSet(k);
}

double VulkanCeiling::trace(RayKind kind, GpuPath path) {
  Impl::Kind& k = m->kinds[std::size_t(kind)];
  RTB_CHECK(has(path) && k.count > 0);
  const bool query = path == GpuPath::Query;
  const VkPipelineBindPoint bind = query ? VK_PIPELINE_BIND_POINT_COMPUTE : VK_PIPELINE_BIND_POINT_RAY_TRACING_KHR;
  const TracePipeline& p = query ? *m->query : *m->rt;
  const Push push{k.count, isShadow(kind) ? 1u : 0u};
  m->ctx.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdResetQueryPool(cmd, m->timestamps, 0, 2);
    vkCmdBindPipeline(cmd, bind, p.pipeline);
    vkCmdBindDescriptorSets(cmd, bind, m->layout, 0, 1, &k.set, 0, nullptr);
    vkCmdPushConstants(cmd, m->layout, m->stages, 0, sizeof push, &push);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, m->timestamps, 0);
    if (query) {
      const std::uint32_t groups = (k.count + kGroupSize - 1) / kGroupSize;
      vkCmdDispatch(cmd, std::min(groups, kMaxGroupsX), (groups + kMaxGroupsX - 1) / kMaxGroupsX, 1);
    } else {
      vkCmdTraceRaysKHR(cmd, &p.sbt.raygen, &p.sbt.miss, &p.sbt.hit, &p.sbt.callable, std::min(k.count, kLaunchWidth),
                        (k.count + kLaunchWidth - 1) / kLaunchWidth, 1);
    }
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, m->timestamps, 1);
  });
  std::uint64_t ts[2];
  RTB_VK(vkGetQueryPoolResults(m->ctx.device, m->timestamps, 0, 2, sizeof ts, ts, sizeof(std::uint64_t),
                               VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  return m->ctx.ticksToSeconds(ts[0], ts[1]);
}

std::vector<GpuAnswer> VulkanCeiling::answers(RayKind kind) {
  Impl::Kind& k = m->kinds[std::size_t(kind)];
  const VkDeviceSize bytes = VkDeviceSize(k.count) * sizeof(GpuAnswer);
  std::vector<GpuAnswer> out(k.count);
  if (bytes == 0) return out;
  Buffer readback =
      m->ctx.createBuffer(bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryKind::HostVisible, "ceiling readback");
  m->ctx.submitAndWait([&](VkCommandBuffer cmd) {
    const VkBufferCopy c{0, 0, bytes};
    vkCmdCopyBuffer(cmd, k.answers.handle, readback.handle, 1, &c);
  });
  std::memcpy(out.data(), readback.mapped, bytes);
  return out;
}

AnswerCheck checkAnswers(const EmbreeIntersector& isect, const RayList& rays, bool shadow,
                         const std::vector<GpuAnswer>& answers) {
  RTB_CHECK(answers.size() == rays.size());
  AnswerCheck c;
  c.rays = rays.size();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const GpuAnswer& a = answers[i];
    const bool gpuHit = a.triangle != gpu::kNoTriangle;
    if (shadow) {
      c.differ += isect.occluded(rays.o[i], rays.d[i], rays.tMax[i]) != gpuHit;
      continue;
    }
    Hit<float> h;
    h.t = rays.tMax[i];
    const bool hit = isect.intersect(rays.o[i], rays.d[i], h);
    float t;
    std::memcpy(&t, &a.tBits, sizeof t);
    c.differ += hit != gpuHit || (hit && (h.tri != a.triangle || std::fabs(t - h.t) > 1e-4f * std::max(1.0f, h.t)));
  }
  return c;
}

}  // namespace rtb::bench
