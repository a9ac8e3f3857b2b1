#include "vk_pipeline.h"

#include <array>
#include <iterator>
#include <utility>
#include <vector>

#include "rtb/error.h"
#include "vk_pipeline_cache.h"
#include "spirv/closest_hit_rchit.h"
#include "spirv/miss_rmiss.h"
#include "spirv/shadow_rmiss.h"
#include "spirv/trace_pipeline_rgen.h"
#include "spirv/trace_pipeline_subgroup_rgen.h"
#include "spirv/trace_query_comp.h"

namespace rtb::vk {
namespace {

// Constant id i at byte 4 i of `values`.
class Specialization {
 public:
  explicit Specialization(std::span<const std::uint32_t> values) : m_entries(values.size()) {
    for (std::uint32_t i = 0; i < values.size(); ++i) m_entries[i] = {i, i * 4u, 4};
    m_info = {std::uint32_t(values.size()), m_entries.data(), values.size() * 4, values.data()};
  }
  const VkSpecializationInfo* info() const { return &m_info; }

 private:
  std::vector<VkSpecializationMapEntry> m_entries;
  VkSpecializationInfo m_info{};
};

VkPipelineShaderStageCreateInfo stageInfo(VkShaderStageFlagBits stage, VkShaderModule module,
                                          const VkSpecializationInfo* spec) {
  VkPipelineShaderStageCreateInfo s{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  s.stage = stage;
  s.module = module;
  s.pName = "main";
  s.pSpecializationInfo = spec;
  return s;
}

}  // namespace

std::uint64_t engineShaderHash() {
  std::uint64_t h = kSpirvHashSeed;
  h = spirvHash(h, trace_query_comp, std::size(trace_query_comp));
  h = spirvHash(h, trace_pipeline_rgen, std::size(trace_pipeline_rgen));
  h = spirvHash(h, trace_pipeline_subgroup_rgen, std::size(trace_pipeline_subgroup_rgen));
  h = spirvHash(h, miss_rmiss, std::size(miss_rmiss));
  h = spirvHash(h, shadow_rmiss, std::size(shadow_rmiss));
  return spirvHash(h, closest_hit_rchit, std::size(closest_hit_rchit));
}

TracePipeline createQueryPipeline(Context& ctx, VkPipelineLayout layout, std::span<const std::uint32_t> specValues,
                                  VkPipelineCache cache) {
  const VkDevice dev = ctx.device;
  const Specialization spec(specValues);
  ShaderModule module = shaderModule(dev, trace_query_comp);
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = stageInfo(VK_SHADER_STAGE_COMPUTE_BIT, module, spec.info());
  ci.layout = layout;
  VkPipeline pl;
  RTB_VK(vkCreateComputePipelines(dev, cache, 1, &ci, nullptr, &pl));
  TracePipeline p;
  p.pipeline = Pipeline(dev, pl);
  return p;
}

TracePipeline createRayTracingPipeline(Context& ctx, VkPipelineLayout layout, std::span<const std::uint32_t> specValues,
                                       VkPipelineCache cache) {
  const VkDevice dev = ctx.device;
  const Specialization spec(specValues);
  ShaderModule rgen = ctx.subgroupArithmeticRaygen ? shaderModule(dev, trace_pipeline_subgroup_rgen)
                                                   : shaderModule(dev, trace_pipeline_rgen);
  ShaderModule miss = shaderModule(dev, miss_rmiss), shadow = shaderModule(dev, shadow_rmiss);
  ShaderModule chit = shaderModule(dev, closest_hit_rchit);
  // One shader per group, in the order makeShaderBindingTable lays out: raygen | 2 miss | 1 hit.
  constexpr std::uint32_t kMissGroups = 2, kHitGroups = 1;
  const std::array<VkPipelineShaderStageCreateInfo, 4> stages = {
      stageInfo(VK_SHADER_STAGE_RAYGEN_BIT_KHR, rgen, spec.info()),
      stageInfo(VK_SHADER_STAGE_MISS_BIT_KHR, miss, nullptr), stageInfo(VK_SHADER_STAGE_MISS_BIT_KHR, shadow, nullptr),
      stageInfo(VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR, chit, nullptr)};
  std::array<VkRayTracingShaderGroupCreateInfoKHR, stages.size()> groups{};
  for (std::uint32_t i = 0; i < groups.size(); ++i) {
    const bool hit = i >= 1 + kMissGroups;
    groups[i] = {VK_STRUCTURE_TYPE_RAY_TRACING_SHADER_GROUP_CREATE_INFO_KHR};
    groups[i].type =
        hit ? VK_RAY_TRACING_SHADER_GROUP_TYPE_TRIANGLES_HIT_GROUP_KHR : VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR;
    groups[i].generalShader = hit ? VK_SHADER_UNUSED_KHR : i;
    groups[i].closestHitShader = hit ? i : VK_SHADER_UNUSED_KHR;
    groups[i].anyHitShader = groups[i].intersectionShader = VK_SHADER_UNUSED_KHR;
  }
  static_assert(stages.size() == 1 + kMissGroups + kHitGroups);
  VkRayTracingPipelineCreateInfoKHR ci{VK_STRUCTURE_TYPE_RAY_TRACING_PIPELINE_CREATE_INFO_KHR};
  ci.stageCount = std::uint32_t(stages.size());
  ci.pStages = stages.data();
  ci.groupCount = std::uint32_t(groups.size());
  ci.pGroups = groups.data();
  ci.maxPipelineRayRecursionDepth = 1;  // raygen traces; hit and miss shaders never do
  ci.layout = layout;
  VkPipeline pl;
  RTB_VK(vkCreateRayTracingPipelinesKHR(dev, VK_NULL_HANDLE, cache, 1, &ci, nullptr, &pl));
  TracePipeline p;
  p.pipeline = Pipeline(dev, pl);
  p.sbt = makeShaderBindingTable(ctx, p.pipeline, kMissGroups, kHitGroups);
  return p;
}

}  // namespace rtb::vk
